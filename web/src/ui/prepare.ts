// 2 · Prepare: the form's options go to the core's preparation; its report (steps, head-fit residual,
// jaw range, gaps, warnings) is shown and the prepared targets become what is inverted. Handles the
// command `prepare`.
import { NOTHING_TO_RESTORE, takeRestoring, type App } from '../app/app';
import type { Event, PrepReport } from '../worker/protocol';
import { applyCorrespondences, dropInversion } from '../app/actions';
import { markerViews } from '../app/derived';
import { createPlot, NO_RUN, type Plot } from '../page/plots';
import { el, fmt } from '../page/dom';
import { $, body, clearError, client, num, openSection, send, showError, status, viewer } from '../page/page';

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

/** Prepares with `options` (null: the form's); a message when an option is not valid. */
function prepare(app: App, options: Record<string, unknown> | null) {
  clearError();
  const o = options ?? prepareOptions();
  app.prepareOptions.set(o);
  const { test_split, ...core } = o;
  const testSplit = typeof test_split === 'number' ? test_split : 0;
  if (!Number.isFinite(testSplit) || testSplit < 0 || testSplit >= 1)
    return showError('prepare', `the test part must be between 0 and 90 %, got ${100 * testSplit} %`);
  for (const k of ['frame_range', 'fill_gaps', 'amplitude', 'time_scale']) {
    const v = o[k];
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
      `head: ${s.head.length ? s.head.join(', ') : 'none'}${from(s.head_from)}${s.head_rule === 'rigid body' ? ', a rigid body' : ''}${s.head_rigidity_mm != null ? `, distances within ${fmt(s.head_rigidity_mm)} mm` : ''}`,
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

/** The preparation report's view: its steps, the setup chosen, the head fit, the jaw, the warnings. */
function reportView(r: PrepReport): Node[] {
  return [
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
  ];
}

/** Wires 2 · Prepare: Prepare, the user's head and jaw choices, the worker's preparation and its report
 * (main.ts calls it once). */
export function createPreparePanel(app: App) {
  let headPlot: Plot | null = null;

  /** The worker prepared the recording: show the report, load the targets, clear what followed, and
   * take a restored session's correspondences, calibration and inversion to resume. */
  const prepared = (e: Extract<Event, { type: 'prepared' }>) => {
    const r = JSON.parse(e.reportJson) as PrepReport;
    app.steps.set('preparation', {
      names: r.correspondences.map((c) => c.name),
      targets: e.targets,
      markers: e.markers,
      frames: e.frames,
      jaw: e.jaw,
      jawShift: e.jawShift,
      report: r as unknown as Record<string, unknown>,
      demo: false,
      headPose: e.headPose,
    });
    app.markers.set({ roles: r.correspondences.map((c) => c.role), nodes: r.correspondences.map((c) => c.node) });
    app.selected.set(-1);
    dropInversion(app, send);
    $('prepare-report').replaceChildren(...reportView(r));
    const info = app.engine.get()?.info;
    headPlot?.set(NO_RUN);
    const residual = r.head_residual_mm_per_frame;
    if (residual.length && info) {
      headPlot ??= createPlot($('plot-head'), 'head-fit residual per frame', ['residual'], ['#b07cff'], 'mm');
      const rate = (app.steps.get('recording')?.summary.rate_hz as number) ?? info.frame_rate_hz;
      headPlot.set({ frames: residual.length, rateHz: rate, series: [{ values: residual }] });
    }
    // the talker's face is shown once adapted; the toggle replays on the default face
    app.defaultFace.set({ available: !!(r as unknown as { adapt?: unknown }).adapt, on: false });
    app.head.set({ available: e.headPose.length > 0, on: false });
    openSection('sec-corr');
    openSection('sec-invert');
    const nTracked = app.markers.get().roles.filter((x) => x === 'tracked').length;
    status.textContent =
      nTracked > 0
        ? `prepared: ${e.frames} frames, ${nTracked} tracked markers — press Invert`
        : `prepared: ${e.frames} frames; no marker is tracked yet — pick a marker in the table, then click the face`;
    body.prepared = String(e.frames);
    body.jawDof = String(r.jaw_dof ?? 1);
    app.mode.set('explore');
    app.frame.set(0);
    viewer.setMarkers(markerViews(app, 0));
    const correspondences = takeRestoring(app, 'correspondences');
    if (correspondences) applyCorrespondences(app, send, correspondences);
    const calibration = takeRestoring(app, 'calibration');
    if (calibration) app.commands.restoreCalibration.call(calibration);
    const resume = takeRestoring(app, 'resume');
    if (resume) app.commands.invert.call(resume);
  };

  /** The preparation failed: say so and what to do next; nothing stale is shown. */
  const failed = (message: string) => {
    showError('prepare', message);
    app.restoring.set(NOTHING_TO_RESTORE);
    if (!app.steps.get('preparation'))
      $('prepare-report').replaceChildren(
        el('p', { class: 'warn' }, `⚠ ${message}`),
        el(
          'p',
          { class: 'hint' },
          'Change the options above (head markers, frame range, low-pass) and press Prepare again.',
        ),
      );
  };

  app.commands.prepare.handle((o) => prepare(app, o));
  client.on('prepared', prepared);
  client.on('error', (e) => {
    if (e.where === 'prepare') failed(e.message);
  });
  $('prepare').addEventListener('click', () => prepare(app, null));
  // the user's own head or jaw set: kept for the next preparations (the core's is found again each time)
  for (const id of ['head', 'jaw']) $(id).addEventListener('change', () => ($(id).dataset.chosen = 'user'));
  // a preparation cleared: its report and its frame count leave the page (a recording being read is
  // being prepared)
  app.steps.subscribe('preparation', (v) => {
    if (v) return;
    delete body.prepared;
    delete body.jawDof;
    headPlot?.set(NO_RUN);
    $('prepare-report').replaceChildren(
      ...(app.steps.get('recording') ? [el('p', { class: 'hint' }, 'preparing…')] : []),
    );
  });
}
