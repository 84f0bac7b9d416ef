// Transport: play/pause (space), the scrub bar, speed, view mode, markers and muscle lines.
import { S, store } from '../app/state';
import { $, send, viewer } from './page';

const scrub = $('scrub') as HTMLInputElement;
const speed = () => Number(($('speed') as HTMLSelectElement).value);

/** The transport for `n` frames. */
export function setTransport(n: number) {
  scrub.max = String(Math.max(0, n - 1));
  ($('play') as HTMLButtonElement).textContent = S.playing ? '❚❚' : '▶';
}
/** Frames the transport spans. */
export function transportFrames() {
  return Number(scrub.max) + 1;
}
/** Pauses and shows frame `k`. */
export function seek(k: number) {
  if (!S.result && !S.stimulus) return;
  S.playing = false;
  send({ type: 'play', playing: false, speed: speed() });
  send({ type: 'seek', frame: k });
  setTransport(transportFrames());
}
/** Shows frame `k` (0-based) on the scrub bar and its label. */
export function showOnTransport(k: number) {
  scrub.value = String(k);
  $('frame-label').textContent = S.info
    ? `${k + 1} / ${transportFrames()} · ${(k / S.info.frame_rate_hz).toFixed(2)} s`
    : '';
}
export function play(on: boolean, at = speed()) {
  S.playing = on;
  send({ type: 'play', playing: on, speed: at });
}

/** Frames there are to play: the stimulus's, else the inversion's so far; none before an inversion. */
function playable(): number {
  const r = S.result;
  return S.stimulus?.jaw.length ?? (r && S.info ? r.commands.length / S.info.controls : 0);
}

/** The stimulus panel's head-motion choice: `available` when the preparation kept the head's motion
 * (or the link carries it); `on` sets it (undefined keeps it). */
export function setHeadChoice(available: boolean, on?: boolean) {
  const box = $('stim-head') as HTMLInputElement;
  box.disabled = !available;
  box.checked = available && (on ?? box.checked);
}
/** The head's motion there is to re-apply: the stimulus's (a link's), else the preparation's; null
 * when there is none. */
export function headAvailable(): Float64Array | null {
  const s = S.stimulus?.head ?? S.prep?.headPose;
  return s && s.length > 0 ? s : null;
}
/** The head's motion shown: what there is, when chosen; else null. */
export function headSeries(): Float64Array | null {
  return ($('stim-head') as HTMLInputElement).checked ? headAvailable() : null;
}

/** Plays on the default face (`on`) or the talker's; the transport's toggle and the stimulus panel's
 * face choice both show it. `available`: whether there is a talker's face to choose (else both are
 * disabled, on the default face). */
export function setDefaultFace(on: boolean, available = !($('show-generic') as HTMLInputElement).disabled) {
  const toggle = $('show-generic') as HTMLInputElement;
  const choice = $('stim-face') as HTMLSelectElement;
  toggle.disabled = choice.disabled = !available;
  toggle.checked = on && available;
  choice.value = on || !available ? 'default' : 'talker';
  send({ type: 'showGenericFace', on: on && available });
}

/** Wires the transport: play, the scrub bar, speed, the view's choices, the keyboard, and the span that follows what there is to play (main.ts calls it once). */
export function createTransportPanel() {
  // the transport follows what there is to play: nothing of the demo (or of the run before) stays shown
  // once a recording is prepared or an inversion dropped
  for (const step of ['preparation', 'inversion', 'stimulus'] as const)
    store.subscribe(step, () => {
      const n = playable();
      setTransport(n);
      if (n === 0) {
        scrub.value = '0';
        $('frame-label').textContent = '';
      }
    });
  $('play').addEventListener('click', () => {
    play(!S.playing);
    setTransport(transportFrames());
  });
  scrub.addEventListener('input', () => seek(Number(scrub.value)));
  $('speed').addEventListener('change', () => send({ type: 'play', playing: S.playing, speed: speed() }));
  $('show-generic').addEventListener('change', (ev) => setDefaultFace((ev.target as HTMLInputElement).checked));
  $('stim-face').addEventListener('change', (ev) =>
    setDefaultFace((ev.target as HTMLSelectElement).value === 'default'),
  );
  $('view-mode').addEventListener('change', () =>
    viewer.setMode(($('view-mode') as HTMLSelectElement).value as 'face' | 'points'),
  );
  ($('show-markers') as HTMLInputElement).addEventListener('change', (ev) =>
    viewer.setMarkersVisible((ev.target as HTMLInputElement).checked),
  );
  ($('show-muscles') as HTMLInputElement).addEventListener('change', (ev) =>
    viewer.setMusclesVisible((ev.target as HTMLInputElement).checked),
  );
  document.addEventListener('keydown', (e) => {
    if (
      e.code === 'Space' &&
      !(
        e.target instanceof HTMLInputElement ||
        e.target instanceof HTMLSelectElement ||
        e.target instanceof HTMLButtonElement
      )
    ) {
      e.preventDefault();
      $('play').click();
    }
  });
}
