// `node scripts/results.mjs [--check]`: docs/results.md and docs/fit.svg from the committed benchmark
// runs (docs/bench/*.json, one `npm run -s bench -- --json [--no-browser]` output each, named
// DATE-model-VERSION.json) and the notes of the runs before them (docs/bench/history.md). --check fails
// when the committed files differ from what the runs give (tests/unit/docs.test.ts runs it).
import { readFileSync, readdirSync, writeFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';

const root = fileURLToPath(new URL('..', import.meta.url));
const dir = `${root}docs/bench`;
const TAKES = ['JawMoCap', 'CheeksMoCap', 'EyebrowsMoCap', 'NoseMoCap'];
/// The tissue scales each calibration kept, when the run recorded them (runs before 2026-12-25-1 did not).
function tissueLine(takes) {
  if (!takes || !TAKES.some((t) => takes[t] && 'tissue' in takes[t])) return '';
  const one = (t) => {
    const s = takes[t]?.tissue;
    return `${t} ${s ? `muscle layer × ${s.muscle_layer}, volume × ${s.volume}` : "the default face's"}`;
  };
  return `\nTissue kept: ${TAKES.map(one).join('; ')}.`;
}

// PM 2001's real-speech figures: RMS median over movement (Table III, experiments 2 and 3)
const PAPER = [0.11, 0.2];

const f = (v, d = 2) => (v == null || !Number.isFinite(v) ? '–' : v.toFixed(d));
const pct = (v) => (v == null || !Number.isFinite(v) ? '–' : `${Math.round(v * 100)} %`);

export function runs() {
  return readdirSync(dir)
    .filter((n) => n.endsWith('.json'))
    .sort()
    .map((name) => ({
      name,
      version: name.match(/model-(\d+\.\d+\.\d+)/)?.[1] ?? '?',
      b: JSON.parse(readFileSync(`${dir}/${name}`, 'utf8')),
    }));
}

function fitTable(set) {
  const rows = [
    "| take | train (mm) | test (mm) | floor k (mm) | test / floor | floor k=7 (mm) | test / movement | ρ held-out | held-out (mm) | floor's held-out (mm) | at bound |",
    '|---|---|---|---|---|---|---|---|---|---|---|',
  ];
  for (const t of TAKES) {
    const r = set?.[t];
    if (!r) continue;
    rows.push(
      `| ${t} | ${f(r.train_rms_median_mm)} | **${f(r.rms_median_mm)}** | ${f(r.pca_floor_mm)} (k=${r.pca_k ?? '–'}) | ${f(r.over_pca_floor)} | ${f(r.pca7_mm)} | ${pct(r.rms_over_movement)} | ${f(r.mean_rho_held_out, 3)} | ${f(r.held_out_rms_mm)} | ${f(r.pca_held_out_rms_mm)} | ${pct(r.commands_at_bound)} |`,
    );
  }
  return rows.join('\n');
}

function reachTable(set, generic) {
  const rows = [
    '| take | inverted (mm) | the jaw alone (mm) | muscles pulling (mm) | either sign (mm) | floor k (mm) | slope x / y / z |',
    '|---|---|---|---|---|---|---|',
  ];
  for (const t of TAKES) {
    const r = set?.[t];
    if (!r) continue;
    rows.push(
      `| ${t} | ${f(r.test_rms_mm)} | ${f(r.jaw_only_mm)} | ${f(r.pull_mm)} | ${f(r.any_sign_mm)} | ${f(generic?.[t]?.pca_floor_mm)} | ${(r.slope_pooled ?? []).map((x) => f(x)).join(' / ')} |`,
    );
  }
  return rows.join('\n');
}

function speedTable(all) {
  const rows = [
    '| run | forward native (ms/frame) | wasm ÷ native | one core | wasm ÷ native, one core | 2× nodes | Gauss-Newton ÷ forward | evals/frame | Gauss-Newton wasm ÷ native (one core) | Exp. 1 RMS (mm) | wasm bytes | real takes (frames/s) |',
    '|---|---|---|---|---|---|---|---|---|---|---|---|',
  ];
  for (const { name, b } of all) {
    const gn = b.inversion?.['gauss-newton']?.native;
    const gnw = b.inversion?.['gauss-newton']?.wasm;
    const fps = TAKES.map((t) => b.real_generic?.[t]?.frames_per_second).filter((x) => x != null);
    rows.push(
      `| ${name.replace('.json', '')} | ${f(b.forward?.native_ms_per_frame)} | ${f(b.forward?.wasm_over_native)} | ${f(b.forward?.one_core_ms_per_frame)} | ${f(b.forward?.wasm_over_native_one_core)} | ${f(b.forward?.scaling_2x_nodes)} | ${f(gn?.over_forward)} | ${f(gn?.evals_per_frame)} | ${f(gnw?.over_native ?? gnw?.ms_per_frame / gn?.ms_per_frame)} (${f(gnw?.over_native_one_core)}) | ${gn?.rms_median_mm ?? '–'} | ${b.wasm_bytes?.toLocaleString('en') ?? '–'} | ${fps.length ? `${Math.min(...fps).toFixed(0)}–${Math.max(...fps).toFixed(0)}` : '–'} |`,
    );
  }
  return rows.join('\n');
}

/// The default face's evaluations per frame and speed on the real takes, with and without the
/// predicted first step (`real_generic_predicted`, from the runs that measured it).
function predictedLine(b) {
  const p = b.real_generic_predicted;
  if (!p) return '';
  const g = b.real_generic;
  const per = (set, key, d) => TAKES.map((t) => f(set?.[t]?.[key], d)).join(' / ');
  return `

Real takes on the default face (latest run; ${TAKES.join(' / ')}): ${per(g, 'evals_per_frame')} evaluations
per frame at ${per(g, 'frames_per_second', 0)} frames/s, test RMS median ${per(g, 'rms_median_mm')} mm; with
\`--predict-first-step\` (an option, [inversion.md](inversion.md)) ${per(p, 'evals_per_frame')} at
${per(p, 'frames_per_second', 0)} frames/s, ${per(p, 'rms_median_mm')} mm (each take's two runs at once with
the others' on two cores, so the frames/s are noisy).`;
}

/// How long the latest run took, by part (`seconds`, from the runs that timed it).
function durationLine(b) {
  const s = b.seconds;
  if (!s) return '';
  const parts = ['build', 'forward', 'inversion', 'batch', 'real', 'parallel_long', 'browser']
    .filter((k) => s[k] != null)
    .map((k) => `${k} ${f(s[k], 0)}`)
    .join(', ');
  const jobs = Object.entries(s.real_jobs ?? {})
    .map(([k, v]) => `${k} ${f(v, 0)}`)
    .join(', ');
  return `

The latest run took ${f(s.total, 0)} s (${parts}); the real takes' jobs, two at a time, ${jobs} s of their own.`;
}

/// The latest run's forward profile: ms per 60 Hz frame by phase, natively and in wasm, one core each.
function profileTable(b) {
  const p = b.forward?.profile;
  if (!p) return 'No per-phase profile in this run.';
  const keys = Object.keys(p.native).filter((k) => k !== 'total_ms');
  const rows = ['| phase | native (ms) | wasm (ms) | wasm ÷ native |', '|---|---|---|---|'];
  for (const k of [...keys, 'total_ms']) {
    const [n, w] = [p.native[k], p.wasm?.[k]];
    rows.push(`| ${k === 'total_ms' ? '**total**' : k} | ${f(n, 3)} | ${f(w, 3)} | ${f(w / n)} |`);
  }
  return rows.join('\n');
}

/// Bars per take: the test RMS over the movement for the default face and calibrated, the floor, and
/// the paper's band.
export function svg(b) {
  const W = 640,
    H = 260,
    left = 50,
    top = 20,
    bottom = 40,
    plotH = H - top - bottom;
  const max = 0.5;
  const y = (v) => top + plotH * (1 - Math.min(v, max) / max);
  const series = [
    ['default face', 'real_generic', '#8a8a8a'],
    ['calibrated', 'real_calibrated', '#2f6fb5'],
    ['floor (PCA, k = free numbers)', 'floor', '#3a9a5b'],
  ];
  const groupW = (W - left - 10) / TAKES.length;
  const barW = groupW / (series.length + 1);
  let out = `<svg xmlns="http://www.w3.org/2000/svg" width="${W}" height="${H}" viewBox="0 0 ${W} ${H}" font-family="sans-serif" font-size="11">\n`;
  out += `<rect x="${left}" y="${y(PAPER[1])}" width="${W - left - 10}" height="${y(PAPER[0]) - y(PAPER[1])}" fill="#f3e3b5"/>\n`;
  out += `<text x="${left + 4}" y="12">shaded: the paper on real speech, 11–20 % of the movement</text>\n`;
  for (let v = 0; v <= max + 1e-9; v += 0.1) {
    out += `<line x1="${left}" x2="${W - 10}" y1="${y(v)}" y2="${y(v)}" stroke="#ddd"/><text x="${left - 4}" y="${y(v) + 4}" text-anchor="end">${Math.round(v * 100)} %</text>\n`;
  }
  TAKES.forEach((t, i) => {
    const x0 = left + i * groupW + barW / 2;
    series.forEach(([, key, colour], j) => {
      const r = key === 'floor' ? b.real_generic?.[t] : b[key]?.[t];
      const mov = b.real_generic?.[t]?.movement_mm;
      const v = key === 'floor' ? (r?.pca_floor_mm ?? NaN) / mov : r?.rms_over_movement;
      if (!Number.isFinite(v)) return;
      out += `<rect x="${(x0 + j * barW).toFixed(1)}" y="${y(v).toFixed(1)}" width="${(barW - 2).toFixed(1)}" height="${(top + plotH - y(v)).toFixed(1)}" fill="${colour}"/>\n`;
    });
    out += `<text x="${(x0 + (series.length * barW) / 2).toFixed(1)}" y="${H - bottom + 16}" text-anchor="middle">${t}</text>\n`;
  });
  series.forEach(([label, , colour], j) => {
    out += `<rect x="${left + 10 + j * 180}" y="${H - 14}" width="10" height="10" fill="${colour}"/><text x="${left + 24 + j * 180}" y="${H - 5}">${label}</text>\n`;
  });
  out += `<text x="12" y="${top + plotH / 2}" transform="rotate(-90 12 ${top + plotH / 2})" text-anchor="middle">test RMS ÷ movement</text>\n</svg>\n`;
  return out;
}

/// The browser runs (docs/bench/browser/*.json, one `node scripts/bench-browser.mjs --json` output each).
export function browserRuns() {
  const d = `${dir}/browser`;
  return readdirSync(d)
    .filter((n) => n.endsWith('.json'))
    .sort()
    .map((name) => ({ name, b: JSON.parse(readFileSync(`${d}/${name}`, 'utf8')) }));
}

/// The latest run's export by phase, when it recorded them (runs before 2026-12-25 did not).
function exportLine(runs) {
  const last = runs.filter(({ b }) => b.export?.phases_ms_per_frame).at(-1);
  if (!last) return '';
  const p = last.b.export.phases_ms_per_frame;
  return `\nThe export by phase (${last.name.replace('.json', '')}, mean ms per output frame, ${last.b.export.codec}): waiting for the worker's frame ${f(p.frame)}, drawing it ${f(p.draw)}, handing it to the encoder ${f(p.encode)} (the canvas captured; a 60 fps frame lasts 16.67 ms).\n`;
}

function browserTable(runs) {
  const rows = [
    '| run | first view (s) | export ÷ real time | 10-min recording inverted (s) | frames/s | peak, all processes (MB) | idle (MB) | renderer peak (MB) | core worker wasm (MB) | main thread JS heap at the peak (MB) |',
    '|---|---|---|---|---|---|---|---|---|---|',
  ];
  for (const { name, b } of runs) {
    const l = b.long ?? {};
    const wasm = l.at_renderer_peak?.workers_wasm_mb;
    rows.push(
      `| ${name.replace('.json', '')} | ${f(b.first_view_ms / 1000)} | ${f(b.export?.over_real_time)} | ${f(l.invert_s, 0)} | ${f(l.invert_frames_per_s, 0)} | **${l.peak_pss_mb_all_chromium_processes ?? '–'}** | ${l.idle_pss_mb_before_loading ?? '–'} | ${l.peak_renderer_pss_mb ?? '–'} | ${wasm?.length ? wasm.join(' + ') : '–'} | ${l.at_renderer_peak?.main_thread_js_heap_mb ?? '–'} |`,
    );
  }
  return rows.join('\n');
}

export function markdown(all, browser = browserRuns()) {
  const latest = all[all.length - 1];
  const b = latest.b;
  const history = readFileSync(`${dir}/history.md`, 'utf8');
  return `# Results

Generated by \`node scripts/results.mjs\` from the benchmark runs committed in \`docs/bench/\` (one
\`npm run -s bench -- --json\` output each; this machine: ${b.machine?.cpus ?? '?'} cores, ${b.machine?.cpu ?? '?'}). Do not
edit by hand: a test regenerates it and compares.

## Real talkers (latest run: ${latest.name.replace('.json', '')}, model ${latest.version})

The four AnimFace takes of one talker, three markers held out (Mouth_UpR1, Mouth_DownR, Chin_R2), judged
on the **test part** — the last 30 % of each take after a 1-s gap, which no fitting stage sees — in the
talker's millimetres, beside the **data-only floor**: PCA of the tracked markers learned on the training
part with k = the fit's free numbers (its 20 commands and the jaw's degrees of freedom), each test frame's
coefficients fitted to its markers. "test / movement" is over the whole take's movement, as the paper's
percentages are. How it is measured: [inversion.md](inversion.md).

![test RMS over the movement per take](fit.svg)

**Default face** (\`real_generic\`):

${fitTable(b.real_generic)}

**Calibrated on the take's own training part** (\`real_calibrated\`: the tissue's stiffness, strength gains, then the corrective
added after the inversion):

${fitTable(b.real_calibrated)}

**A profile from the other three takes** (\`real_profile\`, calibrated on all their frames):

${fitTable(b.real_profile)}

**The face adapted to the talker by the warp** (\`real\`):

${fitTable(b.real)}

Calibration time (s, natively, one core each): ${TAKES.map((t) => `${t} ${f(b.real_calibrated?.[t]?.calibration_s, 1)}`).join(', ')}.${tissueLine(b.real_calibrated)}
Without the corrective, the calibrated commands give ${TAKES.map((t) => `${t} ${f(b.real_calibrated?.[t]?.without_corrective_rms_mm)}`).join(', ')} mm on
the test part; the correction's own size there is ${TAKES.map((t) => f(b.real_calibrated?.[t]?.correction_rms_mm)).join(' / ')} mm.
${
  b.real_reach
    ? `
**What limits the default face** (\`real_reach\`, \`facedyn diagnose\`; test part): the take with every
command at zero (the jaw alone, as the data drive it), and what the jaw alone leaves fitted frame by frame
by the muscles' own directions (each control's settled displacement at rest) with coefficients ≥ 0 — the
muscles pull — and of either sign, as if they could push; the slope of the model's motion on the data's
per axis (1 = full amplitude):

${reachTable(b.real_reach, b.real_generic)}
`
    : ''
}
## Speed by run

${speedTable(all)}${predictedLine(b)}${durationLine(b)}

"wasm ÷ native" compares the wasm module (one thread: WebAssembly in a worker has none) with the native
build, whose force pass runs its two parts on two cores; "one core" is the native frame with both parts
on one core, and the ratio beside it the gap that remains between the builds. "Gauss-Newton wasm ÷
native" is Experiment 1's inversion per data frame in wasm over the native one on its pool, and in
brackets over the native one on one core (the same evaluations; from the runs that timed it); its wasm
"÷ forward" divides by the paper model's wasm frame, the model it inverts. This shared machine's own
speed varies from day to day (a frame of the same native arithmetic took 1.4 ms on two cores on 2026-12-20 and 2.5–3.9
ms on 2026-12-22): compare the ratios measured within one run, not times across runs.

**Where a forward frame's time goes** (latest run; \`physics/profile.rs\`: each phase of every substep
timed, one core each side, mean ms per 60 Hz frame; the clock's own cost is in the figures):

${profileTable(b)}

## In the browser

\`node scripts/bench-browser.mjs --json\` (headless Debian chromium, SwiftShader; \`npm run bench\` runs it
unless \`--no-browser\`): the first view of the built site (median of 3; from 2026-12-24-3 until the first
simulated frame is on the screen, before it until that frame's message reached the page, some 0.1–0.4 s
sooner with software GL), the frame-exact export of the
300-frame stimulus at 60 fps, and a 10-minute recording (JawMoCap ping-ponged to 36,000 frames, a 36.8 MB
TRC) loaded, prepared, inverted in two workers and played, with the peak PSS of chromium's processes and,
at the renderer's peak, each page worker's wasm memory (\`facedynWasmBytes\`) and the main thread's JS
heap. Budgets: first view ≤ 1 s, the long recording ≤ 90 s and ≤ 800 MB.

${browserTable(browser)}
${exportLine(browser)}
**Where the long recording's memory goes** (\`node scripts/memory-timeline.mjs\`: every 3 s the PSS of each
chromium process type, each worker's wasm memory and the main thread's heap, then a forced collection;
2026-12-24, the build of run 2026-12-24-4 but for the face's rate while inverting): chromium idle with the page ~500 MB (browser 125, GPU
process ~105–130, utility and zygote 83, the renderer 175–190); while the two workers invert, the core
worker's wasm 84–96 MB and the segment worker's 38–42 MB, the main thread's heap 31–55 MB; the peak comes
at the stitch (the second half's commands, trail and snapshots handed to the core worker, the report and
the playback started): the core worker's wasm 135 MB for good (a module's memory never shrinks), the main
thread's heap ~100 MB of which ~55 MB is garbage a collection frees (all processes 921 MB at the peak of
that run, 811–829 MB after the collection). What is held per frame: the recording and its preparation in the module (~2 KB: two
copies of 41 markers × 3 × f64), the inversion's commands, reports and trail (~1 KB), the targets drawn
on the page (0.5 KB as f32) and the playback's snapshots (0.56 KB). The core worker's module logged at
each step of a run's end (2026-12-25, 36,000 frames): 95.8 MB when the first half is solved, 114.6 after
the second half's part crossed in (1.04 KB a frame, a block of 1,024 frames at a time), 116.0 after the
stitch, 119.1 after the report, and no more after the playback started; before that day's changes the
report alone took it 19.4 MB higher (a per-frame copy of the data in the talker's millimetres) and the
commands' read-out 5.5 MB more (135.4 MB). With the frame reports no longer holding a second copy of the
commands, 114 MB at the end (a timeline of the same day: all processes 822 MB at the peak, 752–770 MB
after a forced collection; the main thread's heap ~100 MB at the peak, ~55 MB of it garbage — the run's
commands made a JS array, the plots' last redraw, the report's message — that a collection frees).

${history}`;
}

const check = process.argv.includes('--check');
if (process.argv[1] === fileURLToPath(import.meta.url)) {
  const all = runs();
  const md = markdown(all);
  const pic = svg(all[all.length - 1].b);
  if (check) {
    const same =
      readFileSync(`${root}docs/results.md`, 'utf8') === md && readFileSync(`${root}docs/fit.svg`, 'utf8') === pic;
    if (!same) {
      console.error('docs/results.md or docs/fit.svg differ from docs/bench/: run node scripts/results.mjs');
      process.exit(1);
    }
  } else {
    writeFileSync(`${root}docs/results.md`, md);
    writeFileSync(`${root}docs/fit.svg`, pic);
  }
}
