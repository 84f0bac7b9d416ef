// The working state kept in IndexedDB so that a reload or a crash loses nothing: the recording's bytes,
// the preparation options, correspondences, the talker's calibration, inversion options, and the commands solved so far (an
// interrupted inversion resumes from its last completed frame). One record, key "work".
import { CONTROLS_OF, type CalibrationResult, type MuscleSet } from '../worker/protocol';

export interface Work {
  version: 1;
  fileName: string;
  /** the recording's file (saved before as its bytes: an ArrayBuffer, read back as a Blob) */
  bytes: Blob;
  format: string;
  prepareOptions: Record<string, unknown>;
  correspondences: { tracked: [number, number][]; heldOut: [number, number][] } | null;
  invertOptions: {
    solver: 'gauss-newton' | 'powell';
    constraint: 'bounds' | 'positive' | 'none';
    w_size: number;
    w_change: number;
  } | null;
  /** the talker's profile the commands were solved on (absent or null: the default face's physics) */
  calibration?: CalibrationResult | null;
  /** frames × controls solved so far (saved as they are when a save runs) */
  commands: ArrayLike<number> | null;
  /** the muscle set it was prepared and inverted on (absent: saved before the whole face, the paper's) */
  muscles?: MuscleSet;
  /** 'inverting' while a run is going (resume it), 'done' when finished or cancelled */
  status: 'prepared' | 'inverting' | 'done';
  savedAt: number;
}

const DB = 'facedyn';
const STORE = 'work';

let dbp: Promise<IDBDatabase> | null = null;
function open(): Promise<IDBDatabase> {
  dbp ??= openDb().catch((e) => {
    dbp = null;
    throw e;
  });
  return dbp;
}
function openDb(): Promise<IDBDatabase> {
  return new Promise((resolve, reject) => {
    const r = indexedDB.open(DB, 1);
    r.onupgradeneeded = () => r.result.createObjectStore(STORE);
    r.onsuccess = () => resolve(r.result);
    r.onerror = () => reject(r.error ?? new Error('IndexedDB unavailable'));
  });
}

async function tx<T>(mode: IDBTransactionMode, f: (s: IDBObjectStore) => IDBRequest<T>): Promise<T> {
  const db = await open();
  return await new Promise<T>((resolve, reject) => {
    const t = db.transaction(STORE, mode, { durability: 'relaxed' });
    const req = f(t.objectStore(STORE));
    t.oncomplete = () => resolve(req.result);
    t.onerror = () => reject(t.error ?? new Error('IndexedDB transaction failed'));
    t.onabort = () => reject(t.error ?? new Error('IndexedDB transaction aborted'));
  });
}

// Records: "work" (the file and settings, written when they change), "progress" (the status and how
// many commands are saved, written after every chunk of solved frames) and the commands themselves in
// blocks of BLOCK values, keys ["commands", 0], ["commands", 1], …: a save writes only the blocks that
// changed since the one before (the newest frames; a rewind's or a stitch's earlier ones), not the
// whole run (5.8 MB for a 10-minute take, copied and stored every 150 ms).
const BLOCK = 1 << 16;
const blockKey = (k: number) => ['commands', k];
const blocksFrom = (k: number) => IDBKeyRange.bound(blockKey(k), ['commands', Infinity]);

interface Progress {
  fileName: string;
  status: Work['status'];
  /** values saved in blocks (absent: `commands` held them whole, as saved before the blocks) */
  length?: number;
  commands?: Float64Array | null;
}

/** The work as saved, its commands read back whole. */
export type SavedWork = Omit<Work, 'commands'> & { commands: Float64Array | null };

export async function loadWork(): Promise<SavedWork | null> {
  try {
    const stored = (await tx('readonly', (s) => s.get('work'))) as
      (Omit<SavedWork, 'bytes'> & { bytes: Blob | ArrayBuffer }) | undefined;
    if (!stored || stored.version !== 1) return null;
    const bytes = stored.bytes instanceof ArrayBuffer ? new Blob([stored.bytes]) : stored.bytes;
    if (!(bytes instanceof Blob)) return null;
    const w: SavedWork = { ...stored, bytes };
    const p = (await tx('readonly', (s) => s.get('progress'))) as Progress | undefined;
    if (p && p.fileName === w.fileName) {
      w.commands = p.length === undefined ? (p.commands ?? null) : await loadBlocks(p.length);
      w.status = p.status;
    }
    return w;
  } catch {
    return null;
  }
}

/** The saved commands, `length` values from their blocks (null when a block is missing). */
async function loadBlocks(length: number): Promise<Float64Array | null> {
  const blocks = (await tx('readonly', (s) => s.getAll(blocksFrom(0)))) as Float64Array[];
  if (blocks.length !== Math.ceil(length / BLOCK)) return null;
  const out = new Float64Array(length);
  for (let k = 0; k * BLOCK < length; k++) {
    const b = blocks[k];
    if (!(b instanceof Float64Array) || b.length !== Math.min(BLOCK, length - k * BLOCK)) return null;
    out.set(b, k * BLOCK);
  }
  return out;
}

let lastBytes: Blob | null = null;
let lastSettings = '';
/** The commands as saved in the blocks (the first `savedLength` values), to find the blocks that changed. */
let saved: Float64Array | null = null;
let savedLength = -1;
let inFlight: Promise<void> | null = null;
let queued: Work | null = null;
/** Saves, coalescing: while a save runs, only the newest request waits; resolves with the frames saved. */
export function saveWork(w: Work, onSaved?: (frames: number) => void): Promise<void> {
  queued = w;
  if (inFlight) return inFlight;
  inFlight = (async () => {
    while (queued) {
      const next = queued;
      queued = null;
      // the frames written, not the run's length now: its commands grow in place while a save runs
      const length = await writeWork(next);
      onSaved?.(length / CONTROLS_OF[next.muscles ?? 'paper']);
    }
  })().finally(() => (inFlight = null));
  return inFlight;
}
/** Writes the work; resolves with the number of command values written. */
async function writeWork(w: Work): Promise<number> {
  const { commands, status, ...rest } = w;
  const settings = JSON.stringify({ ...rest, bytes: undefined, savedAt: undefined });
  if (w.bytes !== lastBytes || settings !== lastSettings) {
    lastBytes = w.bytes;
    lastSettings = settings;
    // another recording or other settings: every block is written again
    savedLength = -1;
    await tx('readwrite', (s) => s.put({ ...w, commands: null, savedAt: Date.now() }, 'work'));
  }
  const length = commands?.length ?? 0;
  // copied now: the run's commands grow in place while the save runs
  const blocks = changedBlocks(commands ?? [], length).map((k) => [k, blockOf(commands!, k)] as const);
  const before = savedLength;
  await tx('readwrite', (s) => {
    for (const [k, b] of blocks) s.put(b, blockKey(k));
    // blocks past the end (a shorter run than the one before, or another work's) go
    if (before < 0 || before > length) s.delete(blocksFrom(Math.ceil(length / BLOCK)));
    const p: Progress = { fileName: w.fileName, status, length };
    return s.put(p, 'progress');
  });
  remember(blocks, length);
  return length;
}

/** The values of block k, copied. */
function blockOf(values: ArrayLike<number>, k: number): Float64Array {
  const from = k * BLOCK;
  const out = new Float64Array(Math.min(values.length, from + BLOCK) - from);
  for (let i = 0; i < out.length; i++) out[i] = values[from + i];
  return out;
}

/** The blocks whose values differ from the saved ones (all of them when nothing is known saved). */
function changedBlocks(values: ArrayLike<number>, length: number): number[] {
  const out: number[] = [];
  for (let k = 0; k * BLOCK < length; k++) {
    const from = k * BLOCK;
    const to = Math.min(length, from + BLOCK);
    let same = savedLength >= 0 && Math.min(savedLength, from + BLOCK) === to;
    for (let i = from; same && i < to; i++) same = values[i] === saved![i];
    if (!same) out.push(k);
  }
  return out;
}

/** Keeps the saved values beside the store's. */
function remember(blocks: (readonly [number, Float64Array])[], length: number) {
  if (!saved || saved.length < length) {
    const grown = new Float64Array(Math.max(length, 2 * (saved?.length ?? 0)));
    if (saved && savedLength > 0) grown.set(saved.subarray(0, savedLength));
    saved = grown;
  }
  for (const [k, b] of blocks) saved.set(b, k * BLOCK);
  savedLength = length;
}

export async function clearWork(): Promise<void> {
  await tx('readwrite', (s) => s.delete('work'));
  await tx('readwrite', (s) => s.delete('progress'));
  await tx('readwrite', (s) => s.delete(blocksFrom(0)));
  savedLength = -1;
}
