// What a plot draws of a long run: every frame while they fit its columns, else each column's range in
// the order it occurs, with gaps kept and each point's frame for a click's seek.
import { describe, expect, it } from 'vitest';
import { envelope } from '../../web/src/page/envelope';

describe('plot envelope', () => {
  it('draws every frame of a short run, NaN as a gap', () => {
    const p = envelope(4, 2, 1, (_, k) => (k === 2 ? NaN : k * 10), 100);
    expect(p.x).toEqual([0, 0.5, 1, 1.5]);
    expect(p.ys).toEqual([[0, 10, null, 30]]);
    expect(p.frames).toEqual([0, 1, 2, 3]);
  });

  it('draws a long run as two points per column that keep every peak and trough', () => {
    const frames = 36000;
    // a spike up at frame 12,345, one down at 20,001, a slow ramp elsewhere
    const v = (s: number, k: number) => (k === 12345 ? 99 : k === 20001 ? -99 : k / frames) * (s + 1);
    const p = envelope(frames, 60, 2, v, 500);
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
    const p = envelope(1000, 10, 1, (_, k) => (k < 500 ? NaN : 1), 100);
    expect(p.ys[0].slice(0, 4)).toEqual([null, null, null, null]);
    expect(p.ys[0].slice(-2)).toEqual([1, 1]);
  });
});
