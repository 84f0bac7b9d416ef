// The demo (Experiment 1, inverted in front of the user), the muscle explorer's sliders and the tour.
// Handles the command `demo`.
import type { App, Role } from '../app/app';
import { setWeights } from '../app/actions';
import { controls } from '../app/derived';
import { demoAt } from '../demo';
import { checkCommands, type Event, type Pair } from '../worker/protocol';
import { dl, el } from '../page/dom';
import { createMusclePanel, type MusclePanel } from '../page/sliders';
import { $, clearError, client, send, showError, status, viewer } from '../page/page';

/** The demo's summary in 1 · Recording. */
function demoSummary(frames: number): Node {
  return dl([
    ['recording', 'demo: Experiment 1 (synthetic)'],
    [
      'what',
      'all 16 muscles driven by a triangle wave (0 … 1, three times); 11 nodes tracked on the right, 8 held out on the left',
    ],
    ['frames', `${frames} at 60 Hz`],
  ]);
}

/** Wires the explorer: its sliders (made for each engine), Reset and Tour, the demo (main.ts calls it
 * once). */
export function createExplorerPanel(app: App) {
  let panel: MusclePanel | null = null;
  /** performance.now() when the tour started; null: no tour */
  let tourStart: number | null = null;

  const pushCommands = () => {
    const info = app.engine.get()?.info;
    if (!panel || !info) return;
    const { commands, jawDeg } = panel.values();
    const problem = checkCommands(commands, jawDeg, info.jaw_range_deg, info.controls);
    if (problem) return showError('controls', problem);
    clearError();
    send({ type: 'setCommands', commands, jawDeg });
  };

  /** Back to the explorer (cancels an inversion, leaves playback). */
  const toExplore = () => {
    if (app.run.get().inverting) send({ type: 'cancel' });
    app.mode.set('explore');
    app.steps.set('stimulus', null);
    send({ type: 'explore' });
    viewer.setMarkers([]);
  };

  /** The tour's next pose, while it runs. */
  const tourStep = () => {
    if (tourStart === null || !panel) return;
    const pose = demoAt((performance.now() - tourStart) / 1000, app.engine.get()?.info.control_names ?? []);
    panel.set(pose.commands, pose.jawDeg);
    pushCommands();
    status.textContent = `tour: ${pose.label}`;
  };

  const demo = () => {
    tourStart = null;
    app.steps.set('recording', null);
    app.steps.set('stimulus', null);
    send({ type: 'loadDemo' });
  };

  /** The worker loaded the demo: it becomes the preparation, with its correspondences, and is inverted. */
  const demoLoaded = (e: Extract<Event, { type: 'demo' }>) => {
    const d = JSON.parse(e.json) as { names: string[]; tracked: Pair[]; heldOut: Pair[]; synthetic: number[][] };
    app.steps.set('preparation', {
      names: d.names,
      targets: e.targets,
      markers: e.markers,
      frames: e.frames,
      jaw: new Float64Array(e.frames),
      report: null,
      demo: true,
      synthetic: d.synthetic,
    });
    const roles: Role[] = d.names.map(() => 'unused');
    const nodes = d.names.map(() => -1);
    for (const [k, n] of d.tracked) [roles[k], nodes[k]] = ['tracked', n];
    for (const [k, n] of d.heldOut) [roles[k], nodes[k]] = ['held-out', n];
    app.markers.set({ roles, nodes });
    $('summary').replaceChildren(demoSummary(e.frames));
    $('prepare-report').replaceChildren(
      el('p', { class: 'hint' }, 'The demo is already in the model frame: nothing to prepare.'),
    );
    // the synthetic demo is exactly identifiable: the paper's unregularised cost
    setWeights(app, 0, 0);
    app.commands.invert.call(null);
  };

  app.commands.demo.handle(demo);
  client.on('demo', demoLoaded);
  client.on('frame', (e) => {
    panel?.showActivity(e.activations);
    if (e.mode === 'explore') tourStep();
  });
  // the sliders for each engine's controls
  app.engine.subscribe((engine) => {
    if (!engine) return;
    const { info } = engine;
    panel = createMusclePanel($('sliders'), info.control_names, Math.min(25, info.jaw_range_deg[1]), () => {
      if (app.mode.get() !== 'explore') toExplore();
      tourStart = null;
      status.textContent = 'muscle explorer: move the sliders, drag to orbit';
      pushCommands();
    });
  });
  // the tour ends when the explorer is left or a recording is prepared
  app.mode.subscribe((m) => {
    if (m !== 'explore') tourStart = null;
  });
  app.steps.subscribe('preparation', () => (tourStart = null));
  $('reset').addEventListener('click', () => {
    toExplore();
    tourStart = null;
    status.textContent = 'rest';
    panel?.set(new Array<number>(controls(app)).fill(0), 0);
    send({ type: 'reset' });
  });
  $('tour').addEventListener('click', () => {
    toExplore();
    tourStart = performance.now();
  });
}
