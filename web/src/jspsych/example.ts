// An example jsPsych 8 experiment with the facedyn plugin: one short synthetic utterance (a smile that
// opens into a rounded vowel, the jaw opening 8°) made into a stimulus link here by the core (its wasm
// module loaded on this page: `encodeStimulus`), shown three times —
// amplitude 1.0 with the audio in sync, amplitude 0.5 with the audio 100 ms late, amplitude 1.0 with
// it 100 ms early — with F / J as the response keys; then the data collected, as a table
// (`#experiment-data`; `document.body.dataset.experimentDone` = trials).
import { initJsPsych } from 'jspsych';
import 'jspsych/css/jspsych.css';
import FacedynPlugin from './plugin-facedyn';
import init from '../core-pkg/facedyn_core.js';
import { MODEL_ID } from '../app/link';
import { encodeStimulus } from '../worker/link-codec';

declare const __FACEDYN_VERSION__: string;

const RATE = 60;
const FRAMES = 90;

/** The stimulus link (hash) at command scale `scale`. */
function link(scale: number): string {
  const commands = new Float64Array(FRAMES * 7);
  const jaw = new Float64Array(FRAMES);
  for (let f = 0; f < FRAMES; f++) {
    const t = f / (FRAMES - 1);
    const rise = Math.sin(Math.PI * t);
    commands[f * 7 + 1] = 0.8 * Math.max(0, Math.sin(2 * Math.PI * t)); // LAO+ZYG: a smile first
    commands[f * 7 + 5] = commands[f * 7 + 6] = 0.7 * Math.max(0, -Math.sin(2 * Math.PI * t)); // OOS/OOI: then rounding
    jaw[f] = ((8 * Math.PI) / 180) * rise;
  }
  // the paper's 7 controls (a link says its muscle set: the player builds the face it needs)
  return encodeStimulus({
    muscles: 'paper',
    model: { id: MODEL_ID, version: __FACEDYN_VERSION__ },
    rateHz: RATE,
    commands,
    jaw,
    commandScale: scale,
    view: { mode: 'face' },
    manipulation: { amplitude: 1, timeScale: 1, frameRange: null, lowpassHz: null, source: 'example utterance' },
  }).hash;
}

/** A 150 ms tone at 220 Hz as a WAV file (the "speech"). */
function tone(): string {
  const rate = 22050;
  const n = Math.round(0.15 * rate);
  const buf = new DataView(new ArrayBuffer(44 + 2 * n));
  const text = (o: number, s: string) => [...s].forEach((c, i) => buf.setUint8(o + i, c.charCodeAt(0)));
  text(0, 'RIFF');
  buf.setUint32(4, 36 + 2 * n, true);
  text(8, 'WAVEfmt ');
  buf.setUint32(16, 16, true);
  buf.setUint16(20, 1, true);
  buf.setUint16(22, 1, true);
  buf.setUint32(24, rate, true);
  buf.setUint32(28, 2 * rate, true);
  buf.setUint16(32, 2, true);
  buf.setUint16(34, 16, true);
  text(36, 'data');
  buf.setUint32(40, 2 * n, true);
  for (let i = 0; i < n; i++)
    buf.setInt16(
      44 + 2 * i,
      Math.round(8000 * Math.sin((2 * Math.PI * 220 * i) / rate) * Math.sin((Math.PI * i) / n)),
      true,
    );
  return URL.createObjectURL(new Blob([buf.buffer], { type: 'audio/wav' }));
}

const audio = tone();
const jsPsych = initJsPsych({
  on_finish: () => {
    const rows = jsPsych.data.get().filter({ trial_type: 'facedyn' }).values() as Record<string, unknown>[];
    const cols = [
      'trial_index',
      'amplitude',
      'audio_offset_ms',
      'audio_played',
      'duration_s',
      'ended',
      'response',
      'rt',
      'first_frame_time',
    ];
    const table = document.createElement('table');
    table.id = 'experiment-data';
    table.innerHTML = `<thead><tr>${cols.map((c) => `<th>${c}</th>`).join('')}</tr></thead>`;
    const tb = document.createElement('tbody');
    for (const r of rows) {
      const tr = document.createElement('tr');
      for (const c of cols) {
        const td = document.createElement('td');
        const v = r[c];
        td.textContent = typeof v === 'number' ? String(Math.round(v * 1000) / 1000) : String(v ?? '–');
        tr.appendChild(td);
      }
      tb.appendChild(tr);
    }
    table.appendChild(tb);
    const h = document.createElement('h2');
    h.textContent = 'collected data';
    jsPsych.getDisplayElement().replaceChildren(h, table);
    document.body.dataset.experimentDone = String(rows.length);
  },
});
async function run() {
  await init();
  const trials = [
    { amplitude: 1.0, audio_offset_ms: 0 },
    { amplitude: 0.5, audio_offset_ms: 100 },
    { amplitude: 1.0, audio_offset_ms: -100 },
  ].map((c) => ({
    type: FacedynPlugin,
    stimulus: link(c.amplitude),
    audio,
    audio_offset_ms: c.audio_offset_ms,
    choices: ['f', 'j'],
    response_ends_trial: false,
    prompt: '<p>Press F or J while the face speaks.</p>',
    data: { amplitude: c.amplitude },
  }));
  await jsPsych.run(trials);
}
void run();
