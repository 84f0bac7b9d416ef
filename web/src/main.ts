// Composition root: the worker (which owns the wasm core), the viewer and the muscle explorer.
import { createViewer } from './viewer/viewer';
import { createMusclePanel, type MusclePanel } from './ui/muscle-panel';
import { PROTOCOL_VERSION, checkCommands, type Event, type ModelInfo, type Request } from './worker/protocol';
import { demoAt } from './demo';

const $ = <T extends HTMLElement>(id: string) => document.getElementById(id) as T;
const status = $('status');
const errorBox = $('error');
const readout = $('readout');

const viewer = createViewer($('viewport'));
const worker = new Worker(new URL('./worker/core.worker.ts', import.meta.url), { type: 'module' });
const send = (r: Request, transfer: Transferable[] = []) => worker.postMessage(r, transfer);

let info: ModelInfo | null = null;
let panel: MusclePanel | null = null;
let demoStart: number | null = null;
let frames = 0;

function showError(where: string, message: string) {
  errorBox.hidden = false;
  errorBox.textContent = `${where}: ${message}`;
}

function pushCommands() {
  if (!panel || !info) return;
  const { commands, jawDeg } = panel.values();
  const problem = checkCommands(commands, jawDeg, info.jaw_range_deg);
  if (problem) return showError('controls', problem);
  errorBox.hidden = true;
  send({ v: PROTOCOL_VERSION, type: 'setCommands', commands, jawDeg });
}

function setReadout(rows: [string, string][]) {
  readout.replaceChildren(
    ...rows.flatMap(([k, v]) => {
      const dt = document.createElement('dt');
      dt.textContent = k;
      const dd = document.createElement('dd');
      dd.textContent = v;
      return [dt, dd];
    }),
  );
}

worker.onmessage = (ev: MessageEvent<Event>) => {
  const e = ev.data;
  if (e.type === 'ready') {
    info = e.info;
    const muscleControls = info.muscle_list.map((m) => m.control);
    viewer.setMesh(e.triangles, info.nodes_per_layer, e.segmentOwners, muscleControls);
    panel = createMusclePanel($('sliders'), info.control_names, Math.min(25, info.jaw_range_deg[1]), () => {
      demoStart = null;
      status.textContent = 'interactive: move the sliders, drag to orbit';
      pushCommands();
    });
    status.textContent = `model ready: ${info.nodes} nodes, ${info.springs} springs, ${info.muscles} muscles`;
    document.body.dataset.ready = '1';
  } else if (e.type === 'frame') {
    frames++;
    viewer.update(e.positions, e.muscleLines, e.activations);
    panel?.showActivity(e.activations);
    if (demoStart !== null && panel) {
      const pose = demoAt((performance.now() - demoStart) / 1000);
      panel.set(pose.commands, pose.jawDeg);
      pushCommands();
      status.textContent = `demo: ${pose.label}`;
    }
    if (frames % 10 === 0 && info) {
      setReadout([
        ['frame', String(e.frame)],
        ['time', `${(e.frame / info.frame_rate_hz).toFixed(2)} s`],
        ['worker', `${e.msPerFrame.toFixed(2)} ms per ${(1000 / info.frame_rate_hz).toFixed(1)} ms frame`],
        ['jaw', `${e.jawDeg.toFixed(1)}°`],
        ['substeps', `${info.substeps_per_frame} × ${(info.dt_s * 1000).toFixed(2)} ms`],
      ]);
    }
    document.body.dataset.frames = String(frames);
    // read by the end-to-end test: the right lip corner's height (landmark 61), in mm
    document.body.dataset.cornerY = (e.positions[61 * 3 + 1] * 1000).toFixed(3);
    send({ v: PROTOCOL_VERSION, type: 'returnBuffer', positions: e.positions, muscleLines: e.muscleLines }, [e.positions.buffer, e.muscleLines.buffer]);
  } else if (e.type === 'error') {
    showError(e.where, e.message);
  }
};
worker.onerror = (ev) => showError('worker', ev.message || 'the core worker failed to start');

$('reset').addEventListener('click', () => {
  demoStart = null;
  status.textContent = 'rest';
  panel?.set([0, 0, 0, 0, 0, 0, 0], 0);
  send({ v: PROTOCOL_VERSION, type: 'reset' });
});
$('demo').addEventListener('click', () => {
  demoStart = performance.now();
});
($('show-muscles') as HTMLInputElement).addEventListener('change', (ev) => viewer.setMusclesVisible((ev.target as HTMLInputElement).checked));

send({ v: PROTOCOL_VERSION, type: 'init', configJson: '{"version":1}' });
// The first view plays the demo so that a newcomer sees the model move; any slider takes over.
demoStart = new URLSearchParams(location.search).has('still') ? null : performance.now();
