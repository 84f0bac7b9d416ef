// 6 · Stimulus: a command scale, the stimulus link (decoded when the page opens with one), a WebM of
// the face or the point-light display with the speech audio at an offset, or a PNG sequence.
import { zipSync } from 'fflate';
import { S, store } from '../app/state';
import { LinkError, MODEL_ID, makeLink, readLink, type Stimulus } from '../app/link';
import { manifestCsv, setRows, type SetRow } from '../app/stimulus-set';
import { download } from './dom';
import { $, body, clearError, client, num, openSection, send, showError, status, viewer, waitFrame } from './page';
import { drawResultPlots, setExports, STIMULUS_EXPORTS } from './results';
import { headAvailable, headSeries, play, seek, setHeadChoice, setTransport } from './transport';
import { invertOptions } from './invert';
import { faceKey, loadStimulusMsg, type Face, type Region } from '../worker/protocol';
import { baseName } from '../app/derived';

/** The stimulus the page plays: the link's it opened or made (quantised as the link holds it), else the
 * inversion's (made into a link, it is quantised: `makeLink`). */
export function currentStimulus(): Stimulus | null {
  const { info, result } = S;
  const calibration = store.get('calibration');
  if (!info) return null;
  if (S.stimulus) return S.stimulus;
  if (!result?.done || !result.jaw) return null;
  const o = S.lastPrepareOptions as {
    amplitude?: number;
    time_scale?: number;
    frame_range?: [number, number];
    lowpass_hz?: number;
  };
  return {
    model: { id: MODEL_ID, version: info.version },
    rateHz: info.frame_rate_hz,
    muscles: info.muscle_set ?? 'face',
    ...faceShown(),
    ...headShown(),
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
      source: S.rec?.name ?? (S.prep?.demo ? 'demo: Experiment 1' : ''),
    },
  };
}

/** The face the playback runs on, as a stimulus carries it: the talker's unless the default face is
 * chosen (or there is none). */
function headShown(): { head?: Float64Array } {
  const h = headSeries();
  return h ? { head: h } : {};
}
function faceShown(): { face?: Face } {
  const face = S.talkerFace();
  return face && !($('show-generic') as HTMLInputElement).checked ? { face } : {};
}

/** The set the stimulus panel's levels make of the current stimulus (its rows and links, made by the
 * core); a message when a level is refused, a link cannot be made, or there is nothing inverted. */
export async function currentSetRows(): Promise<SetRow[] | string> {
  const s = currentStimulus();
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
      { talker: S.talkerFace(), head: headAvailable() },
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
function applyLook() {
  const l = look();
  viewer.setLook({ background: l.background ?? null, dotPx: l.dotPx });
  viewer.setDotNodes(l.dots && S.regions ? S.regions[l.dots] : null);
}

/** Opens a stimulus link (`rebuild`: a bundle's, which replaces the recording and rebuilds the engine);
 * false (with the error shown, and nothing of the page changed) when it cannot be read. */
export async function openLink(hash: string, rebuild = false): Promise<boolean> {
  const info = S.info;
  if (!info) return false;
  try {
    const s = await readLink(client, hash);
    if (rebuild) {
      // a bundle's stimulus replaces the recording and everything after it
      S.rec = null;
      S.prep = null;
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
    S.result = {
      commands: Array.from(s.commands),
      rms: [],
      report: null,
      jaw: s.jaw,
      jawShift: s.jawShift ?? null,
      done: true,
      options: invertOptions(),
      elapsedMs: 0,
    };
    S.stimulus = s;
    ($('cmd-scale') as HTMLInputElement).value = String(s.commandScale);
    ($('view-mode') as HTMLSelectElement).value = s.view.mode;
    viewer.setMode(s.view.mode);
    if (s.view.background) ($('bg-color') as HTMLInputElement).value = s.view.background;
    if (s.view.dotPx) ($('dot-px') as HTMLInputElement).value = String(s.view.dotPx);
    ($('dot-region') as HTMLSelectElement).value = s.view.dots ?? '';
    applyLook();
    setHeadChoice(!!s.head, !!s.head);
    // the link's muscle set and face first (the worker rebuilds its engine and says 'ready' before it plays)
    if (rebuild || s.muscles !== info.muscle_set || faceKey(s.face) !== faceKey(S.engineFace))
      send({ type: 'setMuscles', muscles: s.muscles, face: s.face ?? null });
    send(loadStimulusMsg(s));
    S.mode = 'playback';
    S.playing = true;
    setTransport(s.jaw.length);
    drawResultPlots();
    setExports(true, STIMULUS_EXPORTS);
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

/** Wires 6 · Stimulus: the link, the set's manifest, the command scale, the look, the WebM and the PNG sequence (main.ts calls it once). */
export function createStimulusPanel() {
  $('copy-link').addEventListener('click', async () => {
    const cur = currentStimulus();
    if (!cur) return showError('stimulus', 'invert a recording first');
    // the face chosen now (a link opened on a talker's face may be replayed on the default one)
    const { face: _face, head: _head, ...rest } = cur;
    const mode = ($('view-mode') as HTMLSelectElement).value as 'face' | 'points';
    let s: Stimulus = {
      ...rest,
      ...faceShown(),
      ...headShown(),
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
    S.stimulus = s;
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
  });
  $('export-set').addEventListener('click', async () => {
    const rows = await currentSetRows();
    if (typeof rows === 'string') return showError('stimulus set', rows);
    download(`${baseName()}-set-manifest.csv`, manifestCsv(rows), 'text/csv');
    status.textContent = `stimulus set: ${rows.length} stimuli in the manifest`;
    body.setSize = String(rows.length);
  });
  $('cmd-scale').addEventListener('change', () => {
    const v = num('cmd-scale');
    if (!Number.isFinite(v) || v < 0 || v > 3)
      return showError('stimulus', `command scale must be between 0 and 3, got ${v}`);
    clearError();
    if (S.stimulus) S.stimulus.commandScale = v;
    send({ type: 'setCommandScale', scale: v });
  });
  $('bg-color').addEventListener('input', applyLook);
  $('dot-px').addEventListener('change', applyLook);
  $('dot-region').addEventListener('change', applyLook);
  $('video').addEventListener('click', async () => {
    const s = currentStimulus();
    if (!s || !S.info) return;
    if (typeof MediaRecorder === 'undefined')
      return showError('video', 'this browser has no MediaRecorder; use the PNG sequence');
    const n = s.jaw.length;
    const stream = viewer.canvas.captureStream(S.info.frame_rate_hz);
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
    seek(0);
    await waitFrame(0);
    recorder.start();
    const offset = num('audio-offset') || 0;
    if (src && audioCtx) src.start(audioCtx.currentTime + Math.max(0, offset), Math.max(0, -offset));
    play(true, 1);
    status.textContent = `recording video: ${(n / s.rateHz).toFixed(1)} s…`;
    await new Promise((r) => setTimeout(r, (n / s.rateHz) * 1000 + 150));
    recorder.stop();
    await stopped;
    // the canvas capture ends with the recording: a live capture track makes every later render read the
    // canvas back (the app, and an export after it, ran 4–5 × slower)
    for (const t of stream.getTracks()) t.stop();
    src?.stop();
    void audioCtx?.close();
    download(`${baseName()}-stimulus.webm`, new Blob(chunks, { type: mime }), mime);
    status.textContent = 'video saved';
  });
  $('pngs').addEventListener('click', async () => {
    const s = currentStimulus();
    if (!s) return;
    const n = Math.min(s.jaw.length, 3000);
    const files: Record<string, Uint8Array> = {};
    for (let f = 0; f < n; f++) {
      seek(f);
      await waitFrame(f);
      const blob = await new Promise<Blob | null>((r) => viewer.canvas.toBlob(r, 'image/png'));
      if (blob) files[`frame-${String(f).padStart(5, '0')}.png`] = new Uint8Array(await blob.arrayBuffer());
      if (f % 30 === 0) status.textContent = `PNG ${f + 1} / ${n}`;
    }
    download(`${baseName()}-frames.zip`, zipSync(files, { level: 0 }), 'application/zip');
    status.textContent =
      n < s.jaw.length
        ? `saved the first ${n} frames as PNG (the sequence is capped at 3000)`
        : `saved ${n} PNG frames`;
  });
}
