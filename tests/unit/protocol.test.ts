import { describe, expect, it } from 'vitest';
import { allFinite, checkCommands } from '../../web/src/worker/protocol';
import { DEMO_POSES, demoAt } from '../../web/src/demo';

describe('checkCommands', () => {
  it('accepts 7 finite commands and a jaw angle in range', () => {
    expect(checkCommands([0, 0.5, 1, 0, 0, 0, 0], 10, [-5, 40])).toBeNull();
  });
  it('says what is wrong', () => {
    expect(checkCommands([0, 0], 0, [-5, 40])).toMatch(/expected 7/);
    expect(checkCommands([0, 0, NaN, 0, 0, 0, 0], 0, [-5, 40])).toMatch(/command 2/);
    expect(checkCommands([0, 0, 0, 0, 0, 0, 0], 50, [-5, 40])).toMatch(/outside/);
    expect(checkCommands([0, 0, 0, 0, 0, 0, 0], Infinity, [-5, 40])).toMatch(/jaw/);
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
    expect(demoAt(0).label).toBe('rest');
    expect(demoAt(2.1 * 1 + 0.1).label).toBe(DEMO_POSES[1].label);
    const mid = demoAt(1.6 + 0.25);
    expect(mid.commands[1]).toBeCloseTo(0.5, 5);
    expect(demoAt(2.1 * DEMO_POSES.length).label).toBe('rest');
    for (let t = 0; t < 20; t += 0.37) {
      const p = demoAt(t);
      expect(p.commands.every((c) => c >= 0 && c <= 1)).toBe(true);
    }
  });
});
