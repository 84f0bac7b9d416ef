// The wasm Engine under Node: the browser build, driven through its JS API.
import { describe, expect, it } from 'vitest';
import { existsSync, readFileSync, statSync } from 'node:fs';
import { loadCore } from './load';
import { CONTROLS_OF } from '../../web/src/worker/protocol';
import { dataFile, nativeReference } from './shared-data';

const Engine = loadCore();
/** The paper's 16 muscles on 7 controls (the tests of the paper's controls); `{"version":1}` is the
 * whole face. */
const PAPER = Engine.configJsonFor('paper');

describe('Engine', () => {
  it('is a module within its budget: 1.25 MB after wasm-opt (the brief’s, what the page downloads)', () => {
    const bytes = statSync(new URL('../../web/src/core-pkg/facedyn_core_bg.wasm', import.meta.url)).size;
    expect(bytes).toBeLessThanOrEqual(1_250_000);
  });

  it('builds the default face (the whole face) and the paper’s, and reports their counts', () => {
    const e = new Engine('{"version":1}');
    const info = JSON.parse(e.infoJson());
    expect(info.nodes).toBe(3 * 468);
    expect(info.nodes_per_layer).toBe(468);
    expect(info.muscle_set).toBe('face');
    expect(info.controls).toBe(CONTROLS_OF.face);
    expect(info.control_names.slice(0, 7)).toEqual(['LLS', 'LAO+ZYG', 'DAO', 'DLI', 'MENT', 'OOS', 'OOI']);
    expect(info.control_names).toContain('OOCp');
    expect(e.triangleIndices().length).toBe(3 * info.triangles);
    // two eyeballs of 12 mm radius behind the eye openings, looking ahead
    const eyes = e.eyes();
    expect(eyes.length).toBe(14);
    expect(eyes[3]).toBeCloseTo(0.012, 6);
    expect(eyes[0]).toBeCloseTo(-eyes[7], 9);
    expect(eyes[6]).toBeGreaterThan(0.9);
    e.free();
    const p = new Engine(PAPER);
    const pi = JSON.parse(p.infoJson());
    expect([pi.muscle_set, pi.muscles, pi.controls]).toEqual(['paper', 16, CONTROLS_OF.paper]);
    expect(pi.control_names).toEqual(['LLS', 'LAO+ZYG', 'DAO', 'DLI', 'MENT', 'OOS', 'OOI']);
    expect(p.eyes().length).toBe(0);
    p.free();
    // the whole face with each side driven apart: every control split into _R and _L
    const b = new Engine(Engine.configJsonFor('face-bilateral'));
    const bi = JSON.parse(b.infoJson());
    expect([bi.muscle_set, bi.muscles, bi.controls]).toEqual(['face-bilateral', 52, CONTROLS_OF['face-bilateral']]);
    expect(bi.control_names.slice(0, 4)).toEqual(['LLS_R', 'LLS_L', 'LAO+ZYG_R', 'LAO+ZYG_L']);
    b.free();
    expect(() => Engine.configJsonFor('nose')).toThrow(/not a muscle set/);
  });

  it('gives the inversion defaults for a recording, which the page’s form takes', () => {
    const o = JSON.parse(Engine.recordingInversionOptionsJson());
    expect([o.solver, o.constraint]).toEqual(['gauss-newton', 'bounds']);
    // the effort and change terms a recording gets (README, "Regularisation"); the demo sets both to 0
    expect(o.w_size).toBeGreaterThan(0);
    expect(o.w_change).toBeGreaterThan(0);
    expect(Object.keys(o)).toContain('min_predicted_decrease');
  });

  it('moves the face under a command and comes back to rest', () => {
    const e = new Engine(PAPER);
    const rest = new Float32Array(468 * 3);
    e.writePositions(rest);
    const cmd = new Float64Array([0, 1, 0, 0, 0, 0, 0]);
    for (let k = 0; k < 30; k++) e.stepFrame(cmd, 0);
    const moved = new Float32Array(468 * 3);
    e.writePositions(moved);
    // lip corner 61 rises (y up) by millimetres under LAO+ZYG
    expect(moved[61 * 3 + 1] - rest[61 * 3 + 1]).toBeGreaterThan(0.001);
    expect(e.activations()[1]).toBeGreaterThan(0.9);
    e.reset();
    const back = new Float32Array(468 * 3);
    e.writePositions(back);
    expect(Array.from(back)).toEqual(Array.from(rest));
    e.free();
  });

  it('names the bad field of a config as a JS error', () => {
    expect(() => new Engine('{}')).toThrow(/missing field `version`/);
    expect(() => new Engine('{"version":1,"tissue":{"epidermis_n_per_m":-1}}')).toThrow(/tissue\.epidermis_n_per_m/);
    expect(() => new Engine('{"version":1,"tissue":{"node_mass_kg":0}}')).toThrow(/tissue\.node_mass_kg/);
    expect(() => new Engine('{"version":1,"tissue":{"node_mass_kg":null}}')).toThrow(/tissue\.node_mass_kg/);
    expect(() => new Engine(JSON.stringify({ version: 1, tissue: { volume_modulus_pa: NaN } }))).toThrow(
      /tissue\.volume_modulus_pa/,
    );
    expect(
      () =>
        new Engine(
          '{"version":1,"muscles":[{"name":"X","control":0,"kind":"linear","origin":4000,"insertion":40,"f_max_n":1}]}',
        ),
    ).toThrow(/muscles\[0\]\.origin.*4000/);
    expect(() => new Engine('not json')).toThrow(/invalid config/);
  });

  it('rejects bad per-frame input with an error and keeps its state', () => {
    const e = new Engine(PAPER);
    e.stepFrame(new Float64Array(7).fill(0.2), 0.05);
    const snap = e.snapshot();
    expect(() => e.stepFrame(new Float64Array([0, 0, NaN, 0, 0, 0, 0]), 0)).toThrow(/command 2 \(DAO\)/);
    expect(() => e.stepFrame(new Float64Array(3), 0)).toThrow(/expected 7/);
    expect(() => e.stepFrame(new Float64Array(7), 3)).toThrow(/jaw_angle/);
    // the 3-DOF jaw: a protrusion beyond the model's 8 mm, a jump faster than its speed limit, NaN
    expect(() => e.stepFramePose(new Float64Array(7), 0.05, 0.009, 0)).toThrow(
      /protrusion 9\.000 mm is outside \[-3\.0, 8\.0\] mm/,
    );
    expect(() => e.stepFramePose(new Float64Array(7), 0.05, 0.004, 0)).toThrow(
      /faster than the model's limit of 150 mm\/s/,
    );
    expect(() => e.stepFramePose(new Float64Array(7), 0.05, 0, NaN)).toThrow(/lateral shift/);
    expect(() => e.writePositions(new Float32Array(5))).toThrow(/expected a Float32Array of 1404/);
    expect(Array.from(e.snapshot())).toEqual(Array.from(snap));
    e.free();
  });

  it('snapshot and restore round-trip, and tampered snapshots are refused', () => {
    const e = new Engine(PAPER);
    for (let k = 0; k < 5; k++) e.stepFrame(new Float64Array([0.5, 0, 0, 0, 0.3, 0, 0]), 0.02 * k);
    const snap = e.snapshot();
    e.stepFrame(new Float64Array(7).fill(0.7), 0.1);
    const a = new Float64Array(1404);
    e.writePositionsF64(a);
    e.restore(snap);
    e.stepFrame(new Float64Array(7).fill(0.7), 0.1);
    const b = new Float64Array(1404);
    e.writePositionsF64(b);
    expect(Array.from(b)).toEqual(Array.from(a));
    expect(() => e.restore(new Uint8Array([1, 2, 3]))).toThrow(/bad magic/);
    const cut = snap.slice(0, snap.length - 8);
    expect(() => e.restore(cut)).toThrow(/bytes/);
    e.free();
  });

  it('is deterministic and agrees with the native build', () => {
    const run = () => {
      const e = new Engine('{"version":1}');
      e.simulateRandom(60, 5);
      const out = new Float64Array(1404);
      e.writePositionsF64(out);
      e.free();
      return out;
    };
    const a = run();
    const b = run();
    expect(Array.from(a)).toEqual(Array.from(b));
    // scripts/test.sh writes the native result of the same drive (facedyn simulate --frames 60 --seed 5)
    const ref = nativeReference('sim');
    expect(existsSync(ref), `${ref} (made by scripts/test.sh)`).toBe(true);
    const native = JSON.parse(readFileSync(ref, 'utf8')) as { epidermis: number[][] };
    let maxDiff = 0;
    let identical = true;
    native.epidermis.forEach((p, v) => {
      for (let c = 0; c < 3; c++) {
        const d = Math.abs(p[c] - a[3 * v + c]);
        if (d !== 0) identical = false;
        maxDiff = Math.max(maxDiff, d);
      }
    });
    console.log(
      `native vs wasm after 60 random frames: max |Δ| = ${maxDiff.toExponential(3)} m (${identical ? 'bit-identical' : 'not bit-identical'})`,
    );
    // bit for bit: both builds take exp, ln, sin, cos … from the same pure-Rust libm (Cargo.toml). With
    // the platform's libm the two differed by 1.8e-16 m here, and the face is chaotic (a 1-ulp difference
    // grows to 0.01 mm within 10 frames), so a link made by the CLI would not have replayed exactly
    expect(identical, `max |Δ| ${maxDiff}`).toBe(true);
  });

  it('inverts Experiment 1 to the native commands, bit for bit', () => {
    // the whole inversion (Gauss-Newton, its Jacobian and line of steps) on top of the forward: a
    // different last bit anywhere sends the chaotic face elsewhere within frames (with the platform's
    // libm: 4.83 against 4.89 evaluations per frame and a different RMS median)
    const ref = nativeReference('exp1');
    expect(existsSync(ref), `${ref} (made by scripts/test.sh)`).toBe(true);
    const native = JSON.parse(readFileSync(ref, 'utf8')) as { commands: number[][]; evals_per_frame: number };
    const wasm = JSON.parse(Engine.experiment1Json('gauss-newton', 'bounds')) as {
      commands: number[][];
      evals_per_frame: number;
    };
    expect(wasm.commands.length).toBe(native.commands.length);
    expect(wasm.commands.length).toBeGreaterThan(30);
    const first = wasm.commands.findIndex((c, k) => c.some((v, i) => v !== native.commands[k][i]));
    expect(first, `first frame whose commands differ: ${first}`).toBe(-1);
    expect(wasm.evals_per_frame).toBe(native.evals_per_frame);
  });

  it('sets up and inverts a real take to the CLI’s figures, bit for bit', () => {
    // the page's path (import, the name-free setup, registration, targets, jaw, Gauss-Newton with the
    // recordings' weights) against `facedyn invert` on the same 180 frames (scripts/test.sh)
    const ref = nativeReference('nose');
    expect(existsSync(ref), `${ref} (made by scripts/test.sh)`).toBe(true);
    type Fit = { marker: string; rms_mm: number; rho: number | null };
    const native = JSON.parse(readFileSync(ref, 'utf8')) as {
      frames: number;
      evals_per_frame: number;
      evaluation: { tracked: Fit[]; held_out: Fit[]; table3: { median: number } };
    };
    const e = new Engine(Engine.defaultConfigJson());
    e.importFile(readFileSync(dataFile('animface/NoseMoCap.trc')), 'auto', 0);
    e.prepare(JSON.stringify({ held_out: ['Mouth_UpR1', 'Mouth_DownR', 'Chin_R2'], frame_range: [0, 179] }));
    e.startInversion(Engine.recordingInversionOptionsJson());
    while (e.invertNextFrame() !== 'null');
    const w = JSON.parse(e.inversionReportJson()) as {
      frames: number;
      evals: number;
      evaluation: { tracked: Fit[]; held_out: Fit[]; table3: { median: number } };
    };
    e.free();
    expect(w.frames).toBe(180);
    expect(native.frames).toBe(180);
    expect(w.evaluation.tracked.map((f) => f.marker)).toEqual(native.evaluation.tracked.map((f) => f.marker));
    expect(w.evaluation.tracked.length).toBeGreaterThan(10);
    expect(w.evaluation.tracked.map((f) => [f.rms_mm, f.rho])).toEqual(
      native.evaluation.tracked.map((f) => [f.rms_mm, f.rho]),
    );
    expect(w.evaluation.held_out.map((f) => [f.rms_mm, f.rho])).toEqual(
      native.evaluation.held_out.map((f) => [f.rms_mm, f.rho]),
    );
    expect(w.evaluation.table3.median).toBe(native.evaluation.table3.median);
    expect(w.evals / w.frames).toBe(native.evals_per_frame);
  });
});
