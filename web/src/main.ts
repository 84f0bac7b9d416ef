// Composition root: creates the viewer, the core worker and the panels (`ui/`, each `createXPanel`;
// nothing runs when a module is imported), routes the worker's events to the panels, which share one
// state object (`app/state.ts`); the page boots on a stimulus link, the saved work or the demo.
import { S } from './app/state';
import { restoreWork } from './app/persist';
import { poseAt, type Event, type Face } from './worker/protocol';
import { createMusclePanel } from './ui/muscle-panel';
import {
  $,
  body,
  client,
  createPage,
  frameShown,
  send,
  setReadout,
  showError,
  status,
  viewer,
  worker,
} from './ui/page';
import {
  createTransportPanel,
  headAvailable,
  headSeries,
  setDefaultFace,
  setHeadChoice,
  setTransport,
  showOnTransport,
} from './ui/transport';
import { createRecordingPanel, importBytes, onImported, onImportFailed } from './ui/recording';
import { createPreparePanel, onPrepared, onPrepareFailed } from './ui/prepare';
import { createCorrespondencesPanel, markerViews } from './ui/correspondences';
import { createInvertPanel, onInvertFailed, onInverted, onProgress } from './ui/invert';
import { createCalibratePanel, onCalibrated, onCalibrationProgress } from './ui/calibrate';
import { createResultPlots, createResultsPanel, drawResultPlots, markPlots } from './ui/results';
import { createStimulusPanel, openLink } from './ui/stimulus';
import { createExportPanel } from './ui/export';
import { createSetFilesPanel } from './ui/set-files';
import { createPhotoPanel } from './ui/photo';
import { createBundlePanel } from './ui/bundle';
import { createGlbExport } from './ui/glb-export';
import { createExplorerPanel, onDemo, pushCommands, startDemo, toExplore, tourStep } from './ui/explorer';

/** The worker built its engine: at start, and again on another muscle set (the demo's, a link's, the
 * user's choice), when the model-dependent views are rebuilt and the rest of the state is left to the
 * step that asked for the change. */
function onReady(e: Extract<Event, { type: 'ready' }>) {
  const first = S.info === null;
  const info = (S.info = e.info);
  S.mirror = e.mirror;
  S.recordingDefaults = e.recordingDefaults;
  S.regions = e.regions;
  // a link's talker face (or none): the default-face switch follows what this engine has
  S.engineFace = e.faceKey ? (JSON.parse(e.faceKey) as Face) : null;
  setDefaultFace(false, !!S.engineFace);
  setHeadChoice(!!headAvailable());
  viewer.setMesh(
    e.triangles,
    info.nodes_per_layer,
    e.segmentOwners,
    info.muscle_list.map((m) => m.control),
  );
  viewer.setEyes(e.eyes);
  viewer.setTeeth(e.rest, e.jawHinge);
  body.muscles = info.muscle_set ?? '';
  body.controls = String(info.controls);
  S.panel = createMusclePanel($('sliders'), info.control_names, Math.min(25, info.jaw_range_deg[1]), () => {
    if (S.mode !== 'explore') toExplore();
    S.tourStart = null;
    status.textContent = 'muscle explorer: move the sliders, drag to orbit';
    pushCommands();
  });
  createResultPlots();
  if (S.result) drawResultPlots();
  if (!first) return;
  status.textContent = `model ready: ${info.nodes} nodes, ${info.springs} springs, ${info.muscles} muscles on ${info.controls} controls`;
  body.ready = '1';
  void boot();
}

function onFrame(e: Extract<Event, { type: 'frame' }>) {
  S.frames++;
  viewer.setJaw((e.jawDeg * Math.PI) / 180, [e.jawShiftMm[0] / 1000, e.jawShiftMm[1] / 1000]);
  // the head's own motion, when the stimulus re-applies it (never in the explorer)
  const pose = e.mode === 'explore' ? null : poseAt(headSeries(), e.frame);
  viewer.setHeadPose(pose);
  body.headPose = pose ? Array.from(pose, (v) => v.toFixed(6)).join(',') : '';
  viewer.update(e.positions, e.muscleLines, e.activations);
  S.panel?.showActivity(e.activations);
  if (e.mode !== 'explore') {
    S.showFrame = e.frame;
    viewer.setMarkers(markerViews(e.frame));
    showOnTransport(e.frame);
    markPlots(e.frame);
    body.playFrame = String(e.frame);
    if (e.mode === 'playback') frameShown(e.frame);
  } else tourStep();
  body.mode = e.mode;
  const info = S.info;
  if (S.frames % 10 === 0 && info) {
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
  body.frames = String(S.frames);
  // read by the end-to-end test: the right lip corner's height (landmark 61), in mm
  body.cornerY = (e.positions[61 * 3 + 1] * 1000).toFixed(3);
  // and the right upper eyelid's (landmark 159)
  body.lidY = (e.positions[159 * 3 + 1] * 1000).toFixed(3);
  send({ type: 'returnBuffer', positions: e.positions, muscleLines: e.muscleLines }, [
    e.positions.buffer,
    e.muscleLines.buffer,
  ]);
}

// the viewer and the worker, then the panels, wired once in the page's order (no module does anything
// when it is imported)
createPage();
createRecordingPanel();
createPreparePanel();
createCorrespondencesPanel();
createInvertPanel();
createCalibratePanel();
createResultsPanel();
createStimulusPanel();
createExportPanel();
createSetFilesPanel();
createPhotoPanel();
createBundlePanel();
createGlbExport();
createTransportPanel();
createExplorerPanel();

// the worker's events, each to the panel that owns it
client.on('ready', onReady);
client.on('frame', onFrame);
client.on('imported', (e) => {
  const o = S.restoringOptions;
  S.restoringOptions = null;
  onImported(e.summaryJson, e.name, o);
});
client.on('prepared', (e) => onPrepared(e.reportJson, e.targets, e.markers, e.frames, e.jaw, e.jawShift, e.headPose));
client.on('demo', onDemo);
client.on('progress', onProgress);
client.on('inverted', onInverted);
client.on('calibrationProgress', onCalibrationProgress);
client.on('calibrated', onCalibrated);
client.on('stimulus', (e) => setTransport(e.frames));
client.on('error', (e) => {
  if (e.where === 'importFile') return onImportFailed(e.message);
  if (e.where === 'prepare') return onPrepareFailed(e.message);
  if (e.where === 'invert') return onInvertFailed(e.message);
  showError(e.where, e.message);
});
worker.onerror = (ev) => showError('worker', ev.message || 'the core worker failed to start');

/** For the e2e test and for exports: positions (f64) after `frame`, re-simulated from rest. */
(window as unknown as { facedynPositionsAt: (f: number) => Promise<number[]> }).facedynPositionsAt = async (
  f: number,
) => {
  const e = await client.request({ type: 'frameAt', frame: f, id: 0 }, 'positionsAt');
  return Array.from(e.positions);
};

async function boot() {
  const hash = location.hash;
  if (hash.startsWith('#s=') || hash.length > 1) {
    if (await openLink(hash)) return;
  }
  const params = new URLSearchParams(location.search);
  if (params.has('still')) return;
  if (params.has('fresh') || !(await restoreWork(importBytes))) startDemo();
}

// a link pasted into the address bar of the open page (only the hash changes: no reload) opens as if
// loaded; the page's own link writes (Copy link, a bundle) replace the hash without this event
window.addEventListener('hashchange', () => {
  if (S.info && location.hash.length > 1) void openLink(location.hash);
});

// a stimulus link's own muscle set and face from the start (the worker reads them from the link);
// otherwise the whole face (the demo rebuilds on the paper's, which it is defined on)
send({ type: 'init', muscles: 'face', ...(location.hash.length > 1 ? { link: location.hash } : {}) });
