// The work saved in IndexedDB (fake-indexeddb's, in memory): the commands in blocks, a save writing only
// the blocks that changed (the newest frames, a rewind's earlier ones), a shorter run dropping the
// blocks past its end; work saved before the blocks (the recording's bytes and the commands whole)
// read back.
import 'fake-indexeddb/auto';
import { describe, expect, it, vi } from 'vitest';
import { clearWork, loadWork, saveWork, type Work } from '../../web/src/app/saved-work';
import { CONTROLS_OF } from '../../web/src/worker/protocol';

const BLOCK = 1 << 16;

function work(commands: Float64Array, bytes: Blob, status: Work['status'] = 'inverting'): Work {
  return {
    version: 1,
    fileName: 'long.trc',
    bytes,
    format: 'trc',
    prepareOptions: {},
    correspondences: null,
    invertOptions: null,
    commands,
    muscles: 'face',
    status,
    savedAt: 0,
  };
}

/** The keys written by the saves `f` makes. */
async function keysWritten(f: () => Promise<void>): Promise<string[]> {
  const put = vi.spyOn(IDBObjectStore.prototype, 'put');
  try {
    await f();
    return put.mock.calls.map((c) => JSON.stringify(c[1]));
  } finally {
    put.mockRestore();
  }
}

describe('saved work', () => {
  it('saves the commands in blocks, each save only the blocks that changed', async () => {
    const bytes = new Blob(['frames']);
    const run = Float64Array.from({ length: 2 * BLOCK + 100 }, (_, i) => i / 7);
    expect(await keysWritten(() => saveWork(work(run, bytes)))).toEqual([
      '"work"',
      '["commands",0]',
      '["commands",1]',
      '["commands",2]',
      '"progress"',
    ]);
    // more frames solved: the last block alone
    const more = Float64Array.from({ length: 2 * BLOCK + 300 }, (_, i) => i / 7);
    expect(await keysWritten(() => saveWork(work(more, bytes)))).toEqual(['["commands",2]', '"progress"']);
    // a rewind changed a frame of the first block
    more[10] = -1;
    expect(await keysWritten(() => saveWork(work(more, bytes)))).toEqual(['["commands",0]', '"progress"']);
    let w = await loadWork();
    expect(w?.commands).toEqual(more);
    expect(w?.status).toBe('inverting');
    expect(await w?.bytes.text()).toBe('frames');
    // a shorter run: the blocks past its end go
    const short = more.slice(0, 1000);
    await saveWork(work(short, bytes, 'done'));
    w = await loadWork();
    expect(w?.commands).toEqual(short);
    expect(w?.status).toBe('done');
    // another recording: every block written again
    expect(await keysWritten(() => saveWork(work(short, new Blob(['other']))))).toEqual([
      '"work"',
      '["commands",0]',
      '"progress"',
    ]);
    await clearWork();
    expect(await loadWork()).toBeNull();
  });

  it('reports the frames written, not those solved while the save ran', async () => {
    await clearWork();
    const controls = CONTROLS_OF.face;
    const run: number[] = Array.from({ length: 10 * controls }, (_, i) => i);
    // the run grows in place while the save's last transaction is open (five frames solved meanwhile)
    const put = IDBObjectStore.prototype.put;
    const spy = vi.spyOn(IDBObjectStore.prototype, 'put').mockImplementation(function (
      this: IDBObjectStore,
      value: unknown,
      key?: IDBValidKey,
    ) {
      if (key === 'progress') for (let i = 0; i < 5 * controls; i++) run.push(i);
      return put.call(this, value, key);
    });
    let reported = -1;
    try {
      await saveWork(work(run as unknown as Float64Array, new Blob(['grows'])), (n) => (reported = n));
    } finally {
      spy.mockRestore();
    }
    const w = await loadWork();
    expect(run.length).toBe(15 * controls);
    expect(reported).toBe(10);
    expect(w?.commands?.length).toBe(10 * controls);
  });

  it('reads work saved before the blocks: the bytes as an ArrayBuffer, the commands whole', async () => {
    const db = await new Promise<IDBDatabase>((resolve) => {
      const r = indexedDB.open('facedyn', 1);
      r.onsuccess = () => resolve(r.result);
    });
    const commands = Float64Array.from([1, 2, 3, 4]);
    await new Promise((resolve) => {
      const t = db.transaction('work', 'readwrite');
      const old = { ...work(commands, new Blob()), bytes: new TextEncoder().encode('old file').buffer, commands: null };
      t.objectStore('work').put(old, 'work');
      t.objectStore('work').put({ fileName: 'long.trc', commands, status: 'done' }, 'progress');
      t.oncomplete = resolve;
    });
    const w = await loadWork();
    expect(await w?.bytes.text()).toBe('old file');
    expect(w?.commands).toEqual(commands);
    expect(w?.status).toBe('done');
  });
});
