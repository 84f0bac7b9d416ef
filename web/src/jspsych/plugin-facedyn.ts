// A jsPsych 8 plugin that plays a facedyn stimulus link in the embeddable player (`embed.html`, driven
// over Player.js), optionally with its speech audio at an offset, records a keyboard (or button)
// response timed from the first frame shown, and ends after the response or the stimulus.
//
// Built as an ES module into the site (`dist/jspsych-facedyn.js`); an experiment imports it beside
// jsPsych 8:
//
//   import FacedynPlugin from './jspsych-facedyn.js';
//   timeline.push({ type: FacedynPlugin, stimulus: 'https://…/#s=1.…', choices: ['f', 'j'] });
//
// Data: `response` (key or button index, null without one), `rt` (ms from the first frame shown, null
// without a response), `first_frame_time` (performance.now() of the first frame shown), `duration_s`
// (the stimulus' length), `ended` (played to its end), `stimulus`, `audio_offset_ms`, `audio_played`
// (false when the browser refused to play sound, null without audio).
import type { JsPsych, JsPsychPlugin, ParameterType, TrialType } from 'jspsych';

// jsPsych's ParameterType values (stable since jsPsych 7), written out so that the plugin module does not
// bundle a second copy of jsPsych: the experiment brings its own.
const BOOL = 0 as ParameterType.BOOL;
const STRING = 1 as ParameterType.STRING;
const INT = 2 as ParameterType.INT;
const KEYS = 6 as ParameterType.KEYS;
const HTML_STRING = 8 as ParameterType.HTML_STRING;

const info = <const>{
  name: 'facedyn',
  version: '1.0.0',
  parameters: {
    /** A stimulus link (`…#s=1.…`), or its hash (with or without `#`). */
    stimulus: { type: STRING, default: undefined },
    /** The embeddable player, relative to the experiment page. */
    player_url: { type: STRING, default: 'embed.html' },
    /** The speech audio's URL (none: silent). */
    audio: { type: STRING, default: null },
    /** Audio onset relative to the first frame (ms; + = later). */
    audio_offset_ms: { type: INT, default: 0 },
    /** Keys that count as a response (`"ALL_KEYS"`, `"NO_KEYS"` or a list). */
    choices: { type: KEYS, default: 'ALL_KEYS' },
    /** Button labels (a response by clicking; none: keys only). */
    buttons: { type: STRING, array: true, default: [] },
    /** HTML shown under the face. */
    prompt: { type: HTML_STRING, default: null },
    /** The trial ends at the response. */
    response_ends_trial: { type: BOOL, default: true },
    /** The trial ends when the stimulus has played to its end. */
    trial_ends_after_stimulus: { type: BOOL, default: true },
    /** Player size (CSS pixels). */
    width: { type: INT, default: 480 },
    height: { type: INT, default: 360 },
  },
  data: {
    response: { type: STRING },
    rt: { type: INT },
    first_frame_time: { type: INT },
    duration_s: { type: INT },
    ended: { type: BOOL },
    stimulus: { type: STRING },
    audio_offset_ms: { type: INT },
    audio_played: { type: BOOL },
  },
};

type Info = typeof info;

export default class FacedynPlugin implements JsPsychPlugin<Info> {
  static info = info;
  constructor(private jsPsych: JsPsych) {}

  trial(display: HTMLElement, trial: TrialType<Info>) {
    // a whole link, its hash, or the hash without '#'
    const tail = trial.stimulus.includes('#') ? trial.stimulus.slice(trial.stimulus.indexOf('#') + 1) : trial.stimulus;
    const hash = `#${tail}`;
    if (!hash.startsWith('#s='))
      throw new Error(`facedyn: the stimulus is not a stimulus link (${trial.stimulus.slice(0, 40)}…)`);
    const frame = document.createElement('iframe');
    frame.src = `${trial.player_url}${hash}`;
    frame.width = String(trial.width);
    frame.height = String(trial.height);
    frame.style.border = '0';
    frame.title = 'stimulus';
    display.replaceChildren(frame);
    if (trial.prompt) display.insertAdjacentHTML('beforeend', `<div class="facedyn-prompt">${trial.prompt}</div>`);
    const buttons = (trial.buttons ?? []).map((label, k) => {
      const b = document.createElement('button');
      b.className = 'jspsych-btn';
      b.textContent = label;
      b.disabled = true;
      b.addEventListener('click', () => respond(k));
      display.appendChild(b);
      return b;
    });
    const audio = trial.audio ? new Audio(trial.audio) : null;
    const data = {
      response: null as string | number | null,
      rt: null as number | null,
      first_frame_time: null as number | null,
      duration_s: null as number | null,
      ended: false,
      stimulus: trial.stimulus,
      audio_offset_ms: trial.audio_offset_ms,
      audio_played: null as boolean | null,
    };
    let keyboard: unknown = null;
    let audioTimer: ReturnType<typeof setTimeout> | null = null;
    let done = false;
    const call = (method: string, value?: unknown, listener?: string) =>
      frame.contentWindow?.postMessage(JSON.stringify({ context: 'player.js', method, value, listener }), '*');

    const end = () => {
      if (done) return;
      done = true;
      window.removeEventListener('message', onMessage);
      if (keyboard) this.jsPsych.pluginAPI.cancelKeyboardResponse(keyboard as never);
      if (audioTimer) clearTimeout(audioTimer);
      audio?.pause();
      display.replaceChildren();
      this.jsPsych.finishTrial(data);
    };
    const respond = (r: string | number) => {
      if (data.response !== null || data.first_frame_time === null) return;
      data.response = r;
      data.rt = Math.round(performance.now() - data.first_frame_time);
      if (trial.response_ends_trial) end();
    };
    const firstFrame = () => {
      data.first_frame_time = performance.now();
      buttons.forEach((b) => (b.disabled = false));
      if (trial.choices !== 'NO_KEYS') {
        keyboard = this.jsPsych.pluginAPI.getKeyboardResponse({
          callback_function: (i: { key: string }) => respond(i.key),
          valid_responses: trial.choices,
          rt_method: 'performance',
          persist: false,
          allow_held_key: false,
        });
      }
      if (audio) {
        const off = trial.audio_offset_ms ?? 0;
        // a browser may refuse to play sound before the participant has interacted with the page:
        // recorded in the data, not thrown
        const start = () =>
          audio.play().then(
            () => (data.audio_played = true),
            () => (data.audio_played = false),
          );
        if (off >= 0) audioTimer = setTimeout(() => void start(), off);
        else {
          audio.currentTime = -off / 1000;
          void start();
        }
      }
    };
    const onMessage = (e: MessageEvent) => {
      if (e.source !== frame.contentWindow || typeof e.data !== 'string') return;
      let m: { context?: string; event?: string; value?: unknown };
      try {
        m = JSON.parse(e.data);
      } catch {
        return;
      }
      if (m.context !== 'player.js') return;
      if (m.event === 'ready') {
        call('getDuration', undefined, 'duration');
        call('play');
      } else if (m.event === 'getDuration' && typeof m.value === 'number') data.duration_s = m.value;
      else if (m.event === 'timeupdate' && data.first_frame_time === null) firstFrame();
      else if (m.event === 'ended') {
        data.ended = true;
        if (trial.trial_ends_after_stimulus) end();
      } else if (m.event === 'error') {
        display.insertAdjacentHTML('beforeend', `<p>the stimulus could not be played</p>`);
      }
    };
    window.addEventListener('message', onMessage);
    frame.addEventListener('load', () => {
      for (const ev of ['ready', 'timeupdate', 'ended', 'error']) call('addEventListener', ev, ev);
    });
  }
}
