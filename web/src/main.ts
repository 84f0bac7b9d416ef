// Composition root: creates the page's model (`app/app.ts`), the viewer, the core worker and the panels
// (`ui/`, each `createXPanel(app)`; nothing runs when a module is imported, and no panel imports
// another), draws the engine and its frames in the viewer; the page boots on a stimulus link, the saved
// work or the demo.
import { createApp, type App } from './app/app';
import { createPersistence, restoreWork } from './app/persist';
import { headAvailable, headSeries, markerViews } from './app/derived';
import { poseAt, type Event, type Face } from './worker/protocol';
import { body, client, createPage, frameShown, send, setReadout, showError, status, viewer, worker } from './page/page';
import { createTransportPanel } from './ui/transport';
import { createRecordingPanel } from './ui/recording';
import { createPreparePanel } from './ui/prepare';
import { createCorrespondencesPanel } from './ui/correspondences';
import { createInvertPanel } from './ui/invert';
import { createCalibratePanel } from './ui/calibrate';
import { createResultsPanel } from './ui/results';
import { createStimulusPanel } from './ui/stimulus';
import { createExportPanel } from './ui/export';
import { createSetFilesPanel } from './ui/set-files';
import { createPhotoPanel } from './ui/photo';
import { createBundlePanel } from './ui/bundle';
import { createGlbExport } from './ui/glb-export';
import { createExplorerPanel } from './ui/explorer';

const nextTask = () =>
  new Promise<void>((r) => {
    const c = new MessageChannel();
    c.port1.onmessage = () => r();
    c.port2.postMessage(0);
  });

/** The worker's errors a panel reports itself (with what to do next); the others are shown as they come. */
const OWNED_ERRORS = new Set(['importFile', 'prepare', 'invert']);

/** The worker built its engine: at start, and again on another muscle set (the demo's, a link's, the
 * user's choice), when the model-dependent views are rebuilt and the rest of the state is left to the
 * step that asked for the change. */
function onReady(app: App, e: Extract<Event, { type: 'ready' }>) {
  const first = app.engine.get() === null;
  const { info } = e;
  viewer.setMesh(
    e.triangles,
    info.nodes_per_layer,
    e.segmentOwners,
    info.muscle_list.map((m) => m.control),
  );
  viewer.setEyes(e.eyes);
  viewer.setTeeth(e.rest, e.jawHinge);
  // a link's talker face (or none): the default-face switch follows what this engine has
  const face = e.faceKey ? (JSON.parse(e.faceKey) as Face) : null;
  app.engine.set({
    info,
    mirror: e.mirror,
    recordingDefaults: e.recordingDefaults,
    face,
    regions: e.regions,
  });
  app.defaultFace.set({ available: !!face, on: false });
  const head = !!headAvailable(app);
  app.head.set({ available: head, on: head && app.head.get().on });
  body.muscles = info.muscle_set ?? '';
  body.controls = String(info.controls);
  if (!first) return;
  status.textContent = `model ready: ${info.nodes} nodes, ${info.springs} springs, ${info.muscles} muscles on ${info.controls} controls`;
  body.ready = '1';
  void boot(app);
}

/** A frame the worker simulated: drawn, its figures on the automation surface, its buffers returned. */
function onFrame(app: App, e: Extract<Event, { type: 'frame' }>, count: number) {
  viewer.setJaw((e.jawDeg * Math.PI) / 180, [e.jawShiftMm[0] / 1000, e.jawShiftMm[1] / 1000]);
  // the head's own motion, when the stimulus re-applies it (never in the explorer)
  const pose = e.mode === 'explore' ? null : poseAt(headSeries(app), e.frame);
  viewer.setHeadPose(pose);
  body.headPose = pose ? Array.from(pose, (v) => v.toFixed(6)).join(',') : '';
  viewer.update(e.positions, e.muscleLines, e.activations);
  if (e.mode !== 'explore') {
    app.frame.set(e.frame);
    viewer.setMarkers(markerViews(app, e.frame));
    body.playFrame = String(e.frame);
    if (e.mode === 'playback') frameShown(e.frame);
  }
  body.mode = e.mode;
  const info = app.engine.get()?.info;
  if (count % 10 === 0 && info) {
    setReadout([
      ['mode', e.mode],
      ['worker', `${e.msPerFrame.toFixed(2)} ms per ${(1000 / info.frame_rate_hz).toFixed(1)} ms frame`],
      [
        'jaw',
        `${e.jawDeg.toFixed(1)}°${e.jawShiftMm[0] || e.jawShiftMm[1] ? `, ${e.jawShiftMm[0].toFixed(1)} mm forward, ${e.jawShiftMm[1].toFixed(1)} mm sideways` : ''}`,
      ],
      ['substeps', `${info.substeps_per_frame} × ${(info.dt_s * 1000).toFixed(2)} ms`],
    ]);
  }
  body.frames = String(count);
  // read by the end-to-end test: the right lip corner's height (landmark 61), in mm
  body.cornerY = (e.positions[61 * 3 + 1] * 1000).toFixed(3);
  // and the right upper eyelid's (landmark 159)
  body.lidY = (e.positions[159 * 3 + 1] * 1000).toFixed(3);
}

async function boot(app: App) {
  const hash = location.hash;
  if (hash.startsWith('#s=') || hash.length > 1) {
    if (await app.commands.openLink.call({ hash, rebuild: false })) return;
  }
  const params = new URLSearchParams(location.search);
  if (params.has('still')) return;
  if (params.has('fresh') || !(await restoreWork(app))) app.commands.demo.call();
}

// the model, the viewer and the worker, then the panels, wired once in the page's order (no module
// does anything when it is imported), each in a task of its own: the browser's work for the starting
// worker and the page's first paint run between them, not after them all (the first view of a fresh
// page in headless Chromium, median of 10 interleaved: 1.38 -> 1.28 s)
const app = createApp();
createPage();
worker.onerror = (ev) => showError('worker', ev.message || 'the core worker failed to start');
for (const create of [
  createRecordingPanel,
  createPreparePanel,
  createCorrespondencesPanel,
  createInvertPanel,
  createCalibratePanel,
  createResultsPanel,
  createStimulusPanel,
  createExportPanel,
  createSetFilesPanel,
  createPhotoPanel,
  createBundlePanel,
  createGlbExport,
  createTransportPanel,
  createExplorerPanel,
]) {
  await nextTask();
  create(app);
}
createPersistence(app);

// the engine and its frames; each panel listens to the worker events it owns
let frames = 0;
client.on('ready', (e) => onReady(app, e));
client.on('frame', (e) => onFrame(app, e, ++frames));
// registered last: the frame's buffers go back to the worker's pool once every listener has read them
client.on('frame', (e) =>
  send({ type: 'returnBuffer', positions: e.positions, muscleLines: e.muscleLines }, [
    e.positions.buffer,
    e.muscleLines.buffer,
  ]),
);
client.on('error', (e) => {
  if (!OWNED_ERRORS.has(e.where)) showError(e.where, e.message);
});

/** For the e2e test and for exports: positions (f64) after `frame`, re-simulated from rest. */
(window as unknown as { facedynPositionsAt: (f: number) => Promise<number[]> }).facedynPositionsAt = async (
  f: number,
) => {
  const e = await client.request({ type: 'frameAt', frame: f, id: 0 }, 'positionsAt');
  return Array.from(e.positions);
};

// a link pasted into the address bar of the open page (only the hash changes: no reload) opens as if
// loaded; the page's own link writes (Copy link, a bundle) replace the hash without this event
window.addEventListener('hashchange', () => {
  if (app.engine.get() && location.hash.length > 1)
    void app.commands.openLink.call({ hash: location.hash, rebuild: false });
});

// a stimulus link's own muscle set and face from the start (the worker reads them from the link);
// otherwise the whole face (the demo rebuilds on the paper's, which it is defined on)
send({ type: 'init', muscles: 'face', ...(location.hash.length > 1 ? { link: location.hash } : {}) });
