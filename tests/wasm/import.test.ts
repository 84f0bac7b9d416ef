// Marker files through the wasm Engine (bytes in, reports out), preparation, the demo recording and a
// resumed inversion — the paths the web worker takes.
import { describe, expect, it } from 'vitest';
import { readFileSync } from 'node:fs';
import { loadCore } from './load';
import { dataFile } from './shared-data';

const Engine = loadCore();
/** These tests drive the paper's 7 controls (Experiment 1 is defined on them). */
const PAPER = Engine.configJsonFor('paper');
const jaw = readFileSync(dataFile('animface/JawMoCap.trc'));
const c3d = readFileSync(dataFile('optotrak-c3d/Optotrak.c3d'));
const HEAD = ['ForeHead_M', 'ForeHead_L', 'ForeHead_R', 'NoseTop'];

describe('import and prepare in wasm', () => {
  it('imports every format by content and reports the same numbers as the CLI', () => {
    const e = new Engine(PAPER);
    const s = JSON.parse(e.importFile(jaw, 'auto', 0));
    expect([s.format, s.markers, s.frames, s.rate_hz, s.units]).toEqual(['trc', 41, 1590, 60, 'mm']);
    const c = JSON.parse(e.importFile(c3d, 'auto', 0));
    expect([c.format, c.markers, c.frames, c.rate_hz]).toEqual(['c3d', 54, 29, 30]);
    expect(c.warnings.join(' ')).toMatch(/1149/);
    e.free();
  });

  it('bad bytes get an error naming where, and the previous recording stays', () => {
    const e = new Engine(PAPER);
    e.importFile(jaw, 'auto', 0);
    expect(() => e.importFile(new Uint8Array(0), 'auto', 0)).toThrow(/empty/);
    expect(() =>
      e.importFile(
        Uint8Array.from({ length: 900 }, (_, i) => (i * 7919) % 256),
        'csv',
        0,
      ),
    ).toThrow(/byte \d+/);
    expect(() => e.importFile(c3d.subarray(0, 700), 'c3d', 0)).toThrow(/C3D byte \d+/);
    expect(() => e.importFile(jaw, 'xls', 0)).toThrow(/format/);
    // the TRC imported first is still there to prepare
    const r = JSON.parse(e.prepare(JSON.stringify({ head: HEAD, frame_range: [0, 59] })));
    expect(r.frames).toBe(60);
    expect(() => e.prepare('{"amplitude": -2}')).toThrow(/amplitude/);
    expect(() => e.prepare('{"head": ["Nope", "A", "B"]}')).toThrow(/no marker named `Nope`/);
    expect(() => e.prepare('{"colour": 1}')).toThrow(/options/);
    e.free();
  });

  it('prepares JawMoCap, inverts 20 frames, and a resumed run continues from the frames given', () => {
    const e = new Engine(PAPER);
    e.importFile(jaw, 'auto', 0);
    const r = JSON.parse(
      e.prepare(
        JSON.stringify({
          head: HEAD,
          jaw: ['Chin', 'Chin_L1', 'Chin_R1'],
          frame_range: [0, 39],
          held_out: ['Mouth_DownR'],
        }),
      ),
    );
    expect(r.head_residual_mm_per_frame.length).toBe(40);
    expect(
      r.correspondences.filter((c: { role: string }) => c.role === 'held-out').map((c: { name: string }) => c.name),
    ).toEqual(['Mouth_DownR']);
    expect(e.targets().length).toBe(40 * 41 * 3);
    // read in blocks of frames (as the page reads them), the same numbers as f32; a part frame refused
    const f32 = new Float32Array(40 * 41 * 3);
    for (const [a, b] of [
      [0, 7],
      [7, 40],
    ])
      e.writeTargetsF32(a, f32.subarray(a * 123, b * 123));
    expect(f32).toEqual(Float32Array.from(e.targets()));
    expect(() => e.writeTargetsF32(39, new Float32Array(2 * 123))).toThrow(/not whole frames of the 40 loaded/);
    expect(() => e.writeTargetsF32(0, new Float32Array(100))).toThrow(/not whole frames/);
    expect(e.jawSeries().length).toBe(40);
    e.startInversion('{}');
    for (let k = 0; k < 20; k++) expect(e.invertNextFrame()).not.toBe('null');
    const done = e.inversionCommands();
    expect(done.length).toBe(140);
    // a new engine (as after a reload) resumes from those 20 frames
    const f = new Engine(PAPER);
    f.importFile(jaw, 'auto', 0);
    f.prepare(
      JSON.stringify({
        head: HEAD,
        jaw: ['Chin', 'Chin_L1', 'Chin_R1'],
        frame_range: [0, 39],
        held_out: ['Mouth_DownR'],
      }),
    );
    f.resumeInversion('{}', done);
    const next = JSON.parse(f.invertNextFrame());
    expect(next.frame).toBe(20); // 0-based: the 21st frame
    const rep = JSON.parse(f.inversionReportJson());
    expect(rep.frames).toBe(21);
    expect(rep.evaluation.held_out[0].marker).toBe('Mouth_DownR');
    expect(Number.isFinite(rep.evaluation.table3.median)).toBe(true);
    expect(() => f.resumeInversion('{}', new Float64Array(5))).toThrow(/frames × 7/);
    e.free();
    f.free();
  });

  it('loads the Experiment 1 demo recording', () => {
    const e = new Engine(PAPER);
    const d = JSON.parse(e.loadExperiment1());
    expect(d.frames).toBe(36);
    expect(d.tracked.length).toBe(11);
    expect(d.heldOut.length).toBe(8);
    expect(d.synthetic.length).toBe(36);
    e.free();
  });
});
