// The page's pipeline of results (web/src/state/store.ts) and its model over it (web/src/app/app.ts),
// without a browser: setting a step clears every later one and keeps the earlier ones, subscribers hear
// each change, a change in place clears nothing; a command has one handler; a restored piece is taken
// once; the correspondences are derived from the table, not stored.
import { describe, expect, it } from 'vitest';
import { STEPS, createPipeline, signal } from '../../web/src/state/store';
import { command, createApp, takeRestoring, NOTHING_TO_RESTORE } from '../../web/src/app/app';
import { applyCorrespondences, clearAfterRecording, dropInversion } from '../../web/src/app/actions';
import { pairs } from '../../web/src/app/derived';
import type { Msg } from '../../web/src/worker/protocol';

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

describe("the page's model", () => {
  const rec = { name: 'a.trc', bytes: new Blob(['a']), format: 'trc', summary: {} };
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
    const { steps } = createApp();
    steps.set('recording', rec);
    steps.set('preparation', prep);
    steps.set('correspondences', { tracked: [[0, 1]], heldOut: [] });
    steps.set('inversion', result);
    expect(['recording', 'preparation', 'inversion'].every((k) => steps.get(k as 'recording') !== null)).toBe(true);
    steps.set('recording', { ...rec, name: 'b.trc' });
    expect([steps.get('preparation'), steps.get('correspondences'), steps.get('inversion')]).toEqual([
      null,
      null,
      null,
    ]);
    expect(steps.get('recording')?.name).toBe('b.trc');
  });

  it('new correspondences drop the inversion, not the preparation', () => {
    const { steps } = createApp();
    steps.set('preparation', prep);
    steps.set('inversion', result);
    steps.set('correspondences', { tracked: [[0, 2]], heldOut: [] });
    expect(steps.get('preparation')).toBe(prep);
    expect(steps.get('inversion')).toBeNull();
  });

  it('a new inversion drops the stimulus made from the last one', () => {
    const { steps } = createApp();
    steps.set('inversion', result);
    steps.set('stimulus', {} as never);
    steps.set('inversion', { ...result, commands: [1] });
    expect(steps.get('stimulus')).toBeNull();
  });

  it('dropping the inversion stops a running one and clears its run; a new recording clears the table', () => {
    const app = createApp();
    const sent: Msg[] = [];
    app.steps.set('recording', rec);
    app.steps.set('preparation', prep);
    app.markers.set({ roles: ['tracked'], nodes: [5] });
    app.selected.set(0);
    app.steps.set('inversion', { ...result, done: false });
    app.run.set({ id: 3, inverting: true, resumedFrom: 0 });
    const runs: number[] = [];
    app.run.subscribe((r) => runs.push(r.id));
    dropInversion(app, (m) => sent.push(m));
    expect(sent.map((m) => m.type)).toEqual(['cancel']);
    expect([app.steps.get('inversion'), runs]).toEqual([null, [0]]);
    // not running: nothing to cancel
    dropInversion(app, (m) => sent.push(m));
    expect(sent.length).toBe(1);
    clearAfterRecording(app, (m) => sent.push(m));
    expect([app.steps.get('preparation'), app.markers.get(), app.selected.get(), app.mode.get()]).toEqual([
      null,
      { roles: [], nodes: [] },
      -1,
      'explore',
    ]);
    expect(app.steps.get('recording')).toBe(rec);
  });

  it("the correspondences are the table's tracked and held-out markers with a node", () => {
    const app = createApp();
    app.markers.set({ roles: ['tracked', 'held-out', 'head', 'tracked', 'unused'], nodes: [4, 7, 9, -1, 2] });
    expect(pairs(app)).toEqual({ tracked: [[0, 4]], heldOut: [[1, 7]] });
    // saved correspondences replace the roles (head markers stay head) once there is a preparation
    const sent: Msg[] = [];
    applyCorrespondences(app, (m) => sent.push(m), { tracked: [[4, 11]], heldOut: [] });
    expect(sent).toEqual([]);
    app.steps.set('preparation', prep);
    applyCorrespondences(app, (m) => sent.push(m), { tracked: [[4, 11]], heldOut: [[0, 3]] });
    expect(app.markers.get().roles).toEqual(['held-out', 'unused', 'head', 'unused', 'tracked']);
    expect(pairs(app)).toEqual({ tracked: [[4, 11]], heldOut: [[0, 3]] });
    expect(sent.map((m) => m.type)).toEqual(['setCorrespondences']);
  });

  it('a command has one handler, and says so when it has none', () => {
    const c = command<number, number>('double');
    expect(() => c.call(1)).toThrow(/double has no handler/);
    c.handle((x) => 2 * x);
    expect(c.call(21)).toBe(42);
    expect(() => c.handle((x) => x)).toThrow(/double has a handler already/);
  });

  it("a restored session's piece is taken once", () => {
    const app = createApp();
    const resume = new Float64Array([1, 2]);
    app.restoring.set({ ...NOTHING_TO_RESTORE, resume });
    expect(takeRestoring(app, 'resume')).toBe(resume);
    expect(takeRestoring(app, 'resume')).toBeNull();
  });
});
