// The working state kept in IndexedDB so that a reload or a crash loses nothing: the recording's bytes,
// the preparation options, correspondences, the talker's calibration, inversion options, and the commands solved so far (an
// interrupted inversion resumes from its last completed frame). One record, key "work".
import { CONTROLS_OF, type CalibrationResult, type MuscleSet } from '../worker/protocol';

export interface Work {
  version: 1;
  fileName: string;
  bytes: ArrayBuffer;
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
  /** frames × controls solved so far */
  commands: Float64Array | null;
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

// Two records: "work" (the file and settings, written when they change) and "progress" (the solved
// commands and the status, small, written after every chunk of solved frames).
export async function loadWork(): Promise<Work | null> {
  try {
    const w = (await tx('readonly', (s) => s.get('work'))) as Work | undefined;
    if (!w || w.version !== 1 || !(w.bytes instanceof ArrayBuffer)) return null;
    const p = (await tx('readonly', (s) => s.get('progress'))) as
      { fileName: string; commands: Float64Array | null; status: Work['status'] } | undefined;
    if (p && p.fileName === w.fileName) {
      w.commands = p.commands;
      w.status = p.status;
    }
    return w;
  } catch {
    return null;
  }
}

let lastBytes: ArrayBuffer | null = null;
let lastSettings = '';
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
      await writeWork(next);
      onSaved?.(next.commands ? next.commands.length / CONTROLS_OF[next.muscles ?? 'paper'] : 0);
    }
  })().finally(() => (inFlight = null));
  return inFlight;
}
async function writeWork(w: Work): Promise<void> {
  const { commands, status, ...rest } = w;
  const settings = JSON.stringify({ ...rest, bytes: undefined, savedAt: undefined });
  if (w.bytes !== lastBytes || settings !== lastSettings) {
    lastBytes = w.bytes;
    lastSettings = settings;
    await tx('readwrite', (s) => s.put({ ...w, commands: null, savedAt: Date.now() }, 'work'));
  }
  await tx('readwrite', (s) => s.put({ fileName: w.fileName, commands, status }, 'progress'));
}

export async function clearWork(): Promise<void> {
  await tx('readwrite', (s) => s.delete('work'));
  await tx('readwrite', (s) => s.delete('progress'));
}
