// A talker's face rebuilt from its landmarks (what a stimulus link carries): `Engine.newAdapted` gives
// the face the preparation adapted, bit for bit, and refuses landmarks that do not make a face.
import { readFileSync } from 'node:fs';
import { describe, expect, it } from 'vitest';
import { loadCore } from './load';
import { dataFile } from './shared-data';

const Engine = loadCore();
const jaw = readFileSync(dataFile('animface/JawMoCap.trc'));

describe("a talker's face from its landmarks", () => {
  it('is the adapted face of the preparation, bit for bit, with the default face beside it', () => {
    const a = new Engine(Engine.configJsonFor('face'));
    a.importFile(jaw, 'auto', 0);
    const report = JSON.parse(a.prepare(JSON.stringify({ frame_range: [0, 59], adapt: true })));
    const face = report.adapt.config as { landmarks: [number, number[]][]; smoothing_m: number };
    expect(face.landmarks.length).toBeGreaterThanOrEqual(4);
    // the face as it travels: JSON in the link's header, then numbers into the engine
    const back = JSON.parse(JSON.stringify(face)) as typeof face;
    const b = Engine.newAdapted(
      Engine.configJsonFor('face'),
      Uint32Array.from(back.landmarks.map((l) => l[0])),
      Float64Array.from(back.landmarks.flatMap((l) => l[1])),
      back.smoothing_m,
    );
    expect(b.isAdapted()).toBe(true);
    const n = a.vertexCount() * 3;
    const [pa, pb] = [new Float64Array(n), new Float64Array(n)];
    a.reset();
    const nc = JSON.parse(a.infoJson()).controls;
    for (let f = 0; f < 20; f++) {
      const u = new Float64Array(nc).map((_, k) => 0.5 + 0.5 * Math.sin(0.3 * f + k));
      a.stepFrame(u, 0.002 * f);
      b.stepFrame(u, 0.002 * f);
    }
    a.writePositionsF64(pa);
    b.writePositionsF64(pb);
    expect(pa.every((v, i) => Object.is(v, pb[i]))).toBe(true);
    // the default face beside it: the same commands elsewhere
    b.setShowGenericFace(true);
    const g = new Float64Array(n);
    b.writePositionsF64(g);
    let d = 0;
    for (let i = 0; i < n; i++) d = Math.max(d, Math.abs(g[i] - pb[i]));
    expect(d).toBeGreaterThan(1e-3);
    a.free();
    b.free();
  });

  it('refuses landmarks that do not make a face, by what is wrong', () => {
    const cfg = Engine.configJsonFor('paper');
    expect(() => Engine.newAdapted(cfg, Uint32Array.of(0, 1, 2, 3), new Float64Array(11), 0)).toThrow(
      /11 values for 4 landmark nodes/,
    );
    expect(() => Engine.newAdapted(cfg, Uint32Array.of(0, 1, 2, 9999), new Float64Array(12), 0)).toThrow(
      /adapt.landmarks\[3\].*9999/,
    );
    expect(() => Engine.newAdapted(cfg, Uint32Array.of(0, 1, 2), new Float64Array(9), 0)).toThrow(/at least 4/);
    expect(() =>
      Engine.newAdapted(cfg, Uint32Array.of(0, 1, 2, 3), Float64Array.of(0, 0, 0, 0, 0, 0, 0, 0, 0, NaN, 0, 0), 0),
    ).toThrow(/adapt/);
  });
});
