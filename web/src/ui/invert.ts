// 4 · Invert: the solver's options, progress (frames, RMS, evaluations, time left) and Cancel.
import { S } from '../app/state';
import { persist } from '../app/persist';
import { checkInvertOptions, type Event, type InvertOptions } from '../worker/protocol';
import { fmt } from './dom';
import { $, body, clearError, nc, num, openSection, send, showError, status } from './page';
import { pairs } from './correspondences';
import { drawResultPlots, renderResults, setExports } from './results';
import { setTransport } from './transport';
import { stopTour } from './explorer';

/** The form's inversion options. */
export function invertOptions(): InvertOptions {
  return {
    solver: ($('solver') as HTMLSelectElement).value as InvertOptions['solver'],
    constraint: ($('constraint') as HTMLSelectElement).value as InvertOptions['constraint'],
    w_size: num('w-size'),
    w_change: num('w-change'),
  };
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
  stopTour();
  S.stimulus = null;
  S.result = { commands: resume ? Array.from(resume) : [], rms: [], report: null, jaw: null, done: false, options: o, elapsedMs: 0 };
  S.resumedFrom = resume ? resume.length / nc() : 0;
  S.inverting = true;
  S.mode = 'invert';
  ($('cancel') as HTMLButtonElement).disabled = false;
  ($('invert') as HTMLButtonElement).disabled = true;
  send({ type: 'invert', options: o, resume: resume ?? undefined });
  status.textContent = resume ? `resuming the inversion after frame ${resume.length / nc()}…` : 'inverting…';
  body.invertDone = '';
  persist('inverting');
}
$('invert').addEventListener('click', () => startInversion(null));
$('cancel').addEventListener('click', () => send({ type: 'cancel' }));

export function onProgress(e: Extract<Event, { type: 'progress' }>) {
  const result = S.result;
  if (!result) return;
  // replace from `from` (a resumed run starts after the frames it was given)
  result.commands.length = nc() * e.from;
  result.commands.push(...e.newCommands);
  result.rms.length = Math.min(result.rms.length, e.from);
  while (result.rms.length < e.from) result.rms.push(NaN);
  result.rms.push(...e.rmsSeries);
  const solvedHere = e.done - S.resumedFrom;
  const left = ((e.total - e.done) * e.elapsedMs) / Math.max(1, solvedHere);
  body.progressDone = String(e.done);
  if (performance.now() - S.lastSave > 150) persist('inverting');
  if (performance.now() - S.lastProgressUi < 200 && e.done < e.total) return;
  S.lastProgressUi = performance.now();
  ($('progress') as HTMLProgressElement).value = e.done / e.total;
  $('progress-text').textContent = `${e.done} / ${e.total} frames · RMS ${fmt(e.rms)} mm · ${(e.evals / Math.max(1, e.done)).toFixed(1)} evals/frame · ${(e.elapsedMs / 1000).toFixed(1)} s · ~${(left / 1000).toFixed(0)} s left`;
  status.textContent = `inverting: frame ${e.done} of ${e.total}`;
  if (performance.now() - S.lastPlot > 400) {
    S.lastPlot = performance.now();
    drawResultPlots();
  }
}

export function onInverted(e: Extract<Event, { type: 'inverted' }>) {
  S.inverting = false;
  ($('cancel') as HTMLButtonElement).disabled = true;
  ($('invert') as HTMLButtonElement).disabled = false;
  const report = JSON.parse(e.reportJson);
  const o = S.result?.options ?? invertOptions();
  S.result = { commands: Array.from(e.commands), rms: report.rms_mm ?? [], report, jaw: e.jaw, done: true, options: o, elapsedMs: e.elapsedMs };
  S.mode = 'playback';
  S.playing = true;
  setTransport(e.jaw.length);
  drawResultPlots();
  renderResults();
  setExports(e.jaw.length > 0);
  const n = e.jaw.length;
  const fps = n / Math.max(1e-3, e.elapsedMs / 1000);
  status.textContent = e.stopped ? `stopped: ${e.stopped} — ${n} frames kept` : `inverted ${n} frames in ${(e.elapsedMs / 1000).toFixed(1)} s (${fps.toFixed(0)} frames/s) — playing`;
  if (e.stopped && !/cancelled/.test(e.stopped)) showError('inversion', e.stopped);
  body.invertDone = String(n);
  body.invertFps = fps.toFixed(1);
  openSection('sec-results');
  persist('done');
}
