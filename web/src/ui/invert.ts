// 4 · Invert: the solver's options, progress (frames, RMS, evaluations, time left) and Cancel.
import { S } from '../app/state';
import { persist } from '../app/persist';
import { checkInvertOptions, type Event, type InvertOptions } from '../worker/protocol';
import { fmt } from './dom';
import { $, body, clearError, nc, num, openSection, send, showError, status } from './page';
import { drawResultPlots, renderResults, setExports } from './results';
import { setTransport } from './transport';
import { pairs } from '../app/derived';

/** The form's inversion options. */
export function invertOptions(): InvertOptions {
  return {
    solver: ($('solver') as HTMLSelectElement).value as InvertOptions['solver'],
    constraint: ($('constraint') as HTMLSelectElement).value as InvertOptions['constraint'],
    w_size: num('w-size'),
    w_change: num('w-change'),
  };
}

let runs = 0;

/** Leaves the inversion running or shown (its later events are dropped): a step before it changed. */
export function dropInversion() {
  if (S.inverting) send({ type: 'cancel' });
  S.run = 0;
  S.inverting = false;
  S.result = null;
  // (setting the inversion to null clears its figures from the page and the dataset: results.ts)
  ($('cancel') as HTMLButtonElement).disabled = true;
  $('progress-text').textContent = '';
  ($('progress') as HTMLProgressElement).value = 0;
}

/** Starts an inversion (or resumes one after the frames in `resume`). */
export function startInversion(resume: Float64Array | null) {
  if (!S.prep) return showError('invert', 'load a recording (or the demo) first');
  if (S.inverting) return;
  const o = invertOptions();
  const problem = checkInvertOptions(o);
  if (problem) return showError('invert', problem);
  if (pairs().tracked.length === 0) return showError('invert', 'no tracked marker: set at least one correspondence');
  clearError();
  S.tourStart = null; // the explorer's tour ends
  S.stimulus = null;
  S.result = {
    commands: resume ? Array.from(resume) : [],
    rms: [],
    report: null,
    jaw: null,
    done: false,
    options: o,
    elapsedMs: 0,
  };
  S.resumedFrom = resume ? resume.length / nc() : 0;
  S.inverting = true;
  S.mode = 'invert';
  ($('cancel') as HTMLButtonElement).disabled = false;
  ($('invert') as HTMLButtonElement).disabled = true;
  S.run = ++runs;
  // `?segments=N` caps a long recording's parallel segments (1: one worker, as the benchmark compares)
  const cap = Number(new URLSearchParams(location.search).get('segments') ?? NaN);
  send({
    type: 'invert',
    options: o,
    resume: resume ?? undefined,
    run: S.run,
    segments: Number.isInteger(cap) && cap >= 1 ? cap : undefined,
  });
  status.textContent = resume ? `resuming the inversion after frame ${resume.length / nc()}…` : 'inverting…';
  body.invertDone = '';
  persist('inverting');
}

/** The core refused to start the inversion (its options, the correspondences): its message is shown and
 * the form is back as it was. */
export function onInvertFailed(message: string) {
  if (S.inverting) {
    S.inverting = false;
    S.run = 0;
    S.result = null;
    ($('cancel') as HTMLButtonElement).disabled = true;
    ($('invert') as HTMLButtonElement).disabled = false;
    status.textContent = 'the inversion did not start';
  }
  showError('invert', message);
}

export function onProgress(e: Extract<Event, { type: 'progress' }>) {
  const result = S.result;
  if (!result || e.run !== S.run) return;
  // replace from `from` (a resumed run starts after the frames it was given)
  result.commands.length = nc() * e.from;
  result.commands.push(...e.newCommands);
  result.rms.length = Math.min(result.rms.length, e.from);
  while (result.rms.length < e.from) result.rms.push(NaN);
  result.rms.push(...e.rmsSeries);
  // a parallel run solves later segments at the same time: `solved` counts them, `done` the frames
  // from 0 on (the ones saved for a resume)
  const solved = Math.min(e.total, e.solved);
  const solvedHere = solved - S.resumedFrom;
  const left = ((e.total - solved) * e.elapsedMs) / Math.max(1, solvedHere);
  body.progressDone = String(solved);
  body.invertWorkers = String(e.workers);
  if (performance.now() - S.lastSave > 150) persist('inverting');
  if (performance.now() - S.lastProgressUi < 200 && solved < e.total) return;
  S.lastProgressUi = performance.now();
  ($('progress') as HTMLProgressElement).value = solved / e.total;
  const on = e.workers > 1 ? ` · ${e.workers} workers` : '';
  $('progress-text').textContent =
    `${solved} / ${e.total} frames${on} · RMS ${fmt(e.rms)} mm · ${(e.evals / Math.max(1, e.done)).toFixed(1)} evals/frame · ${(e.elapsedMs / 1000).toFixed(1)} s · ~${(left / 1000).toFixed(0)} s left`;
  status.textContent =
    e.workers > 1
      ? `inverting: ${solved} of ${e.total} frames in ${e.workers} segments at once`
      : `inverting: frame ${e.done} of ${e.total}`;
  if (performance.now() - S.lastPlot > 400) {
    S.lastPlot = performance.now();
    drawResultPlots();
  }
}

export function onInverted(e: Extract<Event, { type: 'inverted' }>) {
  if (e.run !== S.run) return;
  S.inverting = false;
  ($('cancel') as HTMLButtonElement).disabled = true;
  ($('invert') as HTMLButtonElement).disabled = false;
  const report = JSON.parse(e.reportJson);
  const o = S.result?.options ?? invertOptions();
  S.result = {
    commands: Array.from(e.commands),
    rms: report.rms_mm ?? [],
    report,
    jaw: e.jaw,
    jawShift: e.jawShift,
    done: true,
    options: o,
    elapsedMs: e.elapsedMs,
  };
  // a run cancelled by a move to the explorer stays in the explorer (its frames ready to play)
  if (S.mode !== 'explore') {
    S.mode = 'playback';
    S.playing = true;
  }
  setTransport(e.jaw.length);
  drawResultPlots();
  renderResults();
  setExports(e.jaw.length > 0);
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
  persist('done');
}

/** The frames the core solved again from a safer seed after their first try failed, said in one line. */
function recoveryNote(recoveries: { frame: number; seed: string }[] | undefined): string {
  if (!recoveries?.length) return '';
  const shown = recoveries.slice(0, 3).map((r) => `${r.frame} (from ${r.seed})`);
  const more = recoveries.length > 3 ? ` and ${recoveries.length - 3} more` : '';
  return ` — ${recoveries.length} frame(s) solved again after a failed try: ${shown.join(', ')}${more}`;
}

/** Wires 4 · Invert's Invert and Cancel (main.ts calls it once). */
export function createInvertPanel() {
  $('invert').addEventListener('click', () => startInversion(null));
  $('cancel').addEventListener('click', () => send({ type: 'cancel' }));
}
