// The core's layers stay layers: no module of core-rs/src (the CLI's bin/ aside) reaches, through the
// paths it names (`crate::…`, `super::…`), a module that reaches it back. Nor does a module of the page
// (web/src) reach, through what it imports at run time (`import type` aside), one that imports it back:
// panels read and write the model in app/, are wired by main.ts, and never import one another.
import { readFileSync, readdirSync, statSync } from 'node:fs';
import ts from 'typescript';
import { describe, expect, it } from 'vitest';

const src = new URL('../../core-rs/src/', import.meta.url).pathname;

/// Every module of the crate (`a::b` for a/b.rs or a/b/mod.rs) with its source, tests cut off.
function modules(dir = src, prefix: string[] = []): Map<string, string> {
  const out = new Map<string, string>();
  for (const name of readdirSync(dir)) {
    const path = `${dir}${name}`;
    if (statSync(path).isDirectory()) {
      if (name === 'bin') continue;
      for (const [k, v] of modules(`${path}/`, [...prefix, name])) out.set(k, v);
    } else if (name.endsWith('.rs')) {
      const stem = name.slice(0, -3);
      const parts = stem === 'mod' || stem === 'lib' ? prefix : [...prefix, stem];
      const text = readFileSync(path, 'utf8')
        .split('#[cfg(test)]')[0]
        .replace(/\/\/.*$/gm, '');
      out.set(parts.join('::'), text);
    }
  }
  return out;
}

/// The module each named path lands in (the longest prefix that is a module), parents excluded.
export function edges(mods: Map<string, string>): Map<string, Set<string>> {
  const resolve = (path: string) => {
    const parts = path.split('::');
    for (let i = parts.length; i > 0; i--) {
      const c = parts.slice(0, i).join('::');
      if (mods.has(c)) return c;
    }
    return null;
  };
  const out = new Map<string, Set<string>>();
  for (const [m, text] of mods) {
    const to = new Set<string>();
    const add = (t: string | null) => {
      if (t !== null && t !== m && !m.startsWith(`${t}::`)) to.add(t);
    };
    for (const r of text.matchAll(/crate::((?:\w+::)*\w+)/g)) add(resolve(r[1]));
    const parent = m.split('::').slice(0, -1).join('::');
    for (const r of text.matchAll(/\bsuper::((?:\w+::)*\w+)/g)) add(resolve(parent ? `${parent}::${r[1]}` : r[1]));
    out.set(m, to);
  }
  return out;
}

/// The strongly connected components of more than one module (Tarjan).
export function cycles(g: Map<string, Set<string>>): string[][] {
  let n = 0;
  const index = new Map<string, number>();
  const low = new Map<string, number>();
  const stack: string[] = [];
  const on = new Set<string>();
  const found: string[][] = [];
  const visit = (v: string) => {
    index.set(v, n);
    low.set(v, n++);
    stack.push(v);
    on.add(v);
    for (const w of g.get(v) ?? []) {
      if (!index.has(w)) {
        visit(w);
        low.set(v, Math.min(low.get(v)!, low.get(w)!));
      } else if (on.has(w)) low.set(v, Math.min(low.get(v)!, index.get(w)!));
    }
    if (low.get(v) === index.get(v)) {
      const c: string[] = [];
      let w: string;
      do {
        w = stack.pop()!;
        on.delete(w);
        c.push(w);
      } while (w !== v);
      if (c.length > 1) found.push(c.sort());
    }
  };
  for (const v of g.keys()) if (!index.has(v)) visit(v);
  return found;
}

const web = new URL('../../web/src/', import.meta.url).pathname;

/** The page's modules (paths under web/src without `.ts`) and the modules each imports at run time. */
export function webImports(dir = web): Map<string, Set<string>> {
  const out = new Map<string, Set<string>>();
  const walk = (d: string) => {
    for (const name of readdirSync(d)) {
      const path = `${d}${name}`;
      if (statSync(path).isDirectory()) walk(`${path}/`);
      else if (name.endsWith('.ts') && !name.endsWith('.d.ts')) {
        const text = readFileSync(path, 'utf8');
        const to = new Set<string>();
        for (const m of text.matchAll(/^import\s+(?!type\s)(?:[^;]*?\sfrom\s+)?'(\.[^']+)'/gms)) {
          const target = new URL(m[1].replace(/\.ts$/, '') + '.ts', `file://${path}`).pathname;
          to.add(target.slice(web.length, -3));
        }
        out.set(path.slice(web.length, -3), to);
      }
    }
  };
  walk(dir);
  return out;
}

describe("the page's modules", () => {
  it('form no import circle', () => {
    const g = webImports();
    expect(g.size).toBeGreaterThan(40);
    expect(g.get('main')?.has('ui/recording')).toBe(true);
    expect(cycles(g)).toEqual([]);
  });

  it('have panels that import no other panel: no file of ui/ imports another file of ui/', () => {
    const g = webImports();
    const panels = [...g.keys()].filter((m) => m.startsWith('ui/'));
    expect(panels.length).toBeGreaterThan(10);
    expect(
      panels.every((p) => g.get('main')?.has(p)),
      'main.ts wires every panel',
    ).toBe(true);
    const crossing = panels.flatMap((p) =>
      [...(g.get(p) ?? [])].filter((q) => q.startsWith('ui/')).map((q) => `${p} → ${q}`),
    );
    expect(crossing).toEqual([]);
  });

  it("do nothing when imported, but the entry points (the pages' scripts and the workers)", () => {
    const entries = new Set(['main']);
    for (const html of readdirSync(`${web}../`).filter((n) => n.endsWith('.html')))
      for (const m of readFileSync(`${web}../${html}`, 'utf8').matchAll(/src="\.\/src\/([^"]+)\.ts"/g))
        entries.add(m[1]);
    const modules = [...webImports().keys()];
    for (const m of modules) if (m.endsWith('.worker')) entries.add(m);
    expect([...entries].sort()).toEqual(
      expect.arrayContaining(['embed/embed', 'jspsych/example', 'main', 'worker/core.worker']),
    );
    const found = modules
      .filter((m) => !entries.has(m))
      .flatMap((m) => topLevelEffects(readFileSync(`${web}${m}.ts`, 'utf8')).map((e) => `${m}: ${e}`));
    expect(found).toEqual([]);
  });

  it('an effect at import time is found (the check can fail)', () => {
    const text = [
      "import { x } from './x';",
      'const MAX = 3 * 1024;',
      'const waiting = new Map<number, string>();',
      'export const f = () => document.title;',
      "const box = document.getElementById('status');",
      'const pipeline = createPipeline();',
      "window.addEventListener('hashchange', f);",
    ].join('\n');
    expect(topLevelEffects(text)).toEqual([
      "const box = document.getElementById('status');",
      'const pipeline = createPipeline();',
      "window.addEventListener('hashchange', f);",
    ]);
  });
});

/** The browser's globals a module would touch. */
const WORLD = new Set([
  'document',
  'window',
  'location',
  'navigator',
  'self',
  'globalThis',
  'localStorage',
  'indexedDB',
  'postMessage',
  'addEventListener',
  'fetch',
]);
/** Constructors that only allocate. */
const PURE_NEW = new Set(['Map', 'Set', 'WeakMap', 'TextEncoder', 'TextDecoder', 'Error', 'RegExp']);

/** A module's top-level statements that do something when it is imported: any statement but a
 * declaration, and a variable whose initial value calls a function, constructs anything but a container,
 * or reads the browser's globals (function bodies are not run at import: not looked into). */
export function topLevelEffects(text: string): string[] {
  const sf = ts.createSourceFile('m.ts', text, ts.ScriptTarget.ES2022, true);
  const touches = (n: ts.Node): boolean => {
    if (ts.isFunctionLike(n) || ts.isClassLike(n)) return false;
    if (ts.isCallExpression(n) || ts.isTaggedTemplateExpression(n)) return true;
    if (ts.isNewExpression(n) && !(ts.isIdentifier(n.expression) && PURE_NEW.has(n.expression.text))) return true;
    if (ts.isIdentifier(n) && WORLD.has(n.text)) return true;
    return ts.forEachChild(n, touches) ?? false;
  };
  const declaration = (st: ts.Statement) =>
    ts.isImportDeclaration(st) ||
    ts.isExportDeclaration(st) ||
    ts.isFunctionDeclaration(st) ||
    ts.isClassDeclaration(st) ||
    ts.isInterfaceDeclaration(st) ||
    ts.isTypeAliasDeclaration(st) ||
    ts.isEnumDeclaration(st) ||
    ts.isModuleDeclaration(st) ||
    (ts.isVariableStatement(st) &&
      st.declarationList.declarations.every((d) => !d.initializer || !touches(d.initializer)));
  return sf.statements.filter((st) => !declaration(st)).map((st) => st.getText().split('\n')[0]);
}

describe("the core's modules", () => {
  it('form no import circle', () => {
    expect(cycles(edges(modules()))).toEqual([]);
  });

  it('a circle is found (the check can fail)', () => {
    const m = new Map([
      ['a', 'use crate::b::x;'],
      ['b', 'fn f() { crate::a::y() }'],
      ['c', 'use crate::a;'],
    ]);
    expect(cycles(edges(m))).toEqual([['a', 'b']]);
  });
});
