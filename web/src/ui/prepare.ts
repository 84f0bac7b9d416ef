// 2 · Prepare: the form's options go to the core's preparation; its report (steps, head-fit residual,
// jaw range, gaps, warnings) is shown and the prepared targets become what is inverted.
import { S, store } from '../app/state';
import type { PrepReport } from '../worker/protocol';
import { persist } from '../app/persist';
import { createPlot, type Plot } from './plots';
import { el, fmt } from './dom';
import { $, body, clearError, num, openSection, send, showError, status, viewer } from './page';
import { applyCorrespondences, markerViews, renderCorrespondences } from './correspondences';
import { dropInversion, startInversion } from './invert';
import { restoreCalibration } from './calibrate';
import { setDefaultFace, setHeadChoice } from './transport';

/** The core's preparation report (`Prepared::report_json`). */
const plots: { head: Plot | null } = { head: null };

function prepareOptions(): Record<string, unknown> {
  const multi = (id: string) => Array.from(($(id) as HTMLSelectElement).selectedOptions).map((o) => o.value);
  const lp = ($('lowpass') as HTMLInputElement).value;
  // none chosen, or the core's last choice: the core finds the head and jaw markers (and the rest
  // frame) in the data again — from the training part alone when there is a test part, so a choice
  // made on frames that are now test frames is never carried over
  const pick = (id: string) => (multi(id).length && $(id).dataset.chosen !== 'data' ? multi(id) : null);
  const o: Record<string, unknown> = {
    head: pick('head'),
    jaw: pick('jaw'),
    jaw_dof: Number(($('jaw-dof') as HTMLSelectElement).value),
    held_out: multi('held'),
    frame_range: [num('first'), num('last')],
    fill_gaps: num('fill'),
    amplitude: num('amplitude'),
    time_scale: num('time-scale'),
    adapt: ($('adapt') as HTMLInputElement).checked,
    // the page's own key (the core's split is set beside the options): the share kept out of every fit
    test_split: num('test-split') / 100,
  };
  if (lp !== '' && Number(lp) > 0) o.lowpass_hz = Number(lp);
  return o;
}

/** Prepares with `options` (null: the form's). */
export function runPrepare(options: Record<string, unknown> | null) {
  clearError();
  S.lastPrepareOptions = options ?? prepareOptions();
  const { test_split, ...core } = S.lastPrepareOptions;
  const testSplit = typeof test_split === 'number' ? test_split : 0;
  if (!Number.isFinite(testSplit) || testSplit < 0 || testSplit >= 1)
    return showError('prepare', `the test part must be between 0 and 90 %, got ${100 * testSplit} %`);
  for (const k of ['frame_range', 'fill_gaps', 'amplitude', 'time_scale']) {
    const v = S.lastPrepareOptions[k];
    if (Array.isArray(v) ? !v.every((x) => Number.isInteger(x) && x >= 0) : !Number.isFinite(v as number))
      return showError('prepare', `${k.replace('_', ' ')} is not a valid number`);
  }
  send({ type: 'prepare', optionsJson: JSON.stringify(core), testSplit });
}

/** What the core chose, and the form set to it, so that changing one choice keeps the others. */
function setupView(s: PrepReport['setup']) {
  const from = (f: string) => (f === 'data' ? ' (found in the data)' : f === 'options' ? ' (as chosen)' : '');
  for (const [id, names] of [
    ['head', s.head],
    ['jaw', s.jaw],
  ] as const) {
    for (const o of Array.from(($(id) as HTMLSelectElement).options)) o.selected = names.includes(o.value);
  }
  $('head').dataset.chosen = s.head_from === 'options' ? 'user' : 'data';
  $('jaw').dataset.chosen = s.jaw_from === 'options' ? 'user' : 'data';
  return el(
    'div',
    { id: 'setup-chosen', class: 'hint' },
    el(
      'p',
      {},
      `head: ${s.head.length ? s.head.join(', ') : 'none'}${from(s.head_from)}${s.head_rigidity_mm != null ? `, distances within ${fmt(s.head_rigidity_mm)} mm` : ''}`,
    ),
    el(
      'p',
      {},
      `rest frame: ${s.rest_frame}${from(s.rest_from)}; jaw: ${s.jaw.length ? s.jaw.join(', ') : s.jaw_from === 'none' ? 'no jaw markers found — the inversion solves the jaw’s angle beside the commands' : 'none (kept at rest)'}${from(s.jaw_from)}`,
    ),
    s.landmarks.length
      ? el('p', {}, `landmarks: ${s.landmarks.map(([m, n]) => `${m} → ${n}`).join(', ')}`)
      : el('p', {}, 'no landmarks found: registered by nearest nodes'),
  );
}

/** The worker prepared the recording: show the report, load the targets, clear what followed. */
export function onPrepared(
  reportJson: string,
  targets: Float32Array,
  markers: number,
  nFrames: number,
  jaw: Float64Array,
  jawShift: Float64Array,
  headPose: Float64Array,
) {
  const r = JSON.parse(reportJson) as PrepReport;
  S.tourStart = null; // the explorer's tour ends
  S.prep = {
    names: r.correspondences.map((c) => c.name),
    targets,
    markers,
    frames: nFrames,
    jaw,
    jawShift,
    report: r as unknown as Record<string, unknown>,
    demo: false,
    headPose,
  };
  S.roles = r.correspondences.map((c) => c.role);
  S.nodes = r.correspondences.map((c) => c.node);
  S.selected = -1;
  dropInversion();
  $('prepare-report').replaceChildren(
    el('ol', { class: 'steps' }, ...r.steps.map((s) => el('li', {}, s))),
    setupView(r.setup),
    r.head_residual_mm_per_frame.length
      ? el(
          'p',
          {},
          `head-fit residual: median ${fmt(r.head_residual.median)} mm, 95 % ${fmt(r.head_residual.p95)} mm, max ${fmt(r.head_residual.max)} mm`,
        )
      : el('p', { class: 'hint' }, 'no head-motion correction (choose ≥ 3 head markers)'),
    el(
      'p',
      {},
      `jaw: ${fmt(r.jaw_deg.min, 1)}° … ${fmt(r.jaw_deg.max, 1)}°${r.jaw_dof === 3 && r.jaw_protrusion_mm && r.jaw_lateral_mm ? `, protrusion ${fmt(r.jaw_protrusion_mm.min, 1)} … ${fmt(r.jaw_protrusion_mm.max, 1)} mm, sideways ${fmt(r.jaw_lateral_mm.min, 1)} … ${fmt(r.jaw_lateral_mm.max, 1)} mm` : ''}${r.jaw_residual_mm && r.setup.jaw.length ? ` (the jaw markers ${fmt(r.jaw_residual_mm.median)} mm from the ${r.jaw_dof === 3 ? 'rigid' : 'hinge'} pose, median)` : ''}; gaps: ${r.gaps.length}`,
    ),
    ...r.warnings.map((w) => el('p', { class: 'warn' }, `⚠ ${w}`)),
  );
  if (r.head_residual_mm_per_frame.length && S.info) {
    plots.head ??= createPlot($('plot-head'), 'head-fit residual per frame', ['residual'], ['#b07cff'], 'mm');
    const rate = (S.rec?.summary.rate_hz as number) ?? S.info.frame_rate_hz;
    plots.head.set(
      r.head_residual_mm_per_frame.map((_, k) => k / rate),
      [r.head_residual_mm_per_frame],
    );
  }
  // the talker's face is shown once adapted; the toggle replays on the default face
  setDefaultFace(false, !!(r as unknown as { adapt?: unknown }).adapt);
  setHeadChoice(headPose.length > 0, false);
  renderCorrespondences();
  openSection('sec-corr');
  openSection('sec-invert');
  ($('invert') as HTMLButtonElement).disabled = false;
  const nTracked = S.roles.filter((x) => x === 'tracked').length;
  status.textContent =
    nTracked > 0
      ? `prepared: ${nFrames} frames, ${nTracked} tracked markers — press Invert`
      : `prepared: ${nFrames} frames; no marker is tracked yet — pick a marker in the table, then click the face`;
  body.prepared = String(nFrames);
  body.jawDof = String(r.jaw_dof ?? 1);
  S.mode = 'explore';
  viewer.setMarkers(markerViews(0));
  S.showFrame = 0;
  if (S.savedCorrespondences) {
    applyCorrespondences(S.savedCorrespondences);
    S.savedCorrespondences = null;
  }
  if (S.savedCalibration) {
    restoreCalibration(S.savedCalibration);
    S.savedCalibration = null;
  }
  persist('prepared');
  if (S.pendingResume) {
    const resume = S.pendingResume;
    S.pendingResume = null;
    startInversion(resume);
  }
}

/** A new recording: nothing prepared, inverted or played of the one before (or of the demo) stays. */
export function clearAfterRecording() {
  S.tourStart = null; // the explorer's tour ends
  S.prep = null;
  S.roles = [];
  S.nodes = [];
  S.selected = -1;
  dropInversion();
  S.stimulus = null;
  S.mode = 'explore';
  send({ type: 'explore' });
  viewer.setMarkers([]);
  $('prepare-report').replaceChildren(el('p', { class: 'hint' }, 'preparing…'));
  $('corr').replaceChildren(el('p', { class: 'hint' }, 'The correspondences appear once the recording is prepared.'));
  // the preparation's and the inversion's figures went with them (their subscriptions); not the frame shown
  delete body.playFrame;
  ($('invert') as HTMLButtonElement).disabled = true;
}

/** The preparation failed: say so and what to do next; nothing stale is shown. */
export function onPrepareFailed(message: string) {
  showError('prepare', message);
  S.pendingResume = null;
  S.savedCalibration = null;
  if (!S.prep) {
    $('prepare-report').replaceChildren(
      el('p', { class: 'warn' }, `⚠ ${message}`),
      el(
        'p',
        { class: 'hint' },
        'Change the options above (head markers, frame range, low-pass) and press Prepare again.',
      ),
    );
    $('corr').replaceChildren(el('p', { class: 'hint' }, 'Nothing to correspond yet: the recording is not prepared.'));
  }
}

/** Wires 2 · Prepare: Prepare, the user's head and jaw choices, the redraw on a new preparation (main.ts calls it once). */
export function createPreparePanel() {
  $('prepare').addEventListener('click', () => runPrepare(null));
  // the user's own head or jaw set: kept for the next preparations (the core's is found again each time)
  for (const id of ['head', 'jaw']) $(id).addEventListener('change', () => ($(id).dataset.chosen = 'user'));
  // a preparation cleared: its frame count leaves the automation surface with it
  store.subscribe('preparation', (v) => {
    if (!v) {
      delete body.prepared;
      delete body.jawDof;
    }
  });
}
