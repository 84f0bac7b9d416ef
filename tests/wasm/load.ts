// Loads the same wasm module the browser uses (web/src/core-pkg, --target web) into Node.
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { initSync, Engine } from '../../web/src/core-pkg/facedyn_core.js';

let ready = false;
export function loadCore(): typeof Engine {
  if (!ready) {
    const bytes = readFileSync(fileURLToPath(new URL('../../web/src/core-pkg/facedyn_core_bg.wasm', import.meta.url)));
    initSync({ module: bytes });
    ready = true;
  }
  return Engine;
}
