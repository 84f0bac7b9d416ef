// `npm run fuzz -- --minutes M` (default 5): every parser (the Rust proptest properties of
// core-rs/tests/it/fuzz.rs, run again and again with fresh random seeds), the stimulus-link decoder and
// random sequences of wasm Engine calls (tests/fuzz/engine.fuzz.ts), for M minutes in all: 60 % on the
// parsers, 20 % each on the decoder and the Engine. Prints the cases run per part and exits non-zero
// on the first failure (with the seed to replay it).
import { execFileSync } from 'node:child_process';
import { fileURLToPath } from 'node:url';

const root = fileURLToPath(new URL('..', import.meta.url));
const i = process.argv.indexOf('--minutes');
const minutes = i > 0 ? Number(process.argv[i + 1]) : 5;
if (!(minutes > 0 && minutes <= 24 * 60)) {
  console.error(`fuzz: --minutes must be between 0 and 1440, got ${process.argv[i + 1]}`);
  process.exit(2);
}
const total = minutes * 60;
const run = (cmd, args, opts = {}) =>
  execFileSync(cmd, args, { cwd: root, encoding: 'utf8', stdio: ['ignore', 'pipe', 'inherit'], ...opts });

console.log(`fuzz: ${minutes} min — building`);
run('bash', ['scripts/build-wasm.sh']);
run('cargo', ['test', '--profile', 'ci', '--test', 'it', '--no-run'], { cwd: `${root}core-rs` });

// 1. parsers: repeat the proptest run until its share of the time is spent
const parserSeconds = 0.6 * total;
const cases = 20000;
const t0 = Date.now();
let runs = 0;
while (runs === 0 || (Date.now() - t0) / 1000 < parserSeconds) {
  // (the integration tests' binary, its `fuzz` module alone)
  const out = run('cargo', ['test', '--profile', 'ci', '--test', 'it', '--quiet', '--', 'fuzz::'], {
    cwd: `${root}core-rs`,
    env: { ...process.env, FACEDYN_FUZZ_CASES: String(cases) },
  });
  if (!/test result: ok\. 3 passed/.test(out)) {
    console.error(out);
    process.exit(1);
  }
  runs++;
}
const parserCases = runs * 3 * cases;
console.log(
  `fuzz parsers: ${parserCases} cases (${runs} runs × 3 properties × ${cases}) in ${((Date.now() - t0) / 1000).toFixed(0)} s: no panic, no hang, output bounded by the input`,
);

// 2. the link decoder and 3. the Engine
const out = run('npx', ['vitest', 'run', '--config', 'tests/fuzz/vitest.fuzz.config.ts'], {
  env: { ...process.env, FUZZ_SECONDS: String(Math.max(1, Math.round(0.2 * total))) },
});
for (const line of out.split('\n'))
  if (/fuzz |Tests /.test(line)) console.log(line.replace(/\x1b\[[0-9;]*m/g, '').trim());
if (!/Tests\s+2 passed/.test(out.replace(/\x1b\[[0-9;]*m/g, ''))) {
  console.error(out);
  process.exit(1);
}
