import { describe, expect, it } from 'vitest';
import { allFinite, checkCommands } from '../../web/src/worker/protocol';
import { demoAt, tourPoses } from '../../web/src/demo';

const PAPER = ['LLS', 'LAO+ZYG', 'DAO', 'DLI', 'MENT', 'OOS', 'OOI'];
const FACE = [
  ...PAPER,
  'FROmed',
  'FROlat',
  'CORR+PROC',
  'OOCo',
  'OOCp',
  'LPS',
  'NAS',
  'LLSAN',
  'ZYGmin',
  'RIS',
  'BUC',
  'PLAT',
  'INC',
];

describe('checkCommands', () => {
  it('accepts 7 finite commands and a jaw angle in range', () => {
    expect(checkCommands([0, 0.5, 1, 0, 0, 0, 0], 10, [-5, 40], 7)).toBeNull();
    expect(checkCommands(new Array(20).fill(0.5), 10, [-5, 40], 20)).toBeNull();
  });
  it('says what is wrong', () => {
    expect(checkCommands([0, 0], 0, [-5, 40], 7)).toMatch(/expected 7/);
    expect(checkCommands([0, 0, 0, 0, 0, 0, 0], 0, [-5, 40], 20)).toMatch(/expected 20/);
    expect(checkCommands([0, 0, NaN, 0, 0, 0, 0], 0, [-5, 40], 7)).toMatch(/command 2/);
    expect(checkCommands([0, 0, 0, 0, 0, 0, 0], 50, [-5, 40], 7)).toMatch(/outside/);
    expect(checkCommands([0, 0, 0, 0, 0, 0, 0], Infinity, [-5, 40], 7)).toMatch(/jaw/);
  });
});

describe('allFinite', () => {
  it('finds a NaN anywhere', () => {
    expect(allFinite(new Float32Array([1, 2, 3]))).toBe(true);
    expect(allFinite(new Float32Array([1, NaN, 3]))).toBe(false);
  });
});

describe('demo', () => {
  it('holds each pose, then blends to the next, and loops', () => {
    for (const controls of [PAPER, FACE]) {
      const poses = tourPoses(controls);
      expect(demoAt(0, controls).label).toBe('rest');
      expect(demoAt(2.1 * 1 + 0.1, controls).label).toBe(poses[1].label);
      const mid = demoAt(1.6 + 0.25, controls);
      expect(mid.commands[1]).toBeCloseTo(0.5, 5);
      expect(demoAt(2.1 * poses.length, controls).label).toBe('rest');
      for (let t = 0; t < 30; t += 0.37) {
        const p = demoAt(t, controls);
        expect(p.commands.length).toBe(controls.length);
        expect(p.commands.every((c) => c >= 0 && c <= 1)).toBe(true);
      }
    }
  });
  it('plays a brow raise, a frown and a blink on the whole face, and none of them on the paper’s muscles', () => {
    const labels = (c: string[]) => tourPoses(c).map((p) => p.label);
    for (const want of ['brow raise', 'frown (corrugator', 'blink']) {
      expect(labels(FACE).some((l) => l.startsWith(want))).toBe(true);
      expect(labels(PAPER).some((l) => l.startsWith(want))).toBe(false);
    }
    const blink = tourPoses(FACE).find((p) => p.label.startsWith('blink'))!;
    expect(blink.commands[FACE.indexOf('OOCp')]).toBe(1);
  });
});
