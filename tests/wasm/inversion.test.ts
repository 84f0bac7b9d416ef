// The inversion through the wasm Engine: a synthetic recording made by the model itself is inverted one
// frame per call, as the worker will do, and bad input gets clear errors.
import { describe, expect, it } from 'vitest';
import { loadCore } from './load';

const Engine = loadCore();
/** These tests drive the paper's 7 controls (Experiment 1 is defined on them). */
const PAPER = Engine.configJsonFor('paper');
const TRACKED = [0, 37, 40, 61, 57, 17, 84, 181, 205, 199, 208];
const HELD = [267, 270, 291, 287];

function synthetic(frames: number) {
  const e = new Engine(PAPER);
  const nodes = [...TRACKED, ...HELD];
  const data = new Float64Array(frames * nodes.length * 3);
  const pos = new Float64Array(468 * 3);
  for (let k = 0; k < frames; k++) {
    const w = 0.5 * (1 - Math.cos((2 * Math.PI * k) / 24));
    e.stepFrame(new Float64Array([w, 0.6 * w, 0, 0.3 * w, 0, w, 0.4 * w]), 0);
    e.writePositionsF64(pos);
    nodes.forEach((n, m) => data.set(pos.subarray(3 * n, 3 * n + 3), (k * nodes.length + m) * 3));
  }
  e.free();
  return { data, names: nodes.map((n) => `M${n}`) };
}

describe('inversion in wasm', () => {
  it('inverts a synthetic recording frame by frame and reports the metrics', () => {
    const frames = 30;
    const { data, names } = synthetic(frames);
    const e = new Engine(PAPER);
    expect(e.loadTrajectory(data, JSON.stringify(names), 60)).toBe(frames);
    e.setCorrespondences(
      JSON.stringify({ tracked: TRACKED.map((n, m) => [m, n]), heldOut: HELD.map((n, m) => [TRACKED.length + m, n]) }),
    );
    // made by the model itself: the paper's unregularised cost (the default w_size and w_change are for recordings)
    e.startInversion('{"solver":"gauss-newton","constraint":"bounds","w_size":0,"w_change":0}');
    let done = 0;
    for (;;) {
      const r = JSON.parse(e.invertNextFrame());
      if (r === null) break;
      expect(r.frame).toBe(done); // 0-based
      expect(['converged', 'target-reached', 'small-step', 'max-evaluations', 'damping-limit']).toContain(
        r.termination,
      );
      done++;
      expect(Number.isFinite(r.rms_mm)).toBe(true);
    }
    expect(done).toBe(frames);
    const rep = JSON.parse(e.inversionReportJson());
    expect(rep.frames).toBe(frames);
    expect(rep.stopped).toBeNull();
    // The forward model is chaotic once a command nears full (its explicit force-velocity term cycles;
    // README, "The same cycle makes the forward model chaotic"): summing the forces in another order
    // (1 ulp) gave, over eight splits of the force pass natively (2026-12-16), RMS medians of either
    // 0.035-0.09 mm (mean rho 0.96-0.98, lowest 0.89-0.96) or 0.26-0.40 mm (mean rho 0.87-0.94,
    // lowest 0.71-0.86). The bounds are that spread, not one lucky draw of it (0.073 mm and 0.965 before
    // the split). A broken inversion is still caught: holding the commands at rest gives the take's
    // movement, 1.6 mm.
    expect(rep.evaluation.table3.median).toBeLessThan(0.5);
    const rhos = [...rep.evaluation.tracked, ...rep.evaluation.held_out].map((t: { rho: number }) => t.rho);
    console.log(
      JSON.stringify(
        [...rep.evaluation.tracked, ...rep.evaluation.held_out].map((t: { marker: string; rho: number }) => [
          t.marker,
          +t.rho.toFixed(3),
        ]),
      ),
      JSON.stringify(rep.evaluation.table3),
    );
    expect(rhos.reduce((a: number, b: number) => a + b, 0) / rhos.length).toBeGreaterThan(0.85);
    // measured 2026-12-16 (model 0.3.0): mean 0.884, lowest 0.756, RMS median 0.268 mm
    expect(Math.min(...rhos)).toBeGreaterThan(0.65);
    expect(e.inversionCommands().length).toBe(7 * frames);
    e.free();
  });

  it('refuses bad trajectories and correspondences with clear messages', () => {
    const e = new Engine(PAPER);
    expect(() => e.loadTrajectory(new Float64Array(7), '["a","b"]', 60)).toThrow(/not frames × 2 markers × 3/);
    expect(() => e.loadTrajectory(new Float64Array(6), '["a","b"]', 100)).toThrow(/model runs at 60 Hz/);
    expect(() => e.loadTrajectory(new Float64Array(6), 'not json', 60)).toThrow(/names/);
    e.loadTrajectory(new Float64Array(6), '["a","b"]', 60);
    expect(() => e.setCorrespondences('{"tracked":[[5,0]]}')).toThrow(/marker 5 does not exist/);
    expect(() => e.setCorrespondences('{"tracked":[[0,9999]]}')).toThrow(/node 9999/);
    expect(() => e.setCorrespondences('{"tracked":[]}')).toThrow(/at least one/);
    expect(() => e.invertNextFrame()).toThrow(/start an inversion first/);
    expect(() => e.startInversion('{}')).toThrow(/correspondences/);
    e.setCorrespondences('{"tracked":[[0,61]]}');
    expect(() => e.startInversion('{"solver":"newton"}')).toThrow(/options\.solver/);
    expect(() => e.startInversion('{"solvr":"powell"}')).toThrow(/unknown field `solvr`/);
    expect(() => e.startInversion('{"w_size":-1}')).toThrow(/options\.w_size/);
    expect(() => e.startInversion('{"w_change":2}')).toThrow(/options\.w_change.*between 0 and 1 m²/);
    expect(() => e.startInversion('{"lower":2,"upper":1}')).toThrow(/options\.lower/);
    e.free();
  });

  it("runs the paper's Experiment 1 in wasm", () => {
    const r = JSON.parse(Engine.experiment1Json('gauss-newton', 'bounds'));
    expect(r.frames).toBe(36);
    expect(r.table2.mean_tracked).toBeGreaterThan(0.95);
    expect(r.table2.mean_held_out).toBeGreaterThan(0.95);
    expect(r.table3.median).toBeLessThan(0.1);
  });
});
