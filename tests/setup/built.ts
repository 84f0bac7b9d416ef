// vitest's global setup: what the wasm tests read, built when it is missing, so that `npx vitest run`
// works on its own after `npm install` — the wasm module the browser loads (web/src/core-pkg, by
// scripts/build-wasm.sh) and the native build's answers they compare with bit for bit
// (core-rs/target/native-*.json, by scripts/native-references.sh; the stimulus link `facedyn batch`
// writes, by its cargo test). `npm test` makes them all before. Built as `npm test` builds them (the
// `wasm` feature): the crate's rlib has one name for both builds, so another build would replace it.
import { execFileSync } from 'node:child_process';
import { existsSync } from 'node:fs';
import { fileURLToPath } from 'node:url';

const root = fileURLToPath(new URL('../../', import.meta.url));
const MODULE = 'web/src/core-pkg/facedyn_core_bg.wasm';
const REFERENCES = ['sim', 'exp1', 'nose', 'calibrated'].map((k) => `core-rs/target/native-${k}.json`);

function build(what: string, script: string) {
  console.log(`[vitest setup] ${what} missing: bash ${script}`);
  execFileSync('bash', [script], { cwd: root, stdio: 'inherit' });
}

const LINK = 'core-rs/target/native-link.txt';

export default function setup() {
  if (!existsSync(`${root}${MODULE}`)) build(MODULE, 'scripts/build-wasm.sh');
  const missing = REFERENCES.filter((f) => !existsSync(`${root}${f}`));
  if (missing.length) build(missing.join(', '), 'scripts/native-references.sh');
  if (!existsSync(`${root}${LINK}`)) {
    console.log(`[vitest setup] ${LINK} missing: the batch test that writes it`);
    execFileSync(
      'cargo',
      ['test', '--profile', 'ci', '--features', 'wasm', '--test', 'it', '--', 'batch::a_corrupt_file'],
      {
        cwd: `${root}core-rs`,
        stdio: 'inherit',
      },
    );
  }
}
