// Transport: play/pause (space), the scrub bar, speed, view mode, markers and muscle lines, the default
// face's toggle and the head-motion choice; the span follows what there is to play. Handles the
// commands `seek` and `play`.
import type { App, Choice } from '../app/app';
import { $, body, client, send, viewer } from '../page/page';

const speed = () => Number(($('speed') as HTMLSelectElement).value);

/** Wires the transport (main.ts calls it once). */
export function createTransportPanel(app: App) {
  const scrub = $('scrub') as HTMLInputElement;
  const info = () => app.engine.get()?.info;

  /** The transport for `n` frames (the play button shows what a press does). */
  const span = (n: number) => {
    scrub.max = String(Math.max(0, n - 1));
    ($('play') as HTMLButtonElement).textContent = app.playing.get() ? '❚❚' : '▶';
  };
  const frames = () => Number(scrub.max) + 1;

  /** Frames there are to play: the stimulus's, else the inversion's so far; none before an inversion. */
  const playable = (): number => {
    const r = app.steps.get('inversion');
    const i = info();
    return app.steps.get('stimulus')?.jaw.length ?? (r && i ? r.commands.length / i.controls : 0);
  };

  /** Pauses and shows frame `k`. */
  const seek = (k: number) => {
    if (!app.steps.get('inversion') && !app.steps.get('stimulus')) return;
    app.playing.set(false);
    send({ type: 'play', playing: false, speed: speed() });
    send({ type: 'seek', frame: k });
  };

  const play = (on: boolean, at = speed()) => {
    app.playing.set(on);
    send({ type: 'play', playing: on, speed: at });
  };

  /** Plays on the default face or the talker's: the toggle and the stimulus panel's face choice both
   * show it (both disabled, on the default face, when there is no talker's face). */
  const showDefaultFace = ({ available, on }: Choice) => {
    const toggle = $('show-generic') as HTMLInputElement;
    const choice = $('stim-face') as HTMLSelectElement;
    toggle.disabled = choice.disabled = !available;
    toggle.checked = on && available;
    choice.value = on || !available ? 'default' : 'talker';
    send({ type: 'showGenericFace', on: on && available });
  };

  /** The head-motion choice: enabled when there is head motion, checked when it is re-applied. */
  const showHead = ({ available, on }: Choice) => {
    const box = $('stim-head') as HTMLInputElement;
    box.disabled = !available;
    box.checked = available && on;
  };

  app.commands.seek.handle(seek);
  app.commands.play.handle(({ on, speed: at }) => play(on, at));
  // the transport follows what there is to play: nothing of the demo (or of the run before) stays shown
  // once a recording is prepared or an inversion dropped
  for (const step of ['preparation', 'inversion', 'stimulus'] as const)
    app.steps.subscribe(step, () => {
      const n = playable();
      span(n);
      if (n === 0) {
        scrub.value = '0';
        $('frame-label').textContent = '';
      }
    });
  app.steps.subscribe('preparation', (v) => {
    if (!v) delete body.playFrame;
  });
  app.playing.subscribe(() => span(frames()));
  client.on('stimulus', (e) => span(e.frames));
  // the frame shown, on the scrub bar and its label
  app.frame.subscribe((k) => {
    // (a preparation sets the frame to 0 with nothing to play yet: the transport stays empty)
    if (k < 0 || playable() === 0) return;
    scrub.value = String(k);
    const i = info();
    $('frame-label').textContent = i ? `${k + 1} / ${frames()} · ${(k / i.frame_rate_hz).toFixed(2)} s` : '';
  });
  app.defaultFace.subscribe(showDefaultFace);
  app.head.subscribe(showHead);
  $('play').addEventListener('click', () => play(!app.playing.get()));
  scrub.addEventListener('input', () => seek(Number(scrub.value)));
  $('speed').addEventListener('change', () => send({ type: 'play', playing: app.playing.get(), speed: speed() }));
  $('show-generic').addEventListener('change', (ev) =>
    app.defaultFace.set({ ...app.defaultFace.get(), on: (ev.target as HTMLInputElement).checked }),
  );
  $('stim-face').addEventListener('change', (ev) =>
    app.defaultFace.set({ ...app.defaultFace.get(), on: (ev.target as HTMLSelectElement).value === 'default' }),
  );
  $('stim-head').addEventListener('change', (ev) =>
    app.head.set({ ...app.head.get(), on: (ev.target as HTMLInputElement).checked }),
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
