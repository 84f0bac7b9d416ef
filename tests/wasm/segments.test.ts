// A parallel inversion through the wasm Engine, as the core worker and a segment worker run it: the
// first engine solves the first segment, a second one (the same file, options) solves the next from
// its warm-up, and the part crosses as JSON + two arrays; a part that does not fit is refused and
// leaves the first engine's frames as they were.
import { readFileSync } from 'node:fs';
import { describe, expect, it } from 'vitest';
import { loadCore } from './load';
import { dataFile } from './shared-data';

const Engine = loadCore();
const jaw = readFileSync(dataFile('animface/JawMoCap.trc'));
const PREP = JSON.stringify({ frame_range: [0, 239], held_out: ['Mouth_UpR1'] });

function prepared() {
  const e = new Engine('{"version":1}');
  e.importFile(jaw, 'auto', 0);
  e.prepare(PREP);
  return e;
}

describe('a parallel inversion in wasm', () => {
  it('solves two segments in two engines and stitches them', () => {
    const a = prepared();
    const plan = JSON.parse(a.segmentPlanJson(2, 60));
    expect(plan).toEqual([
      [0, 0, 120],
      [60, 120, 240],
    ]);
    a.startInversion('{}');
    for (let k = 0; k < 120; k++) expect(a.invertNextFrame()).not.toBe('null');

    const b = prepared();
    b.startSegment('{}', 60, 120, 240, 0);
    const frames: number[] = [];
    for (;;) {
      const r = b.segmentStep();
      if (r === 'null') break;
      frames.push(JSON.parse(r).frame);
    }
    // the warm-up's 60 frames, then the kept ones, numbered in the recording
    expect(frames[0]).toBe(60);
    expect(frames.at(-1)).toBe(239);
    const json = b.finishSegment(false);
    const commands = new Float64Array(b.segmentPartCommands());
    const trail = new Float64Array(b.segmentPartTrail());
    expect(commands.length).toBe(120 * 20);
    expect(JSON.parse(json).frames.length).toBe(120);

    // a worker that has only the segment's frames (as the browser's segment workers do): the model
    // from the config, the targets and jaw angles of frames 60 … 239, numbered from there
    const src = JSON.parse(a.segmentSourceJson());
    const c = new Engine(JSON.stringify(src.config));
    c.loadTrajectory(new Float64Array(a.targetsRange(60, 240)), JSON.stringify(src.names), src.rate_hz);
    // the jaw's whole pose: its angle and (the 3-DOF jaw of three chin markers) its translation
    const shift = new Float64Array(a.jawShiftSeries());
    expect(shift.length).toBe(2 * a.jawSeries().length);
    c.setJawPoses(new Float64Array(a.jawSeries()).slice(60, 240), shift.slice(120, 480));
    c.setCorrespondences(JSON.stringify(src.correspondences));
    c.startSegment('{}', 0, 60, 180, 60);
    while (c.segmentStep() !== 'null');
    expect(c.finishSegment(false)).toBe(json);
    expect(Array.from(c.segmentPartCommands())).toEqual(Array.from(commands));
    expect(() => a.targetsRange(200, 300)).toThrow(/range/);
    c.free();

    // tampered parts are refused by what is wrong
    expect(() => a.addSegmentPart(json, commands.subarray(0, 100), trail)).toThrow(/segment part.*command values/);
    const nan = commands.slice();
    nan[7] = NaN;
    expect(() => a.addSegmentPart(json, nan, trail)).toThrow(/not finite/);
    expect(() => a.addSegmentPart('{"start":1}', commands, trail)).toThrow(/segment part/);
    // a part that leaves a gap: refused at the stitch, the own 120 frames kept
    const gap = JSON.stringify({ ...JSON.parse(json), warm_from: 70, start: 130, end: 250 });
    a.addSegmentPart(gap, commands, trail);
    expect(() => a.stitchSegments()).toThrow(/segments/);
    expect(a.inversionCommands().length).toBe(120 * 20);

    a.addSegmentPart(json, commands, trail);
    a.stitchSegments();
    const rep = JSON.parse(a.inversionReportJson());
    expect(rep.frames).toBe(240);
    expect(rep.stopped).toBeNull();
    expect(rep.rms_mm.length).toBe(240);
    expect(rep.rms_mm.every((v: number) => Number.isFinite(v) && v < 10)).toBe(true);
    expect(rep.evaluation.held_out.length).toBe(1);
    expect(Array.from(a.inversionCommands().slice(120 * 20))).toEqual(Array.from(commands));
    // read out a block of frames at a time (as the core worker does), clamped to the frames solved
    expect(Array.from(a.inversionCommandsRange(100, 130))).toEqual(Array.from(a.inversionCommands().slice(2000, 2600)));
    expect(a.inversionCommandsRange(230, 999).length).toBe(10 * 20);
    expect(a.inversionCommandsRange(500, 600).length).toBe(0);

    // the same part a block of frames at a time, as the core worker hands a long one over: the same bits
    const d = prepared();
    d.startInversion('{}');
    for (let k = 0; k < 120; k++) d.invertNextFrame();
    const per = trail.length / 120;
    const block = (f: number, n: number): [Float64Array, Float64Array] => [
      commands.subarray(20 * f, 20 * (f + n)),
      trail.subarray(per * f, per * (f + n)),
    ];
    // a block that is not finite is refused, and the blocks taken before it go with it (were they kept,
    // the part below would have 50 frames too many)
    d.addSegmentPartFrames(...block(0, 50));
    expect(() => d.addSegmentPartFrames(nan.subarray(0, 20), trail.subarray(0, per))).toThrow(/not finite/);
    d.addSegmentPartFrames(...block(0, 50));
    d.addSegmentPartFrames(...block(50, 50));
    d.addSegmentPart(json, ...block(100, 20));
    d.stitchSegments();
    const blocked = JSON.parse(d.inversionReportJson());
    expect(blocked.rms_mm).toEqual(rep.rms_mm);
    expect(blocked.evaluation).toEqual(rep.evaluation);
    expect(Array.from(d.inversionCommands())).toEqual(Array.from(a.inversionCommands()));
    // blocks left by a run that never stitched are not the next run's
    d.addSegmentPartFrames(...block(0, 50));
    d.startInversion('{}');
    for (let k = 0; k < 120; k++) d.invertNextFrame();
    d.addSegmentPart(json, commands, trail);
    d.stitchSegments();
    expect(Array.from(d.inversionCommands())).toEqual(Array.from(a.inversionCommands()));
    a.free();
    b.free();
    d.free();
  });

  it('refuses segments that do not fit the recording', () => {
    const e = prepared();
    expect(() => e.startSegment('{}', 100, 50, 240, 0)).toThrow(/segment/);
    expect(() => e.startSegment('{}', 0, 0, 500, 0)).toThrow(/segment/);
    expect(() => e.segmentStep()).toThrow(/start a segment first/);
    expect(() => e.segmentPlanJson(0, 60)).toThrow(/segment/);
    e.free();
  });
});

describe('the jaw solved beside the commands in wasm', () => {
  it('replaces the jaw series, and the segment workers are told to solve it too', () => {
    const e = new Engine('{"version":1}');
    e.importFile(jaw, 'auto', 0);
    // the chin markers withheld: no jaw from the data; the inversion is asked to solve it
    e.prepare(JSON.stringify({ frame_range: [0, 239], held_out: ['Mouth_UpR1'], jaw: [] }));
    expect(Array.from(e.jawSeries()).every((v) => v === 0)).toBe(true);
    e.startInversion('{"solve_jaw": true}');
    expect(JSON.parse(e.segmentSourceJson()).options.solve_jaw).toBe(true);
    for (let k = 0; k < 240; k++) expect(e.invertNextFrame()).not.toBe('null');
    const solved = Array.from(e.jawSeries());
    const deg = solved.map((v) => (v * 180) / Math.PI);
    // within the model's range, and following the jaw the chin markers show (JawMoCap's first 4 s
    // move it by a few degrees only)
    expect(deg.every((d) => d >= -5 - 1e-9 && d <= 35 + 1e-9)).toBe(true);
    const markers = Array.from(prepared().jawSeries());
    const mean = (v: number[]) => v.reduce((a, b) => a + b, 0) / v.length;
    const [ms, mm] = [mean(solved), mean(markers)];
    const cov = solved.reduce((a, v, k) => a + (v - ms) * (markers[k] - mm), 0);
    const rho =
      cov / Math.sqrt(solved.reduce((a, v) => a + (v - ms) ** 2, 0) * markers.reduce((a, v) => a + (v - mm) ** 2, 0));
    console.log(
      `solved jaw ${Math.min(...deg).toFixed(1)} … ${Math.max(...deg).toFixed(1)}°, ρ with the chin markers' jaw ${rho.toFixed(3)}`,
    );
    expect(rho).toBeGreaterThan(0.5);
    // and the lips are fitted better than with the jaw kept shut
    const median = (v: number[]) => [...v].sort((x, y) => x - y)[v.length >> 1];
    const solvedRms = median(JSON.parse(e.inversionReportJson()).rms_mm);
    e.startInversion('{"solve_jaw": false}');
    for (let k = 0; k < 240; k++) e.invertNextFrame();
    const shutRms = median(JSON.parse(e.inversionReportJson()).rms_mm);
    expect(solvedRms).toBeLessThan(shutRms);
    e.free();
  });
});
