// 4 · Invert: the solver's options (the form writes the model's `invertOptions`), progress (frames, RMS,
// evaluations, time left) and Cancel.
import type { App } from '../app/app';
import { checkInvertOptions, type Event, type InvertOptions } from '../worker/protocol';
import { fmt, numbers } from '../page/dom';
import { $, body, clearError, client, num, openSection, send, showError, status } from '../page/page';
import { controls, pairs } from '../app/derived';

/** The frames the core solved again from a safer seed after their first try failed, said in one line. */
function recoveryNote(recoveries: { frame: number; seed: string }[] | undefined): string {
  if (!recoveries?.length) return '';
  // a seed's name, or a rewind's account of itself (`rewound 30 frames: …`)
  const shown = recoveries.slice(0, 3).map((r) => `${r.frame} (${/^rewound/.test(r.seed) ? '' : 'from '}${r.seed})`);
  const more = recoveries.length > 3 ? ` and ${recoveries.length - 3} more` : '';
  return ` — ${recoveries.length} frame(s) solved again after a failed try: ${shown.join(', ')}${more}`;
}

/** The form's fields as options. */
function formOptions(): InvertOptions {
  return {
    solver: ($('solver') as HTMLSelectElement).value as InvertOptions['solver'],
    constraint: ($('constraint') as HTMLSelectElement).value as InvertOptions['constraint'],
    w_size: num('w-size'),
    w_change: num('w-change'),
  };
}

/** Shows options in the form, both weights in one notation (String() writes 0.000001 but 1e-7). */
function showOptions(o: InvertOptions) {
  const text = (v: number) => (v !== 0 && Math.abs(v) < 1e-3 ? v.toExponential() : String(v));
  ($('solver') as HTMLSelectElement).value = o.solver;
  ($('constraint') as HTMLSelectElement).value = o.constraint;
  ($('w-size') as HTMLInputElement).value = text(o.w_size);
  ($('w-change') as HTMLInputElement).value = text(o.w_change);
}

/** The panel's own counters: the runs started, when the progress line was last redrawn. */
interface Counters {
  runs: number;
  lastProgressUi: number;
}

/** Invert and Cancel as the run is: Invert needs a preparation and no run going. */
function setRunning(app: App, on: boolean) {
  ($('cancel') as HTMLButtonElement).disabled = !on;
  ($('invert') as HTMLButtonElement).disabled = on || !app.steps.get('preparation');
}

/** Starts an inversion (or resumes one after the frames in `resume`). */
function start(app: App, counters: Counters, resume: Float64Array | null) {
  if (!app.steps.get('preparation')) return showError('invert', 'load a recording (or the demo) first');
  if (app.run.get().inverting) return;
  const o = app.invertOptions.get();
  const problem = checkInvertOptions(o);
  if (problem) return showError('invert', problem);
  if (pairs(app).tracked.length === 0) return showError('invert', 'no tracked marker: set at least one correspondence');
  clearError();
  app.steps.set('stimulus', null);
  app.steps.set('inversion', {
    commands: resume ? numbers(resume) : [],
    rms: [],
    report: null,
    jaw: null,
    done: false,
    options: o,
    elapsedMs: 0,
  });
  const id = ++counters.runs;
  app.run.set({ id, inverting: true, resumedFrom: resume ? resume.length / controls(app) : 0 });
  app.mode.set('invert');
  setRunning(app, true);
  // `?segments=N` caps a long recording's parallel segments (1: one worker, as the benchmark compares)
  const cap = Number(new URLSearchParams(location.search).get('segments') ?? NaN);
  send({
    type: 'invert',
    options: o,
    resume: resume ?? undefined,
    run: id,
    segments: Number.isInteger(cap) && cap >= 1 ? cap : undefined,
    // on a software rasteriser each draw of the solved face takes ~70 ms of a core the inversion's workers
    // share: shown twice a second, a 6,000-frame take inverted 16–26 % sooner on two cores (measured)
    faceEveryMs: document.querySelector<HTMLCanvasElement>('canvas[data-gl]')?.dataset.gl === 'software' ? 500 : 150,
  });
  status.textContent = resume ? `resuming the inversion after frame ${resume.length / controls(app)}…` : 'inverting…';
  body.invertDone = '';
}

/** The core refused to start the inversion (its options, the correspondences): its message is shown and
 * the form is back as it was. */
function failed(app: App, message: string) {
  if (app.run.get().inverting) {
    app.run.set({ id: 0, inverting: false, resumedFrom: 0 });
    app.steps.set('inversion', null);
    status.textContent = 'the inversion did not start';
  }
  showError('invert', message);
}

/** A part of the run: its commands added in place (announced: persistence saves them, the plots
 * redraw), the progress line at most every 200 ms. */
function progress(app: App, counters: Counters, e: Extract<Event, { type: 'progress' }>) {
  const result = app.steps.get('inversion');
  const run = app.run.get();
  if (!result || e.run !== run.id) return;
  const nc = controls(app);
  // replace from `from` (a resumed run starts after the frames it was given)
  result.commands.length = nc * e.from;
  result.commands.push(...e.newCommands);
  result.rms.length = Math.min(result.rms.length, e.from);
  while (result.rms.length < e.from) result.rms.push(NaN);
  result.rms.push(...e.rmsSeries);
  app.steps.signals.inversion.touch();
  // a parallel run solves later segments at the same time: `solved` counts them, `done` the frames
  // from 0 on (the ones saved for a resume)
  const solved = Math.min(e.total, e.solved);
  body.progressDone = String(solved);
  body.invertWorkers = String(e.workers);
  if (performance.now() - counters.lastProgressUi < 200 && solved < e.total) return;
  counters.lastProgressUi = performance.now();
  const left = ((e.total - solved) * e.elapsedMs) / Math.max(1, solved - run.resumedFrom);
  ($('progress') as HTMLProgressElement).value = solved / e.total;
  const on = e.workers > 1 ? ` · ${e.workers} workers` : '';
  $('progress-text').textContent =
    `${solved} / ${e.total} frames${on} · RMS ${fmt(e.rms)} mm · ${(e.evals / Math.max(1, e.done)).toFixed(1)} evals/frame · ${(e.elapsedMs / 1000).toFixed(1)} s · ~${(left / 1000).toFixed(0)} s left`;
  status.textContent =
    e.workers > 1
      ? `inverting: ${solved} of ${e.total} frames in ${e.workers} segments at once`
      : `inverting: frame ${e.done} of ${e.total}`;
}

/** The run ended (done, stopped or cancelled): its result becomes the inversion, and plays. */
function inverted(app: App, e: Extract<Event, { type: 'inverted' }>) {
  if (e.run !== app.run.get().id) return;
  app.run.set({ ...app.run.get(), inverting: false });
  setRunning(app, false);
  const report = JSON.parse(e.reportJson);
  // a run cancelled by a move to the explorer stays in the explorer (its frames ready to play)
  if (app.mode.get() !== 'explore') {
    app.mode.set('playback');
    app.playing.set(true);
  }
  app.steps.set('inversion', {
    commands: numbers(e.commands),
    // the talker's mm, as the progress showed them and the results' Table III summarises them
    rms: (report.evaluation?.frame_rms_mm ?? report.rms_mm ?? []).map((v: number | null) => v ?? NaN),
    report,
    jaw: e.jaw,
    jawShift: e.jawShift,
    done: true,
    options: app.steps.get('inversion')?.options ?? app.invertOptions.get(),
    elapsedMs: e.elapsedMs,
  });
  const n = e.jaw.length;
  const fps = n / Math.max(1e-3, e.elapsedMs / 1000);
  status.textContent =
    (e.stopped
      ? `stopped: ${e.stopped} — ${n} frames kept`
      : `inverted ${n} frames in ${(e.elapsedMs / 1000).toFixed(1)} s (${fps.toFixed(0)} frames/s) — playing`) +
    recoveryNote(report.recoveries);
  if (e.stopped && !/cancelled/.test(e.stopped)) showError('inversion', e.stopped);
  body.invertDone = String(n);
  body.invertFps = fps.toFixed(1);
  openSection('sec-results');
}

/** The form writes the model as it is edited (its text stays as typed); options set elsewhere (a
 * recording's defaults, the demo's, a restored session's) are shown in it. */
function bindForm(app: App) {
  let editing = false;
  const edited = () => {
    editing = true;
    app.invertOptions.set(formOptions());
    editing = false;
  };
  app.invertOptions.subscribe((o) => {
    if (!editing) showOptions(o);
  });
  edited();
  for (const id of ['solver', 'constraint', 'w-size', 'w-change'])
    for (const ev of ['input', 'change']) $(id).addEventListener(ev, edited);
}

/** Wires 4 · Invert: the form, Invert and Cancel, the worker's progress and result (main.ts calls it
 * once). Handles the command `invert`. */
export function createInvertPanel(app: App) {
  const counters: Counters = { runs: 0, lastProgressUi: 0 };
  app.commands.invert.handle((resume) => start(app, counters, resume));
  bindForm(app);
  $('invert').addEventListener('click', () => start(app, counters, null));
  $('cancel').addEventListener('click', () => send({ type: 'cancel' }));
  // a preparation makes the inversion possible; a dropped run leaves no progress behind
  app.steps.subscribe('preparation', () => setRunning(app, app.run.get().inverting));
  app.run.subscribe((r) => {
    if (r.id !== 0) return;
    setRunning(app, false);
    $('progress-text').textContent = '';
    ($('progress') as HTMLProgressElement).value = 0;
  });
  client.on('progress', (e) => progress(app, counters, e));
  client.on('inverted', (e) => inverted(app, e));
  client.on('error', (e) => {
    if (e.where === 'invert') failed(app, e.message);
  });
}
