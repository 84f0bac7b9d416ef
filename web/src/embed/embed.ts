// The embeddable player: `embed.html#s=…` shows a stimulus link's face alone (no panels), paused on its
// first frame, and speaks Player.js to the page that embeds it (`playerjs.ts`): events ready, play,
// pause, ended, timeupdate; methods play, pause, getPaused, getDuration, getCurrentTime,
// setCurrentTime, addEventListener. `?autoplay=1` plays at once. The same core worker and viewer as the
// app; the forward simulation replays the link's commands bit for bit.
//
// `?bundle=URL` (a zip that the app's *Export bundle* wrote, served by this site) plays the bundle's link
// instead of the hash, textured from its photo.
//
// For scripts and tests: `document.body.dataset` `playerReady` (frames), `playerFrame` (last frame
// shown), `playerEnded` (times played to the end), `playerError`, `playerPhoto` (`468`: textured).
import { createViewer } from '../viewer/viewer';
import {
  PROTOCOL_VERSION,
  faceKey,
  loadStimulusMsg,
  poseAt,
  type Event,
  type Msg,
  type Request,
} from '../worker/protocol';
import { Receiver } from './playerjs';
import { MAX_BUNDLE, readBundle, uvFromLandmarks } from '../app/bundle-format';

const body = document.body.dataset;
const message = document.getElementById('message') as HTMLElement;
const viewer = createViewer(document.getElementById('viewport') as HTMLElement);
const worker = new Worker(new URL('../worker/core.worker.ts', import.meta.url), { type: 'module' });
const send = (r: Msg, transfer: Transferable[] = []) =>
  worker.postMessage({ v: PROTOCOL_VERSION, ...r } as Request, transfer);

/** The link played: the hash, or a bundle's; and a bundle's photo. */
const src = { hash: location.hash, photo: null as { canvas: HTMLCanvasElement; points: Float32Array } | null };
/** The engine the worker built last (its model, regions and face). */
let ready: Extract<Event, { type: 'ready' }> | null = null;
const st = {
  frames: 0,
  rate: 60,
  frame: 0,
  playing: false,
  ended: 0,
  lastTimeupdate: -1,
  seekTo: null as number | null,
  head: null as Float64Array | null,
};

/** Shows frame `k`, paused: frames that arrive until it does (a loop's wrap in flight) are ignored. */
function seekTo(k: number) {
  st.seekTo = k;
  send({ type: 'seek', frame: k });
}

function fail(text: string) {
  message.textContent = `⚠ ${text}`;
  body.playerError = text;
  receiver.emit('error', { code: 1, msg: text });
}

function play() {
  if (st.frames === 0 || st.playing) return;
  if (st.frame >= st.frames - 1) seekTo(0);
  st.playing = true;
  send({ type: 'play', playing: true, speed: 1 });
  receiver.emit('play');
}
function pause() {
  if (!st.playing) return;
  st.playing = false;
  send({ type: 'play', playing: false, speed: 1 });
  receiver.emit('pause');
}

/** Played to the end: paused on the last frame, and the parent told. */
function ended() {
  st.playing = false;
  send({ type: 'play', playing: false, speed: 1 });
  st.frame = st.frames - 1;
  st.ended++;
  body.playerEnded = String(st.ended);
  receiver.emit('timeupdate', { seconds: st.frames / st.rate, duration: st.frames / st.rate });
  receiver.emit('ended');
}

const receiver = new Receiver({
  play,
  pause,
  paused: () => !st.playing,
  duration: () => st.frames / st.rate,
  currentTime: () => st.frame / st.rate,
  setCurrentTime(s) {
    if (st.frames === 0) return;
    const k = Math.min(st.frames - 1, Math.round(s * st.rate));
    st.playing = false;
    send({ type: 'play', playing: false, speed: 1 });
    seekTo(k);
  },
});

worker.onmessage = (ev: MessageEvent<Event>) => {
  const e = ev.data;
  switch (e.type) {
    case 'building':
      // the shaders' first compile and draw while the worker builds the face (the first build's)
      viewer.warmUp();
      break;
    case 'ready': {
      viewer.setMesh(
        e.triangles,
        e.info.nodes_per_layer,
        e.segmentOwners,
        e.info.muscle_list.map((m) => m.control),
      );
      viewer.setMusclesVisible(false);
      viewer.setEyes(e.eyes);
      viewer.setTeeth(e.rest, e.jawHinge);
      if (src.photo) {
        viewer.setTexture(src.photo.canvas, uvFromLandmarks(src.photo.points, e.info.nodes_per_layer));
        body.playerPhoto = '468';
      }
      // the link read by the core, for this engine's model (answered by 'link')
      ready = e;
      send({ type: 'decodeLink', id: 1, hash: src.hash });
      return;
    }
    case 'link': {
      if (e.error !== null || !e.stimulus || !ready) return fail(e.error ?? 'could not read the stimulus link');
      const s = e.stimulus;
      // the link's muscle set: the worker rebuilds its engine and says 'ready' again on it
      if (s.muscles !== ready.info.muscle_set || faceKey(s.face) !== ready.faceKey)
        return send({ type: 'setMuscles', muscles: s.muscles, face: s.face ?? null });
      // the talker's calibration the stimulus plays with
      if (s.profile) send({ type: 'setProfile', json: JSON.stringify(s.profile) });
      st.rate = s.rateHz;
      st.head = s.head ?? null;
      viewer.setMode(s.view.mode);
      viewer.setLook({ background: s.view.background ?? null, dotPx: s.view.dotPx ?? 4 });
      if (s.view.dots) viewer.setDotNodes(ready.regions[s.view.dots]);
      send(loadStimulusMsg(s));
      return;
    }
    case 'stimulus':
      st.frames = e.frames;
      // paused on the first frame until the parent (or ?autoplay) says play
      send({ type: 'play', playing: false, speed: 1 });
      seekTo(0);
      body.playerReady = String(e.frames);
      receiver.ready(location.href);
      if (new URLSearchParams(location.search).get('autoplay') === '1') play();
      return;
    case 'frame': {
      // paused and not waiting for a seek: a frame still in flight from playback (e.g. the loop's
      // wrap to frame 0 after the end) is not shown
      const stray = e.mode === 'playback' && !st.playing && st.seekTo !== e.frame;
      if (!stray) {
        viewer.setJaw((e.jawDeg * Math.PI) / 180, [e.jawShiftMm[0] / 1000, e.jawShiftMm[1] / 1000]);
        viewer.setHeadPose(poseAt(st.head, e.frame));
        viewer.update(e.positions, e.muscleLines, e.activations);
      }
      send({ type: 'returnBuffer', positions: e.positions, muscleLines: e.muscleLines }, [
        e.positions.buffer,
        e.muscleLines.buffer,
      ]);
      if (e.mode !== 'playback' || stray) return;
      if (st.seekTo === e.frame) st.seekTo = null;
      // the worker loops: a frame before the one shown last, while playing, is the wrap
      if (st.playing && e.frame < st.frame) {
        // the wrap came before the last frame was seen: show the last frame, and end
        seekTo(st.frames - 1);
        return ended();
      }
      st.frame = e.frame;
      body.playerFrame = String(e.frame);
      // the last frame is shown: the stimulus has ended
      if (st.playing && e.frame === st.frames - 1) return ended();
      if (e.frame !== st.lastTimeupdate) {
        st.lastTimeupdate = e.frame;
        receiver.emit('timeupdate', { seconds: e.frame / st.rate, duration: st.frames / st.rate });
      }
      return;
    }
    case 'error':
      fail(`${e.where}: ${e.message}`);
      return;
    default:
      return;
  }
};
worker.onerror = (ev) => fail(ev.message || 'the core worker failed to start');
/** A bundle from this site (`?bundle=`), read before the engine is built on its link (the worker builds
 * the link's own muscle set and face from the start: the face is built once). */
async function start() {
  const b = new URLSearchParams(location.search).get('bundle');
  if (b) {
    try {
      const at = new URL(b, location.href);
      if (at.origin !== location.origin) throw new Error('a bundle must come from this site');
      const res = await fetch(at);
      if (!res.ok) throw new Error(`${at.pathname}: HTTP ${res.status}`);
      const bytes = new Uint8Array(await res.arrayBuffer());
      if (bytes.length > MAX_BUNDLE) throw new Error(`the bundle is over ${MAX_BUNDLE >> 20} MB`);
      const r = await readBundle(bytes);
      [src.hash, src.photo] = [r.hash, r.photo];
    } catch (e) {
      return fail(`bundle: ${e instanceof Error ? e.message : String(e)}`);
    }
  }
  send({ type: 'init', muscles: 'face', link: src.hash });
}
void start();
