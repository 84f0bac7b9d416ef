// The page's TypeScript copies of the core's types (web/src/worker/protocol.ts) against the core itself:
// every field of `ModelInfo` is a field of the Engine's `infoJson` and the other way round, with the
// type the TypeScript says; every field of `InvertOptions` is one of the core's `InversionOptions`, and
// every value of its unions is one the core takes (a value outside them is refused). A field renamed,
// added or dropped on either side fails here instead of in a user's page.
import { describe, expect, it } from 'vitest';
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { loadCore } from './load';

const Engine = loadCore();
const protocol = readFileSync(fileURLToPath(new URL('../../web/src/worker/protocol.ts', import.meta.url)), 'utf8');

/** The fields of `interface name { … }` in `source` with their type text (comments dropped). */
export function interfaceFields(source: string, name: string): Map<string, string> {
  const start = source.indexOf(`export interface ${name} {`);
  if (start < 0) throw new Error(`interface ${name} not found`);
  let depth = 0;
  let end = start;
  for (let i = source.indexOf('{', start); i < source.length; i++) {
    if (source[i] === '{') depth++;
    if (source[i] === '}' && --depth === 0) {
      end = i;
      break;
    }
  }
  const body = source
    .slice(source.indexOf('{', start) + 1, end)
    .replace(/\/\*[\s\S]*?\*\//g, '')
    .replace(/\/\/.*$/gm, '');
  const fields = new Map<string, string>();
  // top-level `name: type;` entries (a nested `{ … }` type stays whole)
  let d = 0;
  let entry = '';
  for (const ch of body) {
    if (ch === '{' || ch === '[' || ch === '(') d++;
    if (ch === '}' || ch === ']' || ch === ')') d--;
    if (ch === ';' && d === 0) {
      const m = /^\s*([a-z_A-Z]\w*)\??\s*:\s*([\s\S]+?)\s*$/.exec(entry);
      if (m) fields.set(m[1], m[2]);
      entry = '';
    } else entry += ch;
  }
  return fields;
}

/** Whether a JSON value fits a TypeScript type text of the kinds protocol.ts uses. */
function fits(value: unknown, type: string): boolean {
  return type.split('|').some((alt) => {
    const t = alt.trim();
    if (t === 'number') return typeof value === 'number';
    if (t === 'string') return typeof value === 'string';
    if (t === 'boolean') return typeof value === 'boolean';
    if (t === 'null') return value === null;
    if (t === 'string[]') return Array.isArray(value) && value.every((v) => typeof v === 'string');
    if (t === '[number, number]') return Array.isArray(value) && value.length === 2 && value.every(Number.isFinite);
    if (t.startsWith('Record<string, number>'))
      return typeof value === 'object' && value !== null && Object.values(value).every((v) => typeof v === 'number');
    if (t.startsWith('{') && t.endsWith('}[]')) return Array.isArray(value);
    if (/^'[^']*'$/.test(t)) return value === t.slice(1, -1);
    return /^[A-Z]\w*$/.test(t); // a named type (e.g. MuscleSet): checked by its own test
  });
}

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
