// The point-light regions and the mirror map the worker hands the page: each region is where its name
// says on the default face, and the mirror map is an involution that maps the lip corners onto each other.
import { describe, expect, it } from 'vitest';
import { loadCore } from './load';

const Engine = loadCore();

describe('point-light regions and the mirror map', () => {
  const e = new Engine('{"version":1}');
  const n = e.vertexCount();
  const pos = new Float64Array(3 * n);
  e.writePositionsF64(pos);
  const y = (v: number) => pos[3 * v + 1];
  const x = (v: number) => pos[3 * v];

  it('puts each region where its name says', () => {
    const r = (name: string) => Array.from(e.regionNodes(name));
    const [lips, jaw, cheeks, brows, all] = ['lips', 'jaw', 'cheeks', 'brows', 'everything'].map(r);
    expect(all.length).toBe(n);
    for (const set of [lips, jaw, cheeks, brows]) expect(set.length).toBeGreaterThan(8);
    // the lips between the nose tip (1) and the chin (152); the brows above the upper eyelids (159); the
    // jaw below the lower lip (17); the cheeks beside the corners
    expect(lips.every((v) => y(v) < y(1) && y(v) > y(152))).toBe(true);
    expect(brows.every((v) => y(v) > y(159))).toBe(true);
    expect(jaw.every((v) => y(v) < y(17))).toBe(true);
    expect(cheeks.every((v) => Math.abs(x(v)) > 0.02)).toBe(true);
    // mirror-symmetric: as many on the left as on the right
    for (const set of [lips, cheeks, brows]) {
      const left = set.filter((v) => x(v) > 1e-4).length;
      const right = set.filter((v) => x(v) < -1e-4).length;
      expect(left).toBe(right);
    }
  });

  it('mirrors nodes onto their partners', () => {
    const m = e.mirrorNodes();
    expect(m.length).toBe(n);
    expect(m[61]).toBe(291);
    expect(m[291]).toBe(61);
    expect(m[0]).toBe(0); // the midline is its own mirror
    let fixed = 0;
    for (let v = 0; v < n; v++) if (m[m[v]] === v) fixed++;
    expect(fixed).toBe(n);
  });
});
