// A stimulus set: every combination of its levels (command scales × views × faces × head motions × audio
// offsets) as a row — a stimulus and its link (made by the core: `encode`) —, the manifest CSV an experiment script or the jsPsych
// plugin reads, and the files of a set exported as videos (`stimulus-001.mp4` and
// `stimulus-001-timing.csv` per row, `manifest.csv` naming them in its `video` column). Pure: the page
// (`ui/set-files.ts`) and `npm run render` (`scripts/render.mjs`) both write what this names.
import type { Stimulus } from './link';
import type { Face } from '../worker/protocol';

/** The set's levels as the user typed them, comma-separated. */
export interface SetLevels {
  scales: string;
  views: string;
  offsets: string;
  /** `shown` (as the stimulus is now), `talker`, `default` */
  faces: string;
  /** `shown`, `on` (the recording's head motion re-applied), `off` */
  heads: string;
}
/** What the levels `talker` and head motion `on` stand for; null where there is none. */
export interface SetChoices {
  talker: Face | null;
  head: Float64Array | null;
}
/** Makes a stimulus's link: its hash (`s=1.…`) and the stimulus quantised as the link holds it. */
export type LinkMaker = (s: Stimulus) => Promise<{ hash: string; stimulus: Stimulus }>;
/** One stimulus of a set. */
export interface SetRow {
  /** the row's file stem, `stimulus-001` … */
  file: string;
  /** as its link holds it (quantised) */
  stimulus: Stimulus;
  link: string;
  audioOffsetMs: number;
}

export const MANIFEST_COLUMNS = [
  'file',
  'link',
  'command_scale',
  'view',
  'audio_offset_ms',
  'duration_s',
  'frames',
  'face',
  'head_motion',
];

const list = (t: string) =>
  t
    .split(',')
    .map((x) => x.trim())
    .filter(Boolean);

/** Refuses a level list with a value outside `ok`, naming it. */
function levels(what: string, text: string, ok: (v: string) => boolean, expected: string): string[] {
  const v = list(text);
  const bad = v.find((x) => !ok(x));
  if (v.length === 0 || bad !== undefined) throw new Error(`${what}: ${bad ?? 'none'} is not ${expected}`);
  return v;
}

/** Every combination of the set's levels, in the manifest's order, each with its link (`encode`); bad
 * levels are refused by name. */
export async function setRows(
  base: Stimulus,
  text: SetLevels,
  origin: string,
  more: SetChoices,
  encode: LinkMaker,
): Promise<SetRow[]> {
  const number = (lo: number, hi: number) => (x: string) => Number.isFinite(Number(x)) && +x >= lo && +x <= hi;
  const scales = levels('command scales', text.scales, number(0, 3), 'a number between 0 and 3').map(Number);
  const views = levels('views', text.views, (v) => v === 'face' || v === 'points', 'face or points');
  const offsets = levels(
    'audio offsets',
    text.offsets,
    number(-10000, 10000),
    'a number of milliseconds (|x| ≤ 10000)',
  ).map(Number);
  const faces = levels(
    'faces',
    text.faces,
    (v) => ['shown', 'talker', 'default'].includes(v),
    'shown, talker or default',
  );
  if (faces.includes('talker') && !more.talker)
    throw new Error(
      "faces: there is no talker's face (prepare with “adapt the face to the talker”, or open a link made on one)",
    );
  const heads = levels('head motion', text.heads, (v) => ['shown', 'on', 'off'].includes(v), 'shown, on or off');
  if (heads.includes('on') && !more.head)
    throw new Error("head motion: the recording's head motion was not kept (no head markers)");
  const { face: shownFace, head: shownHead, ...plain } = base;
  const withFace = (f: string) =>
    f === 'shown' ? (shownFace ? { face: shownFace } : {}) : f === 'talker' ? { face: more.talker! } : {};
  const withHead = (h: string) =>
    h === 'shown' ? (shownHead ? { head: shownHead } : {}) : h === 'on' ? { head: more.head! } : {};
  const rows: SetRow[] = [];
  for (const scale of scales)
    for (const view of views as ('face' | 'points')[])
      for (const face of faces)
        for (const head of heads)
          for (const off of offsets) {
            const { hash, stimulus } = await encode({
              ...plain,
              ...withFace(face),
              ...withHead(head),
              commandScale: scale,
              view: { ...base.view, mode: view },
            });
            const file = `stimulus-${String(rows.length + 1).padStart(3, '0')}`;
            rows.push({ file, stimulus, link: `${origin}#${hash}`, audioOffsetMs: off });
          }
  return rows;
}

/** A row's video file name (`ext`: the container the set was encoded in). */
export const videoName = (file: string, ext: string) => `${file}.${ext}`;
/** A row's timing CSV (one line per output frame: frame, time_s, data_frame). */
export const timingName = (file: string) => `${file}-timing.csv`;
/** The manifest's name in a set exported as files. */
export const MANIFEST_NAME = 'manifest.csv';

/** The manifest: one row per stimulus; with `videoExt`, a last column `video` naming each row's file. */
export function manifestCsv(rows: SetRow[], videoExt?: string): string {
  const head = [...MANIFEST_COLUMNS, ...(videoExt ? ['video'] : [])].join(',');
  const lines = rows.map((r) => {
    const s = r.stimulus;
    const cells = [
      r.file,
      r.link,
      s.commandScale,
      s.view.mode,
      r.audioOffsetMs,
      (s.jaw.length / s.rateHz).toFixed(4),
      s.jaw.length,
      s.face ? 'talker' : 'default',
      s.head ? 'on' : 'off',
    ];
    return [...cells, ...(videoExt ? [videoName(r.file, videoExt)] : [])].join(',');
  });
  return [head, ...lines].join('\n') + '\n';
}

/** A manifest row as `npm run render` reads it back. */
export interface ManifestRow {
  file: string;
  link: string;
  audioOffsetMs: number;
  frames: number;
  video: string | null;
}

/** Reads a manifest CSV (this module's columns, any order, more allowed); a message naming the line
 * and the column when it cannot be read. */
export function parseManifest(text: string): ManifestRow[] {
  const lines = text.split(/\r?\n/).filter((l) => l.trim() !== '');
  if (lines.length < 2) throw new Error('the manifest has no rows (a header line and one line per stimulus)');
  const head = lines[0].split(',').map((h) => h.trim());
  const col = (name: string) => {
    const i = head.indexOf(name);
    if (i < 0) throw new Error(`the manifest has no column ${name} (line 1: ${lines[0].slice(0, 80)})`);
    return i;
  };
  const [file, link, off, frames] = ['file', 'link', 'audio_offset_ms', 'frames'].map(col);
  const video = head.indexOf('video');
  const seen = new Set<string>();
  return lines.slice(1).map((line, k) => {
    const c = line.split(',');
    const at = `line ${k + 2}`;
    if (c.length !== head.length) throw new Error(`${at}: ${c.length} columns, the header has ${head.length}`);
    if (!/^[A-Za-z0-9_-]{1,80}$/.test(c[file]))
      throw new Error(`${at}: the file name ${c[file].slice(0, 40)} is not letters, digits, _ and -`);
    if (seen.has(c[file])) throw new Error(`${at}: the file name ${c[file]} is used twice`);
    seen.add(c[file]);
    if (!c[link].includes('#s=')) throw new Error(`${at}: ${c[link].slice(0, 40)}… is not a stimulus link`);
    const o = Number(c[off]);
    if (!(Number.isFinite(o) && Math.abs(o) <= 10000))
      throw new Error(`${at}: audio_offset_ms ${c[off]} is not a number of milliseconds (|x| ≤ 10000)`);
    const n = Number(c[frames]);
    if (!(Number.isInteger(n) && n > 0)) throw new Error(`${at}: frames ${c[frames]} is not a positive integer`);
    return { file: c[file], link: c[link], audioOffsetMs: o, frames: n, video: video >= 0 ? c[video] : null };
  });
}

/** The rows of a set still to write, given the files the destination already holds: a row is kept when
 * both its video and its timing CSV are there (each file is committed whole when written). */
export function rowsToWrite<R extends { file: string }>(rows: R[], present: Set<string>, videoExt: string): R[] {
  return rows.filter((r) => !(present.has(videoName(r.file, videoExt)) && present.has(timingName(r.file))));
}
