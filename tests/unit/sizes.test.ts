// Files of one job and functions that read as named steps: no source file of the core, the Python
// binding or the page passes 600 lines (formatted), and no function passes 120 — TypeScript's found by
// its parser, Rust's by their braces (strings, characters and comments skipped).
import { readFileSync, readdirSync, statSync } from 'node:fs';
import ts from 'typescript';
import { describe, expect, it } from 'vitest';

const root = new URL('../../', import.meta.url).pathname;
const MAX_FILE = 600;
const MAX_FUNCTION = 120;

function files(dir: string, ext: string, out: string[] = []): string[] {
  for (const name of readdirSync(`${root}${dir}`)) {
    const path = `${dir}/${name}`;
    if (statSync(`${root}${path}`).isDirectory()) {
      if (name !== 'core-pkg') files(path, ext, out);
    } else if (name.endsWith(ext) && !name.endsWith('.d.ts')) out.push(path);
  }
  return out;
}

/** TypeScript functions (declarations, expressions, arrows, methods) longer than `max` lines. */
export function longTsFunctions(text: string, max: number): string[] {
  const sf = ts.createSourceFile('m.ts', text, ts.ScriptTarget.ES2022, true);
  const out: string[] = [];
  const visit = (n: ts.Node) => {
    if (ts.isFunctionLike(n) && 'body' in n && n.body) {
      const first = sf.getLineAndCharacterOfPosition(n.getStart()).line;
      const lines = sf.getLineAndCharacterOfPosition(n.getEnd()).line - first + 1;
      if (lines > max) out.push(`line ${first + 1}: ${lines} lines`);
    }
    ts.forEachChild(n, visit);
  };
  visit(sf);
  return out;
}

/** `text` with Rust's comments, strings and character literals blanked (lifetimes kept), so that the
 * braces left are the code's. */
export function rustCode(text: string): string {
  let out = '';
  let i = 0;
  const n = text.length;
  while (i < n) {
    const c = text[i];
    if (c === '/' && text[i + 1] === '/') {
      while (i < n && text[i] !== '\n') i++;
    } else if (c === '/' && text[i + 1] === '*') {
      const end = text.indexOf('*/', i + 2);
      const stop = end < 0 ? n : end + 2;
      out += text.slice(i, stop).replace(/[^\n]/g, ' ');
      i = stop;
    } else if (c === 'r' && /^r#*"/.test(text.slice(i, i + 10)) && !/\w/.test(text[i - 1] ?? '')) {
      const hashes = /^r(#*)"/.exec(text.slice(i))![1];
      const end = text.indexOf(`"${hashes}`, i + 2 + hashes.length);
      const stop = end < 0 ? n : end + 1 + hashes.length;
      out += text.slice(i, stop).replace(/[^\n]/g, ' ');
      i = stop;
    } else if (c === '"') {
      let j = i + 1;
      while (j < n && text[j] !== '"') j += text[j] === '\\' ? 2 : 1;
      out += text.slice(i, j + 1).replace(/[^\n]/g, ' ');
      i = j + 1;
    } else if (c === "'" && (text[i + 1] === '\\' || text[i + 2] === "'")) {
      // a character literal ('x', '\n', '\u{..}'); a lifetime ('a) has no closing quote
      let j = i + 1;
      while (j < n && text[j] !== "'") j += text[j] === '\\' ? 2 : 1;
      out += ' '.repeat(j + 1 - i);
      i = j + 1;
    } else {
      out += c;
      i++;
    }
  }
  return out;
}

/** Rust functions longer than `max` lines: from the `fn` line to its body's closing brace. */
export function longRustFunctions(text: string, max: number): string[] {
  const code = rustCode(text);
  const out: string[] = [];
  const fn = /^[ \t]*(?:pub(?:\([^)]*\))?\s+)?(?:(?:const|async|unsafe)\s+)*fn\s+(\w+)/gm;
  for (const m of code.matchAll(fn)) {
    let i = m.index! + m[0].length;
    // the body's opening brace (a declaration without a body ends at `;` first)
    while (i < code.length && code[i] !== '{' && code[i] !== ';') i++;
    if (code[i] !== '{') continue;
    let depth = 0;
    let j = i;
    for (; j < code.length; j++) {
      if (code[j] === '{') depth++;
      else if (code[j] === '}' && --depth === 0) break;
    }
    const first = code.slice(0, m.index).split('\n').length;
    const lines = code.slice(m.index, j).split('\n').length;
    if (lines > max) out.push(`${m[1]} (line ${first}): ${lines} lines`);
  }
  return out;
}

describe('the sources', () => {
  const ts_ = files('web/src', '.ts');
  const rs = [...files('core-rs/src', '.rs'), ...files('python/src', '.rs')];

  it(`hold no file over ${MAX_FILE} lines`, () => {
    expect(ts_.length + rs.length).toBeGreaterThan(100);
    const long = [...ts_, ...rs]
      .map((f) => [f, readFileSync(`${root}${f}`, 'utf8').split('\n').length] as const)
      .filter(([, n]) => n > MAX_FILE);
    expect(long).toEqual([]);
  });

  it(`hold no function over ${MAX_FUNCTION} lines`, () => {
    const long = [
      ...ts_.flatMap((f) => longTsFunctions(readFileSync(`${root}${f}`, 'utf8'), MAX_FUNCTION).map((x) => `${f} ${x}`)),
      ...rs.flatMap((f) =>
        longRustFunctions(readFileSync(`${root}${f}`, 'utf8'), MAX_FUNCTION).map((x) => `${f} ${x}`),
      ),
    ];
    expect(long).toEqual([]);
  });

  it('a long function is found in either language (the check can fail)', () => {
    const body = Array.from({ length: 6 }, (_, k) => `  let x${k} = "{"; // }`).join('\n');
    const rust = `/// a \`fn\` in a comment: fn nope() {\npub(crate) fn long<'a>(s: &'a str) -> char {\n${body}\n  let c = '{';\n  if s.is_empty() { '}' } else { c }\n}\nfn short() {}\n`;
    expect(longRustFunctions(rust, 5)).toEqual(['long (line 2): 10 lines']);
    expect(longRustFunctions(rust, 10)).toEqual([]);
    const tsText = `function f() {\n${'  g();\n'.repeat(5)}}\nconst h = () => 1;\n`;
    expect(longTsFunctions(tsText, 5)).toEqual(['line 1: 7 lines']);
  });
});
