// 6 · Stimulus: a command scale, the stimulus link (decoded when the page opens with one), a WebM of
// the face or the point-light display with the speech audio at an offset, or a PNG sequence.
import { zipSync } from 'fflate';
import type { App } from '../app/app';
import { LinkError, MODEL_ID, makeLink, readLink, type Stimulus } from '../app/link';
import { manifestCsv, setRows, type SetRow } from '../app/stimulus-set';
import { download, numbers } from '../page/dom';
import {
  $,
  body,
  clearError,
  client,
  num,
  openSection,
  send,
  showError,
  status,
  viewer,
  waitFrame,
} from '../page/page';
import { faceKey, loadStimulusMsg, type Face, type Region } from '../worker/protocol';
import { baseName, headAvailable, headSeries, talkerFace } from '../app/derived';

/** The stimulus the page plays: the link's it opened or made (quantised as the link holds it), else the
 * inversion's (made into a link, it is quantised: `makeLink`). */
function currentStimulus(app: App): Stimulus | null {
  const info = app.engine.get()?.info;
  const result = app.steps.get('inversion');
  const calibration = app.steps.get('calibration');
  const stimulus = app.steps.get('stimulus');
  if (!info) return null;
  if (stimulus) return stimulus;
  if (!result?.done || !result.jaw) return null;
  const o = app.prepareOptions.get() as {
    amplitude?: number;
    time_scale?: number;
    frame_range?: [number, number];
    lowpass_hz?: number;
  };
  return {
    model: { id: MODEL_ID, version: info.version },
    rateHz: info.frame_rate_hz,
    muscles: info.muscle_set ?? 'face',
    ...faceShown(app),
    ...headShown(app),
    // the talker's calibration the face plays with travels with it
    ...(calibration ? { profile: calibration.profile } : {}),
    commands: Float64Array.from(result.commands),
    jaw: result.jaw,
    ...(result.jawShift?.length ? { jawShift: result.jawShift } : {}),
    commandScale: num('cmd-scale'),
    view: { mode: ($('view-mode') as HTMLSelectElement).value as 'face' | 'points', ...look() },
    manipulation: {
      amplitude: o.amplitude ?? 1,
      timeScale: o.time_scale ?? 1,
      frameRange: o.frame_range ?? null,
      lowpassHz: o.lowpass_hz ?? null,
      source: app.steps.get('recording')?.name ?? (app.steps.get('preparation')?.demo ? 'demo: Experiment 1' : ''),
    },
  };
}

/** The face the playback runs on, as a stimulus carries it: the talker's unless the default face is
 * chosen (or there is none). */
function headShown(app: App): { head?: Float64Array } {
  const h = headSeries(app);
  return h ? { head: h } : {};
}
function faceShown(app: App): { face?: Face } {
  const face = talkerFace(app);
  return face && !app.defaultFace.get().on ? { face } : {};
}

/** The set the stimulus panel's levels make of the current stimulus (its rows and links, made by the
 * core); a message when a level is refused, a link cannot be made, or there is nothing inverted. */
async function currentSetRows(app: App): Promise<SetRow[] | string> {
  const s = currentStimulus(app);
  if (!s) return 'invert a recording first';
  const v = (id: string) => ($(id) as HTMLInputElement).value;
  try {
    return await setRows(
      s,
      {
        scales: v('set-scales'),
        views: v('set-views'),
        offsets: v('set-offsets'),
        faces: v('set-faces'),
        heads: v('set-heads'),
      },
      `${location.origin}${location.pathname}`,
      { talker: talkerFace(app), head: headAvailable(app) },
      (x) => makeLink(client, x),
    );
  } catch (e) {
    return e instanceof Error ? e.message : String(e);
  }
}

/** The stimulus panel's look: a background only when changed from the default, the dot size. */
function look(): { background?: string; dotPx: number; dots?: Region } {
  const bg = ($('bg-color') as HTMLInputElement).value;
  const px = Math.round(Math.max(1, Math.min(20, num('dot-px') || 4)));
  const region = ($('dot-region') as HTMLSelectElement).value as Region | '';
  return {
    ...(bg.toLowerCase() === '#101418' ? {} : { background: bg }),
    dotPx: px,
    ...(region ? { dots: region } : {}),
  };
}
function applyLook(app: App) {
  const l = look();
  const regions = app.engine.get()?.regions;
  viewer.setLook({ background: l.background ?? null, dotPx: l.dotPx });
  viewer.setDotNodes(l.dots && regions ? regions[l.dots] : null);
}

/** Opens a stimulus link (`rebuild`: a bundle's, which replaces the recording and rebuilds the engine);
 * false (with the error shown, and nothing of the page changed) when it cannot be read. */
async function openLink(app: App, hash: string, rebuild: boolean): Promise<boolean> {
  const engine = app.engine.get();
  const store = app.steps;
  if (!engine) return false;
  try {
    const s = await readLink(client, hash);
    if (rebuild) {
      // a bundle's stimulus replaces the recording and everything after it
      store.set('recording', null);
    }
    // the engine plays with the link's profile, or with none (setting it clears the later steps)
    if (s.profile) {
      store.set('calibration', { profile: s.profile, rounds: [], frames: 0 });
      send({ type: 'setProfile', json: JSON.stringify(s.profile) });
    } else if (store.get('calibration')) {
      store.clear('calibration');
      send({ type: 'clearCalibration' });
    }
    // the link's commands are the inversion its stimulus follows (set first: setting a step clears the later ones)
    app.mode.set('playback');
    app.playing.set(true);
    store.set('inversion', {
      commands: numbers(s.commands),
      rms: [],
      report: null,
      jaw: s.jaw,
      jawShift: s.jawShift ?? null,
      done: true,
      options: app.invertOptions.get(),
      elapsedMs: 0,
    });
    store.set('stimulus', s);
    ($('cmd-scale') as HTMLInputElement).value = String(s.commandScale);
    ($('view-mode') as HTMLSelectElement).value = s.view.mode;
    viewer.setMode(s.view.mode);
    if (s.view.background) ($('bg-color') as HTMLInputElement).value = s.view.background;
    if (s.view.dotPx) ($('dot-px') as HTMLInputElement).value = String(s.view.dotPx);
    ($('dot-region') as HTMLSelectElement).value = s.view.dots ?? '';
    applyLook(app);
    app.head.set({ available: !!s.head, on: !!s.head });
    // the link's muscle set and face first (the worker rebuilds its engine and says 'ready' before it plays)
    if (rebuild || s.muscles !== engine.info.muscle_set || faceKey(s.face) !== faceKey(engine.face))
      send({ type: 'setMuscles', muscles: s.muscles, face: s.face ?? null });
    send(loadStimulusMsg(s));
    const m = s.manipulation;
    status.textContent = `stimulus: ${s.jaw.length} frames (${(s.jaw.length / s.rateHz).toFixed(1)} s)${m.source ? ` from ${m.source}` : ''}`;
    $('stimulus-text').textContent =
      `amplitude × ${m.amplitude}, time × ${m.timeScale}, commands × ${s.commandScale}${m.frameRange ? `, frames ${m.frameRange[0]}–${m.frameRange[1]}` : ''}${m.lowpassHz ? `, low-pass ${m.lowpassHz} Hz` : ''}`;
    openSection('sec-stimulus');
    body.stimulus = String(s.jaw.length);
    return true;
  } catch (e) {
    showError(
      'stimulus link',
      e instanceof LinkError ? e.message : `could not read the link (${e instanceof Error ? e.message : String(e)})`,
    );
    body.linkError = '1';
    return false;
  }
}

/** Copy link: the stimulus as the page shows it now (its face, head motion, command scale and view)
 * made into a link, which the page then plays exactly (its quantised commands). */
async function copyLink(app: App) {
  const cur = currentStimulus(app);
  if (!cur) return showError('stimulus', 'invert a recording first');
  // the face chosen now (a link opened on a talker's face may be replayed on the default one)
  const { face: _face, head: _head, ...rest } = cur;
  const mode = ($('view-mode') as HTMLSelectElement).value as 'face' | 'points';
  let s: Stimulus = {
    ...rest,
    ...faceShown(app),
    ...headShown(app),
    commandScale: num('cmd-scale'),
    view: { ...rest.view, mode },
  };
  let hash: string;
  try {
    ({ hash, stimulus: s } = await makeLink(client, s));
  } catch (e) {
    return showError('stimulus link', e instanceof Error ? e.message : String(e));
  }
  // from now on the app plays exactly what the link holds (the quantised commands)
  app.steps.set('stimulus', s);
  send(loadStimulusMsg(s));
  history.replaceState(null, '', `#${hash}`);
  const url = location.href;
  ($('link-out') as HTMLInputElement).value = url;
  $('stimulus-text').textContent =
    `link: ${url.length} characters for ${s.jaw.length} frames (${(s.jaw.length / s.rateHz).toFixed(1)} s)`;
  body.link = url;
  try {
    await navigator.clipboard.writeText(url);
    status.textContent = 'stimulus link copied';
  } catch {
    status.textContent = 'stimulus link ready (copy it from the box)';
  }
}

/** Record video: the stimulus played in real time into a WebM by MediaRecorder, with the speech audio at
 * its offset (the frame-exact export is Export video). */
async function recordVideo(app: App) {
  const s = currentStimulus(app);
  const info = app.engine.get()?.info;
  if (!s || !info) return;
  if (typeof MediaRecorder === 'undefined')
    return showError('video', 'this browser has no MediaRecorder; use the PNG sequence');
  const n = s.jaw.length;
  const stream = viewer.canvas.captureStream(info.frame_rate_hz);
  const audioFile = ($('audio') as HTMLInputElement).files?.[0];
  let audioCtx: AudioContext | null = null;
  let src: AudioBufferSourceNode | null = null;
  if (audioFile) {
    try {
      audioCtx = new AudioContext();
      const buf = await audioCtx.decodeAudioData(await audioFile.arrayBuffer());
      src = audioCtx.createBufferSource();
      src.buffer = buf;
      const dest = audioCtx.createMediaStreamDestination();
      src.connect(dest);
      stream.addTrack(dest.stream.getAudioTracks()[0]);
    } catch (e) {
      return showError('audio', `could not decode ${audioFile.name}: ${e instanceof Error ? e.message : String(e)}`);
    }
  }
  const mime =
    ['video/webm;codecs=vp9,opus', 'video/webm;codecs=vp8,opus', 'video/webm'].find((m) =>
      MediaRecorder.isTypeSupported(m),
    ) ?? 'video/webm';
  const recorder = new MediaRecorder(stream, { mimeType: mime });
  const chunks: Blob[] = [];
  recorder.ondataavailable = (ev) => ev.data.size && chunks.push(ev.data);
  const stopped = new Promise((r) => (recorder.onstop = r));
  app.commands.seek.call(0);
  await waitFrame(0);
  recorder.start();
  const offset = num('audio-offset') || 0;
  if (src && audioCtx) src.start(audioCtx.currentTime + Math.max(0, offset), Math.max(0, -offset));
  app.commands.play.call({ on: true, speed: 1 });
  status.textContent = `recording video: ${(n / s.rateHz).toFixed(1)} s…`;
  await new Promise((r) => setTimeout(r, (n / s.rateHz) * 1000 + 150));
  recorder.stop();
  await stopped;
  // the canvas capture ends with the recording: a live capture track makes every later render read the
  // canvas back (the app, and an export after it, ran 4–5 × slower)
  for (const t of stream.getTracks()) t.stop();
  src?.stop();
  void audioCtx?.close();
  download(`${baseName(app)}-stimulus.webm`, new Blob(chunks, { type: mime }), mime);
  status.textContent = 'video saved';
}

/** PNG sequence: every frame (at most 3000) as a PNG, in a zip. */
async function savePngs(app: App) {
  const s = currentStimulus(app);
  if (!s) return;
  const n = Math.min(s.jaw.length, 3000);
  const files: Record<string, Uint8Array> = {};
  for (let f = 0; f < n; f++) {
    app.commands.seek.call(f);
    await waitFrame(f);
    const blob = await new Promise<Blob | null>((r) => viewer.canvas.toBlob(r, 'image/png'));
    if (blob) files[`frame-${String(f).padStart(5, '0')}.png`] = new Uint8Array(await blob.arrayBuffer());
    if (f % 30 === 0) status.textContent = `PNG ${f + 1} / ${n}`;
  }
  download(`${baseName(app)}-frames.zip`, zipSync(files, { level: 0 }), 'application/zip');
  status.textContent =
    n < s.jaw.length ? `saved the first ${n} frames as PNG (the sequence is capped at 3000)` : `saved ${n} PNG frames`;
}

/** Wires 6 · Stimulus: the link, the set's manifest, the command scale, the look, the WebM and the PNG
 * sequence (main.ts calls it once). Handles the commands `openLink`, `stimulus` and `setRows`. */
export function createStimulusPanel(app: App) {
  app.commands.openLink.handle(({ hash, rebuild }) => openLink(app, hash, rebuild));
  app.commands.stimulus.handle(() => currentStimulus(app));
  app.commands.setRows.handle(() => currentSetRows(app));
  $('copy-link').addEventListener('click', () => void copyLink(app));
  $('export-set').addEventListener('click', async () => {
    const rows = await currentSetRows(app);
    if (typeof rows === 'string') return showError('stimulus set', rows);
    download(`${baseName(app)}-set-manifest.csv`, manifestCsv(rows), 'text/csv');
    status.textContent = `stimulus set: ${rows.length} stimuli in the manifest`;
    body.setSize = String(rows.length);
  });
  $('cmd-scale').addEventListener('change', () => {
    const v = num('cmd-scale');
    if (!Number.isFinite(v) || v < 0 || v > 3)
      return showError('stimulus', `command scale must be between 0 and 3, got ${v}`);
    clearError();
    const stimulus = app.steps.get('stimulus');
    if (stimulus) stimulus.commandScale = v;
    send({ type: 'setCommandScale', scale: v });
  });
  for (const [id, ev] of [
    ['bg-color', 'input'],
    ['dot-px', 'change'],
    ['dot-region', 'change'],
  ])
    $(id).addEventListener(ev, () => applyLook(app));
  $('video').addEventListener('click', () => void recordVideo(app));
  $('pngs').addEventListener('click', () => void savePngs(app));
}
