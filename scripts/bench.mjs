// `npm run bench [-- --json]`: the forward simulation's speed natively and in wasm under Node, measured in
// one run and interleaved (native, wasm, native, wasm; the faster of each pair is kept) because these
// machines are shared and noisy; then the inversion per solver, and the browser budgets
// (scripts/bench-browser.mjs; --no-browser skips them; BENCH_LONG_FRAMES sets the long recording's
// length, default 36,000 frames; BENCH_LONG_NATIVE=1 adds its ~10-minute native run), and the real
// talkers (scripts/bench-real.mjs). Prints one JSON object with --json.
import { execFileSync } from 'node:child_process';
import { existsSync, readFileSync, statSync, unlinkSync, writeFileSync } from 'node:fs';
import { longTrc } from './long-trc.mjs';
import { realTalkers } from './bench-real.mjs';
import { fileURLToPath } from 'node:url';
import os from 'node:os';

const root = fileURLToPath(new URL('..', import.meta.url));
const json = process.argv.includes('--json');
const frames = 240;
// Powell's frames timed in wasm (see the inversion below)
const POWELL_WASM_FRAMES = 6;
const log = (...a) => {
  if (!json) console.log(...a);
};

// each part's wall-clock seconds (`seconds` in the output): what the whole run's length is made of
const seconds = {};
const startedAt = performance.now();
let partStart = startedAt;
const partDone = (name) => {
  const now = performance.now();
  seconds[name] = +((now - partStart) / 1000).toFixed(1);
  partStart = now;
};

const bin = `${root}core-rs/target/release/facedyn`;
log('building the native CLI and the wasm module…');
execFileSync('cargo', ['build', '--release', '--quiet'], { cwd: `${root}core-rs`, stdio: json ? 'ignore' : 'inherit' });
const wasmPath = `${root}web/src/core-pkg/facedyn_core_bg.wasm`;
execFileSync('bash', [`${root}scripts/build-wasm.sh`], { stdio: json ? 'ignore' : 'inherit' });
if (!existsSync(wasmPath)) throw new Error(`${wasmPath} missing after the build`);

partDone('build');

const { initSync, Engine } = await import(`${root}web/src/core-pkg/facedyn_core.js`);
initSync({ module: readFileSync(wasmPath) });

function native() {
  return JSON.parse(execFileSync(bin, ['bench-forward', '--json', '--frames', String(frames)], { encoding: 'utf8' }));
}
function median(a) {
  const s = [...a].sort((x, y) => x - y);
  return s[Math.floor(s.length / 2)];
}
function wasm(config) {
  const e = new Engine(config);
  const nodes = JSON.parse(e.infoJson()).nodes;
  e.prepareRandomDrive(frames, 7);
  for (let k = 0; k < 20; k++) e.stepPrepared(k);
  e.reset();
  const t = [];
  for (let k = 0; k < frames; k++) {
    const t0 = performance.now();
    e.stepPrepared(k);
    t.push(performance.now() - t0);
  }
  e.free();
  return { ms: median(t), nodes };
}
const DOUBLE = '{"version":1,"mesh":{"refine_below_y_m":-0.02}}';
const runs = [];
for (let r = 0; r < 2; r++) {
  const n = native();
  const w = wasm('{"version":1}');
  const w2 = wasm(DOUBLE);
  runs.push({ n, w, w2 });
  log(`run ${r + 1}: native ${n.native_ms_per_frame.toFixed(3)} ms, wasm ${w.ms.toFixed(3)} ms per frame`);
}
const best = (f) => Math.min(...runs.map(f));
const nativeMs = best((r) => r.n.native_ms_per_frame);
// one core natively (the force pass's two parts one after the other, as in wasm, which has no threads)
const nativeOneCore = best((r) => r.n.one_core_ms_per_frame);
const native2x = best((r) => r.n.native_ms_per_frame_2x);
const wasmMs = best((r) => r.w.ms);
const wasm2x = best((r) => r.w2.ms);
// where a forward frame's time goes, by phase, in both builds (physics/profile.rs): the run whose
// one-core total is the least
function wasmProfile() {
  const e = new Engine('{"version":1}');
  const p = JSON.parse(e.forwardProfileJson(frames));
  e.free();
  return p;
}
const leastTotal = (ps) => ps.reduce((a, b) => (b.total_ms < a.total_ms ? b : a));
const roundPhases = (p) => ({
  total_ms: +p.total_ms.toFixed(4),
  ...Object.fromEntries(Object.entries(p.phases_ms).map(([k, v]) => [k, +v.toFixed(4)])),
});
const profile = {
  native: roundPhases(leastTotal(runs.map((r) => r.n.profile))),
  wasm: roundPhases(leastTotal([wasmProfile(), wasmProfile()])),
};
partDone('forward');
// Inversion: Experiment 1 with each solver (box constraint), natively and in wasm; over_forward divides
// the inversion's time per data frame by one forward frame's time measured in the same run.
log('inverting Experiment 1 with each solver, native then wasm (Powell takes a few minutes)…');
const inv = JSON.parse(execFileSync(bin, ['bench-inversion'], { encoding: 'utf8', maxBuffer: 1 << 26 }));
const inversion = {};
// Experiment 1 runs on the paper's muscles: its wasm over_forward divides by that model's wasm forward
// frame (the whole face's would flatter it by ~1.2×), timed here as the native one is in bench-inversion
const wasmPaperMs = Math.min(wasm(Engine.configJsonFor('paper')).ms, wasm(Engine.configJsonFor('paper')).ms);
for (const solver of ['gauss-newton', 'powell']) {
  const n = inv[solver];
  // the inversion alone, as natively: the frame loop on Experiment 1's targets. Powell (~1,000
  // evaluations a frame, ~2.5 min in wasm for the 36 frames) is timed on its first POWELL_WASM_FRAMES
  // frames only, with their evaluations; its figures over the whole experiment are the native ones
  // (tests/wasm checks that the two builds give the same bits)
  const e = new Engine(Engine.configJsonFor('paper'));
  e.loadExperiment1();
  e.startInversion(Engine.paperInversionOptionsJson(solver, 'bounds'));
  const limit = solver === 'powell' ? POWELL_WASM_FRAMES : Infinity;
  let [solved, evals, report] = [0, 0, null];
  const t0 = performance.now();
  while (solved < limit && (report = e.invertNextFrame()) !== 'null') {
    evals += JSON.parse(report).evals;
    solved++;
  }
  const wms = (performance.now() - t0) / Math.max(1, solved);
  e.free();
  const w = solver === 'powell' ? null : JSON.parse(Engine.experiment1Json(solver, 'bounds'));
  inversion[solver] = {
    native: {
      evals_per_frame: +n.evals_per_frame.toFixed(2),
      ms_per_frame: +n.ms_per_frame.toFixed(3),
      over_forward: +n.over_forward.toFixed(2),
      rms_median_mm: +n.rms_median_mm.toPrecision(3),
      // on one core (the force pass's two parts one after the other, as in wasm); Gauss-Newton only
      one_core_ms_per_frame: n.one_core_ms_per_frame == null ? null : +n.one_core_ms_per_frame.toFixed(3),
      one_core_over_forward: n.one_core_over_forward == null ? null : +n.one_core_over_forward.toFixed(2),
    },
    wasm: {
      frames_timed: solved,
      evals_per_frame: +(evals / Math.max(1, solved)).toFixed(2),
      ms_per_frame: +wms.toFixed(3),
      over_forward: +(wms / wasmPaperMs).toFixed(2),
      rms_median_mm: w ? +w.table3.median.toPrecision(3) : null,
      // per data frame against the native build on its pool and on one core (the same evaluations)
      over_native: solver === 'powell' ? null : +(wms / n.ms_per_frame).toFixed(3),
      over_native_one_core: n.one_core_ms_per_frame == null ? null : +(wms / n.one_core_ms_per_frame).toFixed(3),
    },
  };
  log(
    `${solver}: native ${n.ms_per_frame.toFixed(1)} ms/frame (${n.evals_per_frame.toFixed(1)} evals), wasm ${wms.toFixed(1)} ms/frame`,
  );
}
inversion.gauss_newton_evals_over_powell = +(inv['gauss-newton'].evals_per_frame / inv.powell.evals_per_frame).toFixed(
  4,
);

partDone('inversion');
// A corpus: the four AnimFace takes by `facedyn batch`, one thread then every core, in one run.
log('facedyn batch on the AnimFace takes, 1 thread then all cores…');
const shared = process.env.FACEDYN_SHARED ?? `${root}../shared`;
const takes = `${shared}/data/animface`;
const jobsN = os.cpus().length;
function batchSeconds(jobs) {
  const out = `${os.tmpdir()}/facedyn-bench-batch-${jobs}`;
  const t0 = performance.now();
  execFileSync(
    bin,
    ['batch', takes, '--out', out, '--jobs', String(jobs), '--force', '--held-out', 'Mouth_UpR1,Mouth_DownR,Chin_R2'],
    { stdio: 'ignore' },
  );
  return (performance.now() - t0) / 1000;
}
const seconds1 = batchSeconds(1);
const secondsN = batchSeconds(jobsN);
const batch = {
  files: 4,
  jobs: jobsN,
  seconds_1: +seconds1.toFixed(2),
  seconds_n: +secondsN.toFixed(2),
  speedup: +(seconds1 / secondsN).toFixed(3),
  n_over_1: +(secondsN / seconds1).toFixed(3),
};
log(`batch: ${seconds1.toFixed(1)} s on 1 thread, ${secondsN.toFixed(1)} s on ${jobsN}`);
partDone('batch');

// Real talkers (scripts/bench-real.mjs): judged on the last 30 % of each take, in the talker's mm,
// beside the data-only floor; the default face, the adapted face, calibrated, and a profile from the
// other takes.
log('the AnimFace takes: default face, adapted, calibrated, profile from the other takes (two at a time)…');
const { seconds: realJobSeconds, ...realAll } = await realTalkers(bin, takes);
partDone('real');

// One long recording on every core: the 10-minute recording (BENCH_LONG_FRAMES) inverted
// sequentially and in one segment per core, natively (`facedyn bench-parallel`), in one run.
const longFrames = Number(process.env.BENCH_LONG_FRAMES ?? '36000');
// the native long run takes ~10 minutes of its own: only when BENCH_LONG_NATIVE=1
let parallelLong = null;
if (longFrames > 0 && process.env.BENCH_LONG_NATIVE === '1') {
  log(`the ${longFrames}-frame recording, sequential then one segment per core (~10 min)…`);
  const path = `${os.tmpdir()}/facedyn-bench-long-${longFrames}.trc`;
  writeFileSync(path, longTrc(shared, longFrames));
  const p = JSON.parse(execFileSync(bin, ['bench-parallel', path, '--json'], { encoding: 'utf8', maxBuffer: 1 << 26 }));
  unlinkSync(path);
  const r3 = (v) => (v == null ? null : +v.toFixed(3));
  parallelLong = {
    native: {
      frames: p.frames,
      segments: p.segments,
      workers: p.workers,
      overlap_frames: p.overlap_frames,
      frames_per_second: +p.frames_per_second.toFixed(1),
      frames_per_second_sequential: +p.frames_per_second_sequential.toFixed(1),
      over_sequential: r3(p.over_sequential),
      speedup: r3(1 / p.over_sequential),
      max_rms_difference_mm: r3(p.max_rms_difference_mm),
      median_rms_difference_mm: r3(p.median_rms_difference_mm),
      resumed_max_rms_difference_mm: r3(p.resumed_max_rms_difference_mm),
      resumed_median_rms_difference_mm: r3(p.resumed_median_rms_difference_mm),
      fit_rms_median_mm: { sequential: r3(p.fit_rms_median_mm.sequential), parallel: r3(p.fit_rms_median_mm.parallel) },
      fit_difference_mean_mm: r3(p.fit_difference_mm.mean),
    },
  };
  log(`parallel_long: ${JSON.stringify(parallelLong.native)}`);
}

if (parallelLong) partDone('parallel_long');

// Browser budgets (first view; the 10-minute recording's memory), unless --no-browser.
let browser = null;
if (!process.argv.includes('--no-browser')) {
  log('building the site and measuring it in headless chromium (the long recording takes ~15 min)…');
  execFileSync('npx', ['vite', 'build', '--config', 'web/vite.config.ts'], { cwd: root, stdio: 'ignore' });
  browser = JSON.parse(
    execFileSync('node', [`${root}scripts/bench-browser.mjs`, '--json', '--long-frames', String(longFrames)], {
      encoding: 'utf8',
      stdio: ['ignore', 'pipe', json ? 'ignore' : 'inherit'],
      maxBuffer: 1 << 24,
    }),
  );
}

if (browser) partDone('browser');
seconds.total = +((performance.now() - startedAt) / 1000).toFixed(1);
// the real takes' jobs by kind, each job's own wall-clock seconds summed (two run at once)
seconds.real_jobs = realJobSeconds;

if (parallelLong && browser?.parallel_long) parallelLong.browser = browser.parallel_long;
// issue #13's key: the frame-exact export of the 300-frame stimulus, seconds ÷ its duration
const exportBench = browser?.export ?? null;

const out = {
  browser,
  batch,
  parallel_long: parallelLong,
  export: exportBench,
  ...realAll,
  inversion,
  forward: {
    native_ms_per_frame: +nativeMs.toFixed(4),
    wasm_ms_per_frame: +wasmMs.toFixed(4),
    wasm_over_native: +(wasmMs / nativeMs).toFixed(3),
    one_core_ms_per_frame: +nativeOneCore.toFixed(4),
    // the same work on one core each side: what is left of the gap once the native build's second
    // core is taken away
    wasm_over_native_one_core: +(wasmMs / nativeOneCore).toFixed(3),
    // the paper's muscles (Experiment 1's model) in wasm: what the wasm inversion's over_forward divides by
    wasm_paper_ms_per_frame: +wasmPaperMs.toFixed(4),
    profile,
    scaling_2x_nodes: +(native2x / nativeMs).toFixed(3),
    scaling_2x_nodes_wasm: +(wasm2x / wasmMs).toFixed(3),
    // the whole face's muscles and eyes against the paper's muscles, native, in the same run (issue #11: ≤ 1.3)
    whole_face_over_paper: +best((r) => r.n.whole_face_over_paper).toFixed(3),
    nodes: runs[0].n.nodes,
    nodes_2x: runs[0].n.nodes_2x,
    node_ratio: +runs[0].n.node_ratio.toFixed(3),
    frames_timed: frames,
  },
  wasm_bytes: statSync(wasmPath).size,
  machine: { cpus: os.cpus().length, cpu: os.cpus()[0]?.model, node: process.version },
  seconds,
};
console.log(json ? JSON.stringify(out) : JSON.stringify(out, null, 2));
