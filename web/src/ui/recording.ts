// 1 · Recording: a file chosen or dropped is sent to the worker; its summary fills the panel and the
// prepare form's marker lists, and the preparation runs.
import { S } from '../app/state';
import { clearWork } from '../app/saved-work';
import { dl, el } from './dom';
import { $, clearError, openSection, send, setWeights, showError, status } from './page';
import { clearAfterRecording, runPrepare } from './prepare';
import { startDemo } from './explorer';
import { MUSCLE_SETS, type MuscleSet } from '../worker/protocol';

const MAX_FILE_BYTES = 512 * 1024 * 1024;

/** The muscle set chosen for recordings (the demo always runs on the paper's). */
export function chosenMuscles(): MuscleSet {
  const v = ($('muscles') as HTMLSelectElement).value;
  return (MUSCLE_SETS as readonly string[]).includes(v) ? (v as MuscleSet) : 'face';
}

/** Sends a recording's bytes to the worker, on the chosen muscle set (the engine is rebuilt first when
 * it is on another one). */
export function importBytes(name: string, bytes: ArrayBuffer, format: string, muscles: MuscleSet = chosenMuscles()) {
  ($('muscles') as HTMLSelectElement).value = muscles;
  if (S.info?.muscle_set !== muscles) send({ type: 'setMuscles', muscles });
  const copy = bytes.slice(0);
  send({ type: 'importFile', bytes: copy, name, format, rateHz: 0 }, [copy]);
  S.pendingFile = { name, bytes, format };
}

async function loadFile(f: File) {
  clearError();
  if (f.size === 0) return showError('recording', `${f.name} is empty (0 bytes)`);
  if (f.size > MAX_FILE_BYTES)
    return showError(
      'recording',
      `${f.name} is ${(f.size / 2 ** 20).toFixed(0)} MB; at most ${MAX_FILE_BYTES / 2 ** 20} MB are accepted`,
    );
  const bytes = await f.arrayBuffer();
  status.textContent = `reading ${f.name}…`;
  S.pendingResume = null;
  S.savedCalibration = null;
  importBytes(f.name, bytes, 'auto');
}
const drop = $('drop');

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

/** The worker read the file: show its summary, fill the prepare form, prepare. */
export function onImported(summaryJson: string, name: string, restore: Record<string, unknown> | null) {
  const s = JSON.parse(summaryJson) as {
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
  };
  if (!S.pendingFile || S.pendingFile.name !== name) return;
  S.rec = { name, bytes: S.pendingFile.bytes, format: S.pendingFile.format, summary: s };
  S.pendingFile = null;
  clearAfterRecording();
  $('summary').replaceChildren(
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
  );
  // the prepare form: marker lists, nothing chosen — the core finds the head and jaw markers in the data
  // (never from the names) and the report selects what it chose
  const fill = (id: string) => {
    const sel = $(id) as HTMLSelectElement;
    sel.replaceChildren(...s.names.map((n) => el('option', { value: n }, n)));
  };
  fill('head');
  fill('jaw');
  fill('held');
  // a recording: the regularisation chosen by held-out error (the demo sets 0; a restored session
  // keeps its own)
  if (!restore && S.recordingDefaults) setWeights(S.recordingDefaults.w_size, S.recordingDefaults.w_change);
  ($('first') as HTMLInputElement).value = '0';
  ($('last') as HTMLInputElement).value = String(s.frames - 1);
  ($('last') as HTMLInputElement).max = String(s.frames - 1);
  openSection('sec-prepare');
  status.textContent = `${name}: ${s.markers} markers, ${s.frames} frames — preparing…`;
  if (restore) {
    applyPrepareOptionsToForm(restore);
    runPrepare(restore);
  } else runPrepare(null);
}

/** The worker could not read the file: say so and keep what was loaded. */
export function onImportFailed(message: string) {
  S.pendingFile = null;
  S.pendingResume = null;
  S.savedCalibration = null;
  showError('recording', message);
  openSection('sec-recording');
  status.textContent = S.rec ? `kept ${S.rec.name}` : S.prep?.demo ? 'kept the demo' : 'no recording loaded';
}

/** The file's entries that are not markers (a C3D's angles, moments, …): listed, never tracked. */
function notMarkersRow(list: { name: string; kind: string }[] | undefined): [string, string][] {
  if (!list?.length) return [];
  const shown = list.slice(0, 8).map((n) => `${n.name} (${n.kind})`);
  const more = list.length > 8 ? ` and ${list.length - 8} more` : '';
  return [['not markers', `${list.length}, never tracked: ${shown.join(', ')}${more}`]];
}

/** Wires 1 · Recording: the muscle set, the file input and the drop zone, the demo, Clear saved work (main.ts calls it once). */
export function createRecordingPanel() {
  // another muscle set: the recording (if any) is imported again on it and prepared anew
  $('muscles').addEventListener('change', () => {
    const rec = S.rec;
    if (rec && !S.prep?.demo) {
      S.pendingResume = null;
      S.savedCalibration = null;
      status.textContent = `preparing ${rec.name} again on the ${chosenMuscles() === 'face' ? 'whole face' : "paper's muscles"}…`;
      importBytes(rec.name, rec.bytes, rec.format);
    } else if (S.info?.muscle_set !== chosenMuscles()) {
      // the demo (or nothing) on another set: the explorer on the new face, nothing of the demo left
      clearAfterRecording();
      $('prepare-report').replaceChildren();
      $('summary').replaceChildren();
      send({ type: 'setMuscles', muscles: chosenMuscles() });
      status.textContent = `muscle explorer on the ${chosenMuscles() === 'face' ? 'whole face' : "paper's muscles"}`;
    }
  });
  $('file').addEventListener('change', (ev) => {
    const f = (ev.target as HTMLInputElement).files?.[0];
    if (f) void loadFile(f);
  });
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
  $('demo').addEventListener('click', () => startDemo());
  $('clear-work').addEventListener('click', async () => {
    await clearWork();
    history.replaceState(null, '', location.pathname + location.search);
    location.reload();
  });
}
