// 4 · Invert, "Calibrate to this talker": the talker's profile (tissue stiffness, muscle strengths, a corrective) fitted
// to the prepared recording's training part in a worker of its own (worker/calibration.ts), with
// progress and Cancel; the profile is applied in the core worker and the inversion is run again on it.
import type { App } from '../app/app';
import { checkInvertOptions, type CalibrationResult, type Event } from '../worker/protocol';
import { fmt } from '../page/dom';
import { $, body, clearError, client, send, showError, status } from '../page/page';
import { dropInversion } from '../app/actions';
import { recordingBytes } from '../app/derived';

/** What the calibration fitted and what each round gave on the training part. */
function describe(app: App, r: CalibrationResult, ms: number): string {
  const gains = r.profile.gains.filter(([, g]) => g !== 1).map(([c, g]) => `${c} ×${fmt(g, 2)}`);
  // the tissue stage's judging runs (no effort term, so not comparable with the others) are summed up
  // by what they kept
  const judging = (x: CalibrationResult['rounds'][number]) => x.stage.startsWith('tissue: ');
  const rounds = r.rounds
    .filter((x) => !judging(x))
    .map((x) => `${x.stage} ${fmt(x.train_rms_mm, 2)} mm${x.kept ? '' : ' (not kept)'}`)
    .join(' → ');
  const judged = r.rounds.some(judging);
  const t = r.profile.tissue;
  const tissue = t
    ? `; tissue softened: muscle layer ×${fmt(t.muscle_layer, 2)}, volume ×${fmt(t.volume, 2)}`
    : judged
      ? "; the default face's tissue (a softer one fitted no better)"
      : '';
  const split = app.prepareOptions.get().test_split;
  return (
    `calibrated on ${r.frames} training frames${Number.isFinite(ms) ? ` in ${(ms / 1000).toFixed(1)} s` : ''}: ${rounds} (RMS median, talker's mm); ` +
    `strengths ${gains.length ? gains.join(', ') : "the default face's"}${tissue}${r.profile.corrective ? ', with the corrective' : ''}. ` +
    (typeof split === 'number' && split > 0
      ? 'The results of the next inversion give the test part apart: motion the calibration did not see.'
      : 'No test part was set (2 · Prepare): the next figures are measured on the frames the calibration saw.')
  );
}

/** Wires Calibrate to this talker, its Cancel, the default face's physics, draw the corrective, the
 * worker's progress and result (main.ts calls it once). Handles the command `restoreCalibration`. */
export function createCalibratePanel(app: App) {
  const store = app.steps;
  let running = false;

  const setButtons = () => {
    ($('calibrate') as HTMLButtonElement).disabled = running;
    ($('calibrate-cancel') as HTMLButtonElement).disabled = !running;
    ($('calibrate-clear') as HTMLButtonElement).disabled = running || !store.get('calibration');
    ($('calibrate-progress') as HTMLProgressElement).hidden = !running;
    // the corrective is drawn with the physics unless turned off (the figures include it)
    ($('show-correction') as HTMLInputElement).disabled = running || !store.get('calibration')?.profile.corrective;
  };

  const start = async () => {
    const prep = app.steps.get('preparation');
    const rec = app.steps.get('recording');
    if (!prep || prep.demo)
      return showError(
        'calibrate',
        'prepare a recording first (the demo is synthetic: there is no talker to calibrate to)',
      );
    if (app.run.get().inverting) return showError('calibrate', 'an inversion is running: cancel it first');
    if (!rec) return showError('calibrate', 'the recording is not loaded: import it again');
    const o = app.invertOptions.get();
    const problem = checkInvertOptions(o);
    if (problem) return showError('calibrate', problem);
    let bytes: ArrayBuffer;
    try {
      bytes = await recordingBytes(rec);
    } catch (e) {
      return showError('calibrate', e instanceof Error ? e.message : String(e));
    }
    // another start, an inversion or a new recording while the file was read: this one is dropped
    if (running || app.run.get().inverting || app.steps.get('recording') !== rec) return;
    clearError();
    dropInversion(app, send);
    store.clear('calibration');
    running = true;
    setButtons();
    ($('calibrate-progress') as HTMLProgressElement).value = 0;
    $('calibrate-text').textContent = 'calibrating: inverting the training part on the default face…';
    body.calibrated = '';
    body.calibrating = '1';
    send({ type: 'calibrate', options: o, calibrateJson: '{}', bytes }, [bytes]);
  };

  /** A restored session's calibration, applied to its recording prepared again. */
  const restore = (r: CalibrationResult) => {
    store.set('calibration', r);
    send({ type: 'setProfile', json: JSON.stringify(r.profile) });
    $('calibrate-text').textContent = `restored: ${describe(app, r, NaN)}`;
    body.calibrated = '1';
    setButtons();
  };

  const progress = (e: Extract<Event, { type: 'calibrationProgress' }>) => {
    if (!running) return;
    ($('calibrate-progress') as HTMLProgressElement).value = e.fraction;
    $('calibrate-text').textContent =
      `calibrating: ${e.stage} done (${Math.round(100 * e.fraction)} %) · ${(e.elapsedMs / 1000).toFixed(1)} s`;
  };

  const calibrated = (e: Extract<Event, { type: 'calibrated' }>) => {
    const was = running;
    running = false;
    body.calibrating = '';
    if (!e.resultJson) {
      if (was)
        $('calibrate-text').textContent =
          e.ended === 'cancelled'
            ? `calibration cancelled after ${(e.elapsedMs / 1000).toFixed(1)} s: the face keeps the default face's physics`
            : e.ended === 'failed'
              ? 'the calibration failed (see the message above): the face is unchanged'
              : '';
      setButtons();
      return;
    }
    const r = JSON.parse(e.resultJson) as CalibrationResult;
    store.set('calibration', r);
    $('calibrate-text').textContent = describe(app, r, e.elapsedMs);
    status.textContent = "calibrated to the talker: invert again to see the fit on the talker's face";
    body.calibrated = '1';
    setButtons();
  };

  app.commands.restoreCalibration.handle(restore);
  client.on('calibrationProgress', progress);
  client.on('calibrated', calibrated);
  $('calibrate').addEventListener('click', start);
  $('show-correction').addEventListener('change', (ev) => {
    const on = (ev.target as HTMLInputElement).checked;
    send({ type: 'showCorrection', on });
    body.correctionShown = on ? '1' : '0';
  });
  $('calibrate-cancel').addEventListener('click', () => send({ type: 'cancelCalibration' }));
  $('calibrate-clear').addEventListener('click', () => {
    dropInversion(app, send);
    store.clear('calibration');
    send({ type: 'clearCalibration' });
  });
  // a new recording, preparation or correspondences clear the calibration (the worker drops its profile)
  store.subscribe('calibration', (v) => {
    setButtons();
    if (v) return;
    body.calibrated = '';
    if (!running) $('calibrate-text').textContent = '';
    setButtons();
  });
}
