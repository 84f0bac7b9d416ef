// The page's TypeScript copies of the core's types (web/src/worker/protocol.ts) against the core itself:
// every field of `ModelInfo` is a field of the Engine's `infoJson` and the other way round, with the
// type the TypeScript says; every field of `InvertOptions` is one of the core's `InversionOptions`, and
// every value of its unions is one the core takes (a value outside them is refused). A field renamed,
// added or dropped on either side fails here instead of in a user's page.
import { describe, expect, it } from 'vitest';
import { loadCore } from './load';
import { fits, interfaceFields, protocol } from './fields';

const Engine = loadCore();

describe('the page’s copies of the core’s types', () => {
  it('finds fields as TypeScript writes them (the check can fail)', () => {
    const f = interfaceFields('export interface X {\n  /** a */ a: number;\n  b?: { c: string; d: number }[];\n}', 'X');
    expect([...f.keys()]).toEqual(['a', 'b']);
    expect(fits(1, 'number')).toBe(true);
    expect(fits('1', 'number')).toBe(false);
    expect(fits(null, 'MuscleSet | null')).toBe(true);
  });

  it('ModelInfo is the Engine’s infoJson, field for field, on every muscle set', () => {
    const fields = interfaceFields(protocol, 'ModelInfo');
    for (const config of ['{"version":1}', Engine.configJsonFor('paper'), Engine.configJsonFor('face-bilateral')]) {
      const e = new Engine(config);
      const info = JSON.parse(e.infoJson());
      e.free();
      expect([...fields.keys()].sort()).toEqual(Object.keys(info).sort());
      const wrong = [...fields].filter(([k, t]) => !fits(info[k], t)).map(([k, t]) => `${k}: ${t}`);
      expect(wrong).toEqual([]);
      // the muscle list's entries as the TypeScript names them
      const entry = /\{([^}]*)\}\[\]/.exec(fields.get('muscle_list')!)![1];
      const names = [...entry.matchAll(/(\w+)\s*:/g)].map((m) => m[1]).sort();
      expect(Object.keys(info.muscle_list[0]).sort()).toEqual(names);
    }
  });

  it('InvertOptions holds the core’s InversionOptions’ names and values', () => {
    const fields = interfaceFields(protocol, 'InvertOptions');
    const defaults = JSON.parse(Engine.recordingInversionOptionsJson());
    expect([...fields.keys()].filter((k) => !(k in defaults))).toEqual([]);
    const e = new Engine(Engine.configJsonFor('paper'));
    e.loadExperiment1();
    const values = (k: string) => [...fields.get(k)!.matchAll(/'([^']+)'/g)].map((m) => m[1]);
    for (const solver of values('solver'))
      for (const constraint of values('constraint'))
        expect(() => e.startInversion(JSON.stringify({ solver, constraint }))).not.toThrow();
    expect(() => e.startInversion('{"solver":"simplex"}')).toThrow(/solver/);
    expect(() => e.startInversion('{"constraint":"sometimes"}')).toThrow(/constraint/);
    e.free();
  });
});
