// Where the tests find the shared data (`FACEDYN_SHARED`, else `../shared` beside the checkout), and
// the native build's answers (scripts/native-references.sh) the wasm tests compare with.
import { fileURLToPath } from 'node:url';

export const sharedDir = process.env.FACEDYN_SHARED ?? fileURLToPath(new URL('../../../shared', import.meta.url));

/** A file of the shared data, by its path under `data/`. */
export const dataFile = (path: string) => `${sharedDir}/data/${path}`;

/** The native answer `name` (sim, exp1, nose, calibrated). */
export const nativeReference = (name: string) =>
  fileURLToPath(new URL(`../../core-rs/target/native-${name}.json`, import.meta.url));
