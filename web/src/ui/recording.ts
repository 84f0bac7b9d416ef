// 1 · Recording: a file chosen or dropped is sent to the worker; its summary fills the panel and the
// prepare form's marker lists, and the preparation runs. Handles the command `importBytes`.
import { NOTHING_TO_RESTORE, takeRestoring, type App } from '../app/app';
import { clearAfterRecording, setWeights } from '../app/actions';
import { recordingBytes } from '../app/derived';
import { clearWork } from '../app/saved-work';
import { dl, el } from '../page/dom';
import { $, clearError, client, openSection, send, showError, status } from '../page/page';
import { MUSCLE_SETS, type MuscleSet } from '../worker/protocol';

const MAX_FILE_BYTES = 512 * 1024 * 1024;

/** The muscle set chosen for recordings (the demo always runs on the paper's). */
export function chosenMuscles(): MuscleSet {
  const v = ($('muscles') as HTMLSelectElement).value;
  return (MUSCLE_SETS as readonly string[]).includes(v) ? (v as MuscleSet) : 'face';
}

/** Puts saved preparation options back in the form (a restored session). */
export function applyPrepareOptionsToForm(o: Record<string, unknown>) {
  const setMulti = (id: string, v: unknown) => {
    const want = new Set(Array.isArray(v) ? v.map(String) : []);
    for (const opt of Array.from(($(id) as HTMLSelectElement).options)) opt.selected = want.has(opt.value);
  };
  setMulti('head', o.head);
  setMulti('jaw', o.jaw);
  // a saved set is the user's; none saved: the core finds it in the data
  for (const id of ['head', 'jaw'] as const) $(id).dataset.chosen = Array.isArray(o[id]) ? 'user' : 'data';
  setMulti('held', o.held_out);
  ($('adapt') as HTMLInputElement).checked = o.adapt === true;
  const fr = o.frame_range as [number, number] | undefined;
  if (fr) {
    ($('first') as HTMLInputElement).value = String(fr[0]);
    ($('last') as HTMLInputElement).value = String(fr[1]);
  }
  for (const [id, k] of [
    ['fill', 'fill_gaps'],
    ['amplitude', 'amplitude'],
    ['time-scale', 'time_scale'],
    ['lowpass', 'lowpass_hz'],
  ] as const) {
    if (typeof o[k] === 'number') ($(id) as HTMLInputElement).value = String(o[k]);
  }
  ($('test-split') as HTMLInputElement).value = String(
    Math.round(100 * (typeof o.test_split === 'number' ? o.test_split : 0)),
  );
}

/** The file's entries that are not markers (a C3D's angles, moments, …): listed, never tracked. */
function notMarkersRow(list: { name: string; kind: string }[] | undefined): [string, string][] {
  if (!list?.length) return [];
  const shown = list.slice(0, 8).map((n) => `${n.name} (${n.kind})`);
  const more = list.length > 8 ? ` and ${list.length - 8} more` : '';
  return [['not markers', `${list.length}, never tracked: ${shown.join(', ')}${more}`]];
}

/** The worker's summary of a file it read. */
interface Summary {
  format: string;
  markers: number;
  frames: number;
  rate_hz: number;
  units: string;
  missing_samples: number;
  names: string[];
  warnings: string[];
  gaps: { marker: string; first: number; length: number }[];
  not_markers?: { name: string; kind: string }[];
}

/** The summary's table and warnings. */
function summaryView(name: string, s: Summary): Node[] {
  return [
    dl([
      ['file', name],
      ['format', s.format],
      ['markers', String(s.markers)],
      ['frames', `${s.frames} (${(s.frames / s.rate_hz).toFixed(2)} s)`],
      ['rate', `${s.rate_hz} Hz`],
      ['units', s.units],
      ['missing', `${s.missing_samples} samples in ${s.gaps.length} gaps`],
      ...notMarkersRow(s.not_markers),
    ]),
    ...s.warnings.map((w) => el('p', { class: 'warn' }, `⚠ ${w}`)),
  ];
}

/** The prepare form for a new file: its marker lists with nothing chosen (the core finds the head and
 * jaw markers in the data, never from the names, and the report selects what it chose), all frames. */
function fillPrepareForm(s: Summary) {
  for (const id of ['head', 'jaw', 'held'])
    ($(id) as HTMLSelectElement).replaceChildren(...s.names.map((n) => el('option', { value: n }, n)));
  ($('first') as HTMLInputElement).value = '0';
  ($('last') as HTMLInputElement).value = String(s.frames - 1);
  ($('last') as HTMLInputElement).max = String(s.frames - 1);
}

/** Wires 1 · Recording: the muscle set, the file input and the drop zone, the demo, Clear saved work,
 * the worker's reading of a file (main.ts calls it once). */
export function createRecordingPanel(app: App) {
  /** the file sent to the worker, until it is read */
  let pending: { name: string; bytes: Blob; format: string } | null = null;

  /** Sends a recording's bytes to the worker, on the chosen muscle set (the engine is rebuilt first
   * when it is on another one). */
  const importBytes = async (name: string, bytes: Blob, format: string, muscles: MuscleSet = chosenMuscles()) => {
    ($('muscles') as HTMLSelectElement).value = muscles;
    if (app.engine.get()?.info.muscle_set !== muscles) send({ type: 'setMuscles', muscles });
    pending = { name, bytes, format };
    let copy: ArrayBuffer;
    try {
      copy = await recordingBytes({ name, bytes });
    } catch (e) {
      return failed(e instanceof Error ? e.message : String(e));
    }
    // handed over: the page keeps the file, not its bytes
    if (pending?.bytes === bytes) send({ type: 'importFile', bytes: copy, name, format, rateHz: 0 }, [copy]);
  };

  const loadFile = async (f: File) => {
    clearError();
    if (f.size === 0) return showError('recording', `${f.name} is empty (0 bytes)`);
    if (f.size > MAX_FILE_BYTES)
      return showError(
        'recording',
        `${f.name} is ${(f.size / 2 ** 20).toFixed(0)} MB; at most ${MAX_FILE_BYTES / 2 ** 20} MB are accepted`,
      );
    status.textContent = `reading ${f.name}…`;
    app.restoring.set(NOTHING_TO_RESTORE);
    await importBytes(f.name, f, 'auto');
  };

  /** The worker read the file: show its summary, fill the prepare form, prepare. */
  const imported = (summaryJson: string, name: string) => {
    const s = JSON.parse(summaryJson) as Summary;
    if (!pending || pending.name !== name) return;
    const restore = takeRestoring(app, 'prepareOptions');
    app.steps.set('recording', {
      name,
      bytes: pending.bytes,
      format: pending.format,
      summary: s as unknown as Record<string, unknown>,
    });
    pending = null;
    clearAfterRecording(app, send);
    $('summary').replaceChildren(...summaryView(name, s));
    fillPrepareForm(s);
    // a recording: the regularisation chosen by held-out error (the demo sets 0; a restored session
    // keeps its own)
    const defaults = app.engine.get()?.recordingDefaults;
    if (!restore && defaults) setWeights(app, defaults.w_size, defaults.w_change);
    openSection('sec-prepare');
    status.textContent = `${name}: ${s.markers} markers, ${s.frames} frames — preparing…`;
    if (restore) applyPrepareOptionsToForm(restore);
    app.commands.prepare.call(restore);
  };

  /** The worker could not read the file: say so and keep what was loaded. */
  const failed = (message: string) => {
    pending = null;
    app.restoring.set(NOTHING_TO_RESTORE);
    showError('recording', message);
    openSection('sec-recording');
    const rec = app.steps.get('recording');
    status.textContent = rec
      ? `kept ${rec.name}`
      : app.steps.get('preparation')?.demo
        ? 'kept the demo'
        : 'no recording loaded';
  };

  app.commands.importBytes.handle(({ name, bytes, format, muscles }) => importBytes(name, bytes, format, muscles));
  client.on('imported', (e) => imported(e.summaryJson, e.name));
  client.on('error', (e) => {
    if (e.where === 'importFile') failed(e.message);
  });
  // another muscle set: the recording (if any) is imported again on it and prepared anew
  $('muscles').addEventListener('change', () => {
    const rec = app.steps.get('recording');
    const muscles = chosenMuscles();
    const which = muscles === 'face' ? 'whole face' : "paper's muscles";
    if (rec && !app.steps.get('preparation')?.demo) {
      app.restoring.set(NOTHING_TO_RESTORE);
      status.textContent = `preparing ${rec.name} again on the ${which}…`;
      importBytes(rec.name, rec.bytes, rec.format);
    } else if (app.engine.get()?.info.muscle_set !== muscles) {
      // the demo (or nothing) on another set: the explorer on the new face, nothing of the demo left
      clearAfterRecording(app, send);
      $('summary').replaceChildren();
      send({ type: 'setMuscles', muscles });
      status.textContent = `muscle explorer on the ${which}`;
    }
  });
  $('file').addEventListener('change', (ev) => {
    const f = (ev.target as HTMLInputElement).files?.[0];
    if (f) void loadFile(f);
  });
  const drop = $('drop');
  drop.addEventListener('dragover', (e) => {
    e.preventDefault();
    drop.classList.add('over');
  });
  drop.addEventListener('dragleave', () => drop.classList.remove('over'));
  drop.addEventListener('drop', (e) => {
    e.preventDefault();
    drop.classList.remove('over');
    const f = e.dataTransfer?.files?.[0];
    if (f) void loadFile(f);
  });
  $('demo').addEventListener('click', () => app.commands.demo.call());
  $('clear-work').addEventListener('click', async () => {
    await clearWork();
    history.replaceState(null, '', location.pathname + location.search);
    location.reload();
  });
}
