// The demo (Experiment 1, inverted in front of the user), the muscle explorer's sliders and the tour.
import { S } from '../app/state';
import { demoAt } from '../demo';
import { checkCommands, type Event, type Pair } from '../worker/protocol';
import { dl, el } from './dom';
import { $, clearError, nc, send, setWeights, showError, status, viewer } from './page';
import { renderCorrespondences } from './correspondences';
import { startInversion } from './invert';
import { setResultsEmpty } from './results';

function stopTour() {
  S.tourStart = null;
}

export function startDemo() {
  stopTour();
  S.rec = null;
  S.stimulus = null;
  send({ type: 'loadDemo' });
}

export function onDemo(e: Extract<Event, { type: 'demo' }>) {
  const d = JSON.parse(e.json) as { names: string[]; tracked: Pair[]; heldOut: Pair[]; synthetic: number[][] };
  S.prep = {
    names: d.names,
    targets: e.targets,
    markers: e.markers,
    frames: e.frames,
    jaw: new Float64Array(e.frames),
    report: null,
    demo: true,
    synthetic: d.synthetic,
  };
  S.roles = d.names.map(() => 'unused');
  S.nodes = d.names.map(() => -1);
  for (const [k, n] of d.tracked) [S.roles[k], S.nodes[k]] = ['tracked', n];
  for (const [k, n] of d.heldOut) [S.roles[k], S.nodes[k]] = ['held-out', n];
  $('summary').replaceChildren(
    dl([
      ['recording', 'demo: Experiment 1 (synthetic)'],
      [
        'what',
        'all 16 muscles driven by a triangle wave (0 … 1, three times); 11 nodes tracked on the right, 8 held out on the left',
      ],
      ['frames', `${e.frames} at 60 Hz`],
    ]),
  );
  $('prepare-report').replaceChildren(
    el('p', { class: 'hint' }, 'The demo is already in the model frame: nothing to prepare.'),
  );
  renderCorrespondences();
  setResultsEmpty();
  ($('invert') as HTMLButtonElement).disabled = false;
  // the synthetic demo is exactly identifiable: the paper's unregularised cost
  setWeights(0, 0);
  startInversion(null);
}

export function pushCommands() {
  if (!S.panel || !S.info) return;
  const { commands, jawDeg } = S.panel.values();
  const problem = checkCommands(commands, jawDeg, S.info.jaw_range_deg, S.info.controls);
  if (problem) return showError('controls', problem);
  clearError();
  send({ type: 'setCommands', commands, jawDeg });
}

/** Back to the explorer (cancels an inversion, leaves playback). */
export function toExplore() {
  if (S.inverting) send({ type: 'cancel' });
  S.mode = 'explore';
  S.stimulus = null;
  send({ type: 'explore' });
  viewer.setMarkers([]);
}

/** The tour's next pose, while it runs. */
export function tourStep() {
  if (S.tourStart === null || !S.panel) return;
  const pose = demoAt((performance.now() - S.tourStart) / 1000, S.info?.control_names ?? []);
  S.panel.set(pose.commands, pose.jawDeg);
  pushCommands();
  status.textContent = `tour: ${pose.label}`;
}

/** Wires the explorer's Reset and Tour (main.ts calls it once). */
export function createExplorerPanel() {
  $('reset').addEventListener('click', () => {
    toExplore();
    stopTour();
    status.textContent = 'rest';
    S.panel?.set(new Array<number>(nc()).fill(0), 0);
    send({ type: 'reset' });
  });
  $('tour').addEventListener('click', () => {
    toExplore();
    S.tourStart = performance.now();
  });
}
