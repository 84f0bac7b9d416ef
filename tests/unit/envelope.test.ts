// What a plot draws of a long run: every frame while they fit its columns, else each column's range in
// the order it occurs, with gaps kept and each point's frame for a click's seek.
import { describe, expect, it } from 'vitest';
import { envelope } from '../../web/src/page/envelope';

describe('plot envelope', () => {
  it('draws every frame of a short run, NaN as a gap', () => {
    const p = envelope(4, 2, [{ values: [0, 10, NaN, 30] }], 100);
    expect(p.x).toEqual([0, 0.5, 1, 1.5]);
    expect(p.ys).toEqual([[0, 10, null, 30]]);
    expect(p.frames).toEqual([0, 1, 2, 3]);
  });

  it('draws a long run as two points per column that keep every peak and trough', () => {
    const frames = 36000;
    // a spike up at frame 12,345, one down at 20,001, a slow ramp elsewhere
    const v = Array.from({ length: frames }, (_, k) => (k === 12345 ? 99 : k === 20001 ? -99 : k / frames));
    // the second series is the first's values doubled, read interleaved (offset and stride)
    const both = v.flatMap((x) => [x, 2 * x]);
    const p = envelope(frames, 60, [{ values: v }, { values: both, offset: 1, stride: 2 }], 500);
    expect(p.x.length).toBe(1000);
    expect(p.ys.map((y) => y.length)).toEqual([1000, 1000]);
    for (const [s, y] of p.ys.entries()) {
      expect(Math.max(...(y as number[]))).toBe(99 * (s + 1));
      expect(Math.min(...(y as number[]))).toBe(-99 * (s + 1));
    }
    // the column holding the spike up: its least value (its first frame's ramp) first, then the spike
    const c = Math.floor((12345 * 500) / frames);
    expect(p.ys[0].slice(2 * c, 2 * c + 2)).toEqual([Math.floor((c * frames) / 500) / frames, 99]);
    // each point's frame and time agree, in order, within the run
    expect(p.frames.every((f, i) => p.x[i] === f / 60 && (i === 0 || f > p.frames[i - 1]) && f < frames)).toBe(true);
  });

  it('keeps a column with no value as a gap', () => {
    const values = Array.from({ length: 1000 }, (_, k) => (k < 250 ? NaN : k < 500 ? null : 1));
    const p = envelope(1000, 10, [{ values }], 100);
    expect(p.ys[0].slice(0, 4)).toEqual([null, null, null, null]);
    expect(p.ys[0].slice(48, 50)).toEqual([null, null]);
    expect(p.ys[0].slice(-2)).toEqual([1, 1]);
  });

  it('scales a series and reads a constant through a stride of 0; past the end is a gap', () => {
    const p = envelope(
      3,
      1,
      [
        { values: [1, -2], scale: 10 },
        { values: [7], stride: 0 },
      ],
      100,
    );
    expect(p.ys).toEqual([
      [10, -20, null],
      [7, 7, 7],
    ]);
    // a long run: the column's order kept under a negative scale
    const long = envelope(1000, 10, [{ values: Array.from({ length: 1000 }, (_, k) => k), scale: -1 }], 10);
    expect(long.ys[0].slice(0, 2)).toEqual([-0, -99]);
  });
});
