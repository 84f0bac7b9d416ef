// 5 · Results: the commands and jaw per frame and the RMS over time (click a plot to seek), the
// Table III summary, per-marker ρ for tracked and held-out markers, Table I for the demo (from the
// core's report), and the exports.
import type { App, Result } from '../app/app';
import { MODEL_ID } from '../app/link';
import type { EvaluationPart, Event, Fit, InversionReport, ModelInfo } from '../worker/protocol';
import { download, el, fmt, table } from '../page/dom';
import { createPlot, controlColors, NO_RUN, type Plot } from '../page/plots';
import { $, body, client, showError } from '../page/page';
import { baseName, pairs } from '../app/derived';

/** The exports a stimulus alone makes (a link opened: no fit, no recording's markers). */
const STIMULUS_EXPORTS = [
  'export-commands',
  'copy-link',
  'video',
  'pngs',
  'export-video',
  'export-set',
  'export-set-files',
  'export-bundle',
];
/** Every export an inversion makes. */
const EXPORTS = [...STIMULUS_EXPORTS, 'export-nodes', 'export-c3d', 'export-trc', 'export-glb', 'export-report'];
function setExports(on: boolean, ids: string[] = EXPORTS) {
  for (const id of ids) ($(id) as HTMLButtonElement).disabled = !on;
}
function setResultsEmpty() {
  $('results').replaceChildren(el('p', { class: 'hint' }, 'Invert a recording to see the fit.'));
  setExports(false);
}

/** The core's report of an inversion: Table III, the jaw, the training and test parts, ρ per marker,
 * Table I for the demo. */
function renderResults(result: Result) {
  if (!result.report) return;
  const r = result.report as unknown as InversionReport;
  const ev = r.evaluation;
  const t3 = ev.table3;
  const fits = (list: Fit[]) =>
    table(
      ['marker', 'node', 'ρ (eq. 7)', 'RMS mm'],
      list.map((f) => [f.marker, String(f.node), fmt(f.rho), fmt(f.rms_mm, 2)]),
    );
  const parts: Node[] = [
    el('h3', {}, "RMS error per frame (Table III, the talker's mm)"),
    t3
      ? table(
          ['min', 'Q1', 'median', 'Q3', 'max', 'movement'],
          [[t3.min, t3.q1, t3.median, t3.q3, t3.max, t3.movement].map((x) => fmt(x))],
        )
      : el('p', {}, '–'),
    ...(r.jaw?.deg
      ? [
          el(
            'p',
            {},
            `jaw: ${fmt(r.jaw.deg[0], 1)} … ${fmt(r.jaw.deg[1], 1)}°${r.jaw.solved ? ' (solved by the inversion beside the commands: no jaw markers)' : ''}${r.jaw.protrusion_mm && (r.jaw.protrusion_mm[0] !== 0 || r.jaw.protrusion_mm[1] !== 0) ? `, protrusion ${fmt(r.jaw.protrusion_mm[0], 1)} … ${fmt(r.jaw.protrusion_mm[1], 1)} mm, sideways ${fmt(r.jaw.lateral_mm?.[0] ?? 0, 1)} … ${fmt(r.jaw.lateral_mm?.[1] ?? 0, 1)} mm` : ''}`,
          ),
        ]
      : []),
    ...splitParts(ev.train, ev.test),
    el('h3', {}, `Tracked markers — mean ρ ${fmt(ev.mean_rho_tracked)}`),
    fits(ev.tracked),
    el('h3', {}, `Held-out markers — mean ρ ${fmt(ev.mean_rho_held_out)}`),
    ev.held_out.length
      ? fits(ev.held_out)
      : el(
          'p',
          { class: 'hint' },
          'none: give some markers the role held-out to test the model on markers it was not fitted to',
        ),
  ];
  // a synthetic recording (the demo) knows its true commands: the core reports Table I
  if (r.table1)
    parts.unshift(
      el('h3', {}, 'Commands recovered (Table I: r synthetic vs inverted)'),
      table(
        ['control', 'r'],
        r.table1.map(([name, v]) => [name, fmt(v)]),
      ),
    );
  $('results').replaceChildren(...parts);
  body.meanRhoHeldOut = String(ev.mean_rho_held_out ?? '');
  body.rmsMedian = String(t3?.median ?? '');
  body.testRmsMedian = String(ev.test?.table3?.median ?? '');
}

/** With a test split: the part the fit saw and the part it did not, each beside the data-only floor
 * (PCA of the training part's displacements with as many numbers per frame as the fit has). */
function splitParts(train: EvaluationPart | null, test: EvaluationPart | null): Node[] {
  if (!train || !test) return [];
  const row = (name: string, p: EvaluationPart) => [
    name,
    `${p.frames[0]}–${p.frames[1] - 1}`,
    fmt(p.table3?.median ?? null, 2),
    p.rms_over_movement === null ? '–' : `${Math.round(100 * p.rms_over_movement)} %`,
    fmt(p.pca_floor_mm, 2),
    p.over_pca_floor === null ? '–' : `×${fmt(p.over_pca_floor, 2)}`,
    fmt(p.mean_rho_tracked),
    fmt(p.mean_rho_held_out),
  ];
  return [
    el('h3', {}, 'Training and test parts'),
    el(
      'p',
      { class: 'hint' },
      'The preparation chose its setup, and a calibration its parameters, on the training part only: the test part is motion no fitting stage saw. The floor is the best data-only linear model with as many numbers per frame as the fit (PCA of the training part).',
    ),
    table(
      [
        'part',
        'frames',
        'RMS median mm',
        'of movement',
        `floor mm (k = ${test.pca_k})`,
        'over floor',
        'ρ tracked',
        'ρ held-out',
      ],
      [row('training', train), row('test', test)],
    ),
  ];
}

function csvName(s: string) {
  return /[",\n]/.test(s) ? `"${s.replace(/"/g, '""')}"` : s;
}
/** The markers' replayed nodes as a motion file other tools open, under the markers' names. */
async function exportMotion(app: App, format: 'c3d' | 'trc') {
  const result = app.steps.get('inversion');
  const prep = app.steps.get('preparation');
  if (!result || !prep) return;
  const p = pairs(app);
  const list = [...p.tracked, ...p.heldOut];
  try {
    const e = await client.request(
      { type: 'motionFile', format, nodes: list.map((x) => x[1]), names: list.map(([k]) => prep.names[k]), id: 0 },
      'motionFile',
    );
    download(`${baseName(app)}-face.${format}`, e.bytes, format === 'c3d' ? 'application/octet-stream' : 'text/plain');
  } catch (err) {
    showError('export', err instanceof Error ? err.message : String(err));
  }
}

/** The result plots: the commands and the jaw, the RMS per frame. */
interface Plots {
  act: Plot | null;
  rms: Plot | null;
}

/** The result plots for the model's controls (made again when the worker rebuilds its engine on
 * another muscle set). */
function createPlots(app: App, plots: Plots, info: ModelInfo) {
  const seek = (i: number) => app.commands.seek.call(i);
  plots.act?.destroy();
  plots.rms?.destroy();
  plots.act = createPlot(
    $('plot-act'),
    'commands (inverted)',
    [...info.control_names, 'jaw (°/10)'],
    [...controlColors(info.controls), '#ffffff'],
    'M̄',
    seek,
  );
  plots.rms = createPlot($('plot-rms'), 'RMS error of the tracked markers', ['RMS'], ['#ff6b6b'], 'mm', seek);
}

/** The commands, the jaw and the RMS per frame of the inversion (running or done) or the link. */
function drawPlots(app: App, plots: Plots) {
  const result = app.steps.get('inversion');
  const info = app.engine.get()?.info;
  if (!info || !plots.act || !plots.rms) return;
  // nothing inverted (or the inversion cleared): no curve of the run before, or of the demo, stays
  if (!result) {
    plots.act.set(NO_RUN);
    plots.rms.set(NO_RUN);
    return;
  }
  // commands of another muscle set than the engine's: drawn when the engine says 'ready' on theirs
  const nc = info.controls;
  if (result.commands.length % nc !== 0) return;
  const frames = result.commands.length / nc;
  // the jaw the commands play with: the inversion's (solved when the recording had no jaw markers, or
  // a link's) before the preparation's; in tenths of a degree beside the commands
  const jaw = result.jaw ?? app.steps.get('preparation')?.jaw ?? null;
  const jawTenths = jaw ? { values: jaw, scale: 180 / Math.PI / 10 } : { values: [0], stride: 0 };
  const rateHz = info.frame_rate_hz;
  const commands = Array.from({ length: nc }, (_, c) => ({ values: result.commands, offset: c, stride: nc }));
  plots.act.set({ frames, rateHz, series: [...commands, jawTenths] });
  plots.rms.set({ frames, rateHz, series: [{ values: result.rms }] });
}

/** The commands per frame as CSV: time, each control, the jaw (and its translation when it moves). */
function exportCommands(app: App) {
  const result = app.steps.get('inversion');
  const info = app.engine.get()?.info;
  if (!result || !info) return;
  const n = result.commands.length / info.controls;
  const jaw = result.jaw ?? new Float64Array(n);
  // the 3-DOF jaw's translation in two more columns (as `facedyn batch` writes them), only when it moves
  const shift = result.jawShift?.length ? result.jawShift : null;
  const lines = [
    [
      'frame',
      'time_s',
      ...info.control_names,
      'jaw_deg',
      ...(shift ? ['jaw_protrusion_mm', 'jaw_lateral_mm'] : []),
    ].join(','),
  ];
  for (let k = 0; k < n; k++)
    lines.push(
      [
        k,
        (k / info.frame_rate_hz).toString(),
        ...result.commands.slice(info.controls * k, info.controls * (k + 1)),
        ((jaw[k] * 180) / Math.PI).toString(),
        ...(shift ? [(shift[2 * k] * 1000).toString(), (shift[2 * k + 1] * 1000).toString()] : []),
      ].join(','),
    );
  download(`${baseName(app)}-commands.csv`, lines.join('\n') + '\n', 'text/csv');
}

/** The tracked and held-out markers' replayed nodes per frame as CSV, in mm. */
async function exportNodes(app: App) {
  const result = app.steps.get('inversion');
  const prep = app.steps.get('preparation');
  const info = app.engine.get()?.info;
  if (!result || !prep || !info) return;
  const p = pairs(app);
  const list = [...p.tracked, ...p.heldOut];
  let e: Extract<Event, { type: 'nodeTrajectories' }>;
  try {
    e = await client.request({ type: 'nodeTrajectories', nodes: list.map((x) => x[1]), id: 0 }, 'nodeTrajectories');
  } catch (err) {
    return showError('export', err instanceof Error ? err.message : String(err));
  }
  const head = [
    'frame',
    'time_s',
    ...list.flatMap(([k, n]) => ['x', 'y', 'z'].map((a) => csvName(`${prep.names[k]}@${n}_${a}_mm`))),
  ];
  const lines = [head.join(',')];
  for (let f = 0; f < e.frames; f++) {
    const row: (string | number)[] = [f, f / info.frame_rate_hz];
    for (let j = 0; j < list.length; j++)
      for (let a = 0; a < 3; a++) row.push(e.data[(f * list.length + j) * 3 + a] * 1000);
    lines.push(row.join(','));
  }
  download(`${baseName(app)}-nodes.csv`, lines.join('\n') + '\n', 'text/csv');
}

/** Everything the inversion was made of and gave, as JSON: the recording, the preparation, the
 * correspondences, the options and the core's report. */
function exportReport(app: App) {
  const result = app.steps.get('inversion');
  const rec = app.steps.get('recording');
  const prep = app.steps.get('preparation');
  const info = app.engine.get()?.info;
  if (!result) return;
  const report = {
    facedyn: { model: MODEL_ID, version: info?.version },
    recording: rec ? { name: rec.name, ...rec.summary } : prep?.demo ? 'demo: Experiment 1 (synthetic)' : null,
    preparation: { options: app.prepareOptions.get(), report: prep?.report ?? null },
    correspondences: { ...pairs(app), names: prep?.names },
    inversion: { options: result.options, seconds: result.elapsedMs / 1000, report: result.report },
    created: new Date().toISOString(),
    prep: { frames: prep?.frames },
  };
  download(`${baseName(app)}-report.json`, JSON.stringify(report, null, 1), 'application/json');
}

/** Wires 5 · Results: its redraws on the inversion and the stimulus, and its exports (main.ts calls it once). */
export function createResultsPanel(app: App) {
  const plots: Plots = { act: null, rms: null };
  app.engine.subscribe((engine) => {
    if (!engine) return;
    createPlots(app, plots, engine.info);
    drawPlots(app, plots);
  });
  app.frame.subscribe((k) => {
    plots.act?.mark(k);
    plots.rms?.mark(k);
  });
  // the inversion as it runs (changed in place) and done; a stimulus link's commands are one without a
  // report or markers: only what a stimulus makes is exported. Cleared (a new recording, preparation,
  // correspondences, or the demo): none of its figures stays on the page or in the automation surface
  let lastPlot = 0;
  app.steps.subscribe('inversion', (v) => {
    // a running inversion's plots redraw at most every 400 ms
    if (v && !v.done && performance.now() - lastPlot < 400) return;
    lastPlot = performance.now();
    drawPlots(app, plots);
    if (!v) {
      setResultsEmpty();
      for (const k of ['invertDone', 'invertFps', 'rmsMedian', 'meanRhoHeldOut', 'progressDone', 'invertWorkers'])
        delete body[k];
      return;
    }
    if (!v.done) return;
    if (v.report) {
      renderResults(v);
      setExports((v.jaw?.length ?? 0) > 0);
    } else {
      setExports(false);
      setExports(true, STIMULUS_EXPORTS);
    }
  });
  app.steps.subscribe('stimulus', (v) => {
    if (!v) delete body.stimulus;
  });
  $('export-commands').addEventListener('click', () => exportCommands(app));
  $('export-nodes').addEventListener('click', () => void exportNodes(app));
  $('export-c3d').addEventListener('click', () => exportMotion(app, 'c3d'));
  $('export-trc').addEventListener('click', () => exportMotion(app, 'trc'));
  $('export-report').addEventListener('click', () => exportReport(app));
}
