// A stimulus set exported as files: each row's frame-exact video and timing CSV, and the manifest naming
// them (`app/stimulus-set.ts`), into a folder the user picks (the File System Access API) or, where the
// browser has no folder picker or the user chooses it, one zip (fflate's streaming `Zip`, stored: the
// videos are compressed already) assembled from a staging folder in the origin's private file system.
// Either way a set half exported is kept: pressing Export again on the same set (the same manifest and
// encoding) keeps the rows already written and renders the rest — after a Cancel, a closed tab or a
// crash. A folder holding another set is refused, and nothing in it is touched.
//
// Each row is rendered as its link plays: the link's quantised commands at its command scale, view,
// face and head motion, with the panel's speech audio at the row's offset; the page plays what it
// played before once the set is done.
//
// For scripts and tests: `document.body.dataset.setFiles` (rows in the destination at the end),
// `setKept` (rows found already written), `setWritten` (rows rendered by this export), `setDone`
// (`zip` or `folder` once the set is complete), `setCancelled` (rows in the destination after a Cancel).
import { Zip, ZipPassThrough } from 'fflate';
import type { App } from '../app/app';
import type { Stimulus } from '../app/link';
import {
  MANIFEST_NAME,
  manifestCsv,
  parseManifest,
  rowsToWrite,
  timingName,
  videoName,
  type ManifestRow,
  type SetRow,
} from '../app/stimulus-set';
import { download } from '../page/dom';
import { $, body, client, send, showError, status, viewer } from '../page/page';
import { chooseEncoding, chosenAudio, job, renderVideo, stimulusView, type Encoding } from '../page/video';
import { baseName } from '../app/derived';
import { loadStimulusMsg } from '../worker/protocol';

/** Where a set's files go: a folder (the user's, or the staging one of a zip). */
interface Destination {
  dir: FileSystemDirectoryHandle;
  kind: 'folder' | 'zip';
}
/** The set's encoding as its folder records it (`set.json`): a resume needs the same. */
const SETTINGS_NAME = 'set.json';

async function names(dir: FileSystemDirectoryHandle): Promise<Set<string>> {
  const out = new Set<string>();
  for await (const [name, h] of dir.entries()) if (h.kind === 'file') out.add(name);
  return out;
}
async function readText(dir: FileSystemDirectoryHandle, name: string): Promise<string> {
  return (await (await dir.getFileHandle(name)).getFile()).text();
}
/** Writes a file whole: a writable stream commits on close, so a file that is there is complete. */
async function write(dir: FileSystemDirectoryHandle, name: string, data: BufferSource | string) {
  const w = await (await dir.getFileHandle(name, { create: true })).createWritable();
  await w.write(data);
  await w.close();
}

type Picker = (o?: { id?: string; mode?: 'readwrite' }) => Promise<FileSystemDirectoryHandle>;
/** The folder the user picks; null when the browser has no picker. */
function folderPicker(): Picker | null {
  const p = (window as unknown as { showDirectoryPicker?: Picker }).showDirectoryPicker;
  return typeof p === 'function' ? p.bind(window) : null;
}

/** A stable name for a set's staging folder: a digest of its manifest and encoding. */
async function stagingName(manifest: string, settings: string): Promise<string> {
  const d = await crypto.subtle.digest('SHA-256', new TextEncoder().encode(manifest + settings));
  return `facedyn-set-${Array.from(new Uint8Array(d).slice(0, 8), (b) => b.toString(16).padStart(2, '0')).join('')}`;
}

/** The destination the panel's choice asks for; null when the user dismissed the picker. */
async function destination(manifest: string, settings: string): Promise<Destination | null> {
  const pick = folderPicker();
  if (($('set-target') as HTMLSelectElement).value === 'folder' && pick) {
    try {
      return { dir: await pick({ id: 'facedyn-set', mode: 'readwrite' }), kind: 'folder' };
    } catch (e) {
      if (e instanceof DOMException && e.name === 'AbortError') return null;
      throw e;
    }
  }
  if (!navigator.storage?.getDirectory)
    throw new Error('this browser has neither a folder picker nor a private file system to stage the zip in');
  const root = await navigator.storage.getDirectory();
  return { dir: await root.getDirectoryHandle(await stagingName(manifest, settings), { create: true }), kind: 'zip' };
}

/** What the folder already holds of this set: the names present, or a message when it holds another
 * set (its manifest or encoding differ) or files of this set's names without a manifest. */
async function resumable(dest: Destination, rows: SetRow[], manifest: string, settings: string, ext: string) {
  const present = await names(dest.dir);
  if (present.has(MANIFEST_NAME)) {
    const same =
      (await readText(dest.dir, MANIFEST_NAME)) === manifest &&
      present.has(SETTINGS_NAME) &&
      (await readText(dest.dir, SETTINGS_NAME)) === settings;
    if (!same)
      return `the folder ${dest.dir.name} holds another set (its ${MANIFEST_NAME} or ${SETTINGS_NAME} differ: other stimuli, size, fps or audio): choose an empty folder`;
    return present;
  }
  const clash = rows.flatMap((r) => [videoName(r.file, ext), timingName(r.file)]).find((n) => present.has(n));
  if (clash) return `the folder ${dest.dir.name} holds ${clash} but no ${MANIFEST_NAME}: choose an empty folder`;
  return present;
}

/** Makes the playback show one row as its link plays (the worker says 'stimulus' once it holds it). */
async function showRow(app: App, s: Stimulus) {
  app.steps.set('stimulus', s);
  ($('cmd-scale') as HTMLInputElement).value = String(s.commandScale);
  ($('view-mode') as HTMLSelectElement).value = s.view.mode;
  viewer.setMode(s.view.mode);
  app.head.set({ available: app.head.get().available || !!s.head, on: !!s.head });
  app.defaultFace.set({ ...app.defaultFace.get(), on: !s.face });
  await loadCommands(s.commands, s.jaw, s.jawShift, s.commandScale);
}
/** Loads commands into the playback and waits until the worker holds them. */
function loadCommands(commands: Float64Array, jaw: Float64Array, jawShift: Float64Array | undefined, scale: number) {
  return new Promise<void>((resolve) => {
    const off = client.on('stimulus', () => {
      off();
      resolve();
    });
    send(loadStimulusMsg({ commands, jaw, jawShift, commandScale: scale }));
  });
}

/** What the page played before the set, to play it again after. */
function pageShown(app: App) {
  const r = app.steps.get('inversion');
  const before = {
    stimulus: app.steps.get('stimulus'),
    scale: ($('cmd-scale') as HTMLInputElement).value,
    mode: ($('view-mode') as HTMLSelectElement).value as 'face' | 'points',
    defaultFace: app.defaultFace.get(),
    head: app.head.get(),
  };
  return async () => {
    ($('cmd-scale') as HTMLInputElement).value = before.scale;
    ($('view-mode') as HTMLSelectElement).value = before.mode;
    viewer.setMode(before.mode);
    app.defaultFace.set(before.defaultFace);
    app.head.set(before.head);
    // (the transport follows the stimulus step)
    app.steps.set('stimulus', before.stimulus);
    const s = before.stimulus;
    if (s) await loadCommands(s.commands, s.jaw, s.jawShift, s.commandScale);
    else if (r?.jaw)
      await loadCommands(Float64Array.from(r.commands), r.jaw, r.jawShift ?? undefined, Number(before.scale));
  };
}

/** The staged files as one zip, streamed through fflate (stored, in the manifest's order). */
async function zipOf(dir: FileSystemDirectoryHandle, files: string[]): Promise<Blob> {
  const parts: Uint8Array[] = [];
  const zip = new Zip();
  const done = new Promise<Blob>((resolve, reject) => {
    zip.ondata = (err, chunk, final) => {
      if (err) return reject(err);
      parts.push(chunk);
      if (final) resolve(new Blob(parts as BlobPart[], { type: 'application/zip' }));
    };
  });
  for (const name of files) {
    const entry = new ZipPassThrough(name);
    zip.add(entry);
    entry.push(new Uint8Array(await (await (await dir.getFileHandle(name)).getFile()).arrayBuffer()), true);
  }
  zip.end();
  return done;
}

/** Renders the rows still to write into the destination; false when cancelled. */
async function renderRows(
  app: App,
  dest: Destination,
  todo: SetRow[],
  enc: Encoding,
  audio: AudioBuffer | null,
  total: number,
): Promise<boolean> {
  const progress = $('set-progress') as HTMLProgressElement;
  for (const [k, row] of todo.entries()) {
    await showRow(app, row.stimulus);
    const s = row.stimulus;
    const out = await renderVideo(app, enc, s.jaw.length, s.rateHz, audio, row.audioOffsetMs / 1000, (i, n) => {
      progress.value = (k + i / n) / todo.length;
      status.textContent = `stimulus set: ${row.file} (${total - todo.length + k + 1} of ${total}), frame ${i + 1} / ${n}`;
    });
    if (!out) return false;
    await write(dest.dir, timingName(row.file), out.timing);
    await write(dest.dir, videoName(row.file, enc.format), out.bytes);
    body.setWritten = String(k + 1);
  }
  return true;
}

async function exportSetFiles(app: App) {
  if (job.running || !app.engine.get()) return;
  const rows = await app.commands.setRows.call();
  if (typeof rows === 'string') return showError('stimulus set', rows);
  const audio = await chosenAudio();
  if (typeof audio === 'string') return showError('audio', audio);
  const enc = await chooseEncoding(!!audio);
  if (typeof enc === 'string') return showError('stimulus set', enc);
  for (const k of ['setFiles', 'setKept', 'setWritten', 'setDone', 'setCancelled']) delete body[k];
  const manifest = manifestCsv(rows, enc.format);
  const audioName = ($('audio') as HTMLInputElement).files?.[0]?.name ?? null;
  const settings = JSON.stringify({ size: enc.size, fps: enc.fps, video: enc.video, audio: audioName }) + '\n';
  const restore = pageShown(app);
  try {
    const dest = await destination(manifest, settings);
    if (!dest) return;
    const present = await resumable(dest, rows, manifest, settings, enc.format);
    if (typeof present === 'string') return showError('stimulus set', present);
    const todo = rowsToWrite(rows, present, enc.format);
    body.setKept = String(rows.length - todo.length);
    await write(dest.dir, MANIFEST_NAME, manifest);
    await write(dest.dir, SETTINGS_NAME, settings);
    const complete = await stimulusView(app, 'set-progress', 'set-cancel', async () => {
      try {
        return await renderRows(app, dest, todo, enc, audio, rows.length);
      } finally {
        await restore();
      }
    });
    const inFolder = rows.length - rowsToWrite(rows, await names(dest.dir), enc.format).length;
    if (!complete) {
      body.setCancelled = String(inFolder);
      status.textContent = `stimulus set cancelled: ${inFolder} of ${rows.length} stimuli written (Export set as videos again resumes it)`;
      return;
    }
    if (dest.kind === 'zip') {
      const files = [
        MANIFEST_NAME,
        SETTINGS_NAME,
        ...rows.flatMap((r) => [videoName(r.file, enc.format), timingName(r.file)]),
      ];
      download(`${baseName(app)}-set.zip`, await zipOf(dest.dir, files), 'application/zip');
      // the staging folder goes once the zip is handed over (the download holds its own copy)
      await (await navigator.storage.getDirectory()).removeEntry(dest.dir.name, { recursive: true });
    }
    body.setFiles = String(inFolder);
    body.setDone = dest.kind;
    status.textContent = `stimulus set: ${rows.length} videos (${enc.format.toUpperCase()}, ${enc.fps} fps, ${enc.size.join(' × ')}) and their timing CSVs ${dest.kind === 'zip' ? 'in the zip' : `in ${dest.dir.name}`}, ${rows.length - todo.length} of them kept from before`;
  } catch (e) {
    showError('stimulus set', e instanceof Error ? e.message : String(e));
  }
}

/** Wires *Export set as videos*, its Cancel and the destination's choice, and gives `npm run render` the
 * page's manifest reader (main.ts calls it once). */
export function createSetFilesPanel(app: App) {
  $('export-set-files').addEventListener('click', () => void exportSetFiles(app));
  $('set-cancel').addEventListener('click', () => (job.cancelled = true));
  // a browser without a folder picker writes one zip (the choice says so)
  if (!folderPicker()) {
    const target = $('set-target') as HTMLSelectElement;
    target.value = 'zip';
    target.disabled = true;
  }
  // for `npm run render`: the manifest read by the page's own checks (rows, or an error naming the line)
  (window as unknown as { facedynReadManifest: (t: string) => ManifestRow[] }).facedynReadManifest = parseManifest;
}
