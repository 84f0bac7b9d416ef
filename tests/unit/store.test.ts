// The page's pipeline of results (web/src/state/store.ts) and the state facade over it
// (web/src/app/state.ts), without a browser: setting a step clears every later one and keeps the
// earlier ones, subscribers hear each change, a change in place clears nothing.
import { describe, expect, it } from 'vitest';
import { STEPS, createPipeline, signal } from '../../web/src/state/store';
import { S, store } from '../../web/src/app/state';

type V = {
  recording: string;
  preparation: string;
  correspondences: string;
  calibration: string;
  inversion: string;
  stimulus: string;
};

function filled() {
  const p = createPipeline<V>();
  for (const s of STEPS) p.set(s, `${s}-1`);
  return p;
}

describe('the pipeline', () => {
  it('clears every step after the one set, and only those', () => {
    for (const [i, step] of STEPS.entries()) {
      const p = filled();
      p.set(step, `${step}-2`);
      for (const [j, other] of STEPS.entries()) {
        const want = j < i ? `${other}-1` : j === i ? `${other}-2` : null;
        expect(p.get(other), `${other} after setting ${step}`).toBe(want);
      }
    }
  });

  it('clear(step) empties it and what follows', () => {
    const p = filled();
    p.clear('correspondences');
    expect(STEPS.map((s) => p.get(s))).toEqual(['recording-1', 'preparation-1', null, null, null, null]);
  });

  it('tells the subscribers, the later steps first, and unsubscribes', () => {
    const p = filled();
    const heard: string[] = [];
    const offs = STEPS.map((s) => p.subscribe(s, (v) => heard.push(`${s}=${v}`)));
    p.set('preparation', 'preparation-2');
    expect(heard).toEqual([
      'stimulus=null',
      'inversion=null',
      'calibration=null',
      'correspondences=null',
      'preparation=preparation-2',
    ]);
    heard.length = 0;
    // already empty steps are not announced again
    p.set('preparation', 'preparation-3');
    expect(heard).toEqual(['preparation=preparation-3']);
    offs.forEach((off) => off());
    heard.length = 0;
    p.set('recording', 'recording-2');
    expect(heard).toEqual([]);
  });

  it('a change in place is announced and clears nothing', () => {
    const p = filled();
    const s = p.signals.inversion;
    let n = 0;
    s.subscribe(() => n++);
    s.touch();
    expect(n).toBe(1);
    expect(p.get('stimulus')).toBe('stimulus-1');
  });

  it('a signal has its name and its value', () => {
    const s = signal('frames', 3);
    expect([s.name, s.get()]).toEqual(['frames', 3]);
    s.set(4);
    expect(s.get()).toBe(4);
  });
});

describe('the page state over the pipeline', () => {
  const rec = { name: 'a.trc', bytes: new ArrayBuffer(1), format: 'trc', summary: {} };
  const prep = {
    names: ['M01'],
    targets: new Float32Array(3),
    markers: 1,
    frames: 1,
    jaw: new Float64Array(1),
    report: null,
    demo: false,
  };
  const result = {
    commands: [0],
    rms: [1],
    report: null,
    jaw: null,
    done: true,
    options: { solver: 'gauss-newton' as const, constraint: 'bounds' as const, w_size: 0, w_change: 1e-7 },
    elapsedMs: 1,
  };

  it('a new recording leaves nothing of the one before', () => {
    S.rec = rec;
    S.prep = prep;
    store.set('correspondences', { tracked: [[0, 1]], heldOut: [] });
    S.result = result;
    expect([S.rec, S.prep, S.result].every((v) => v !== null)).toBe(true);
    S.rec = { ...rec, name: 'b.trc' };
    expect([S.prep, store.get('correspondences'), S.result, S.stimulus]).toEqual([null, null, null, null]);
    expect(S.rec?.name).toBe('b.trc');
  });

  it('new correspondences drop the inversion, not the preparation', () => {
    S.prep = prep;
    S.result = result;
    store.set('correspondences', { tracked: [[0, 2]], heldOut: [] });
    expect(S.prep).toBe(prep);
    expect(S.result).toBeNull();
  });

  it('a new inversion drops the stimulus made from the last one', () => {
    S.result = result;
    store.set('stimulus', {} as never);
    S.result = { ...result, commands: [1] };
    expect(S.stimulus).toBeNull();
  });
});
