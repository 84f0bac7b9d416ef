// The written documentation stays true to the tree: every repository path the README, ARCHITECTURE,
// CHANGELOG and docs/ name exists, and docs/results.md is what the committed benchmark runs give.
import { execFileSync } from 'node:child_process';
import { existsSync, readFileSync, readdirSync } from 'node:fs';
import { describe, expect, it } from 'vitest';

const root = new URL('../../', import.meta.url).pathname;
const pages = [
  'README.md',
  'ARCHITECTURE.md',
  'CHANGELOG.md',
  ...readdirSync(`${root}docs`)
    .filter((n) => n.endsWith('.md'))
    .map((n) => `docs/${n}`),
];
// paths inside the repository; build outputs (made by npm start / npm test) are not in a checkout
const TOP = /^(core-rs|web|scripts|tests|docs|public|python|\.ci)\//;
const BUILT = /^(core-rs\/target|core-rs\/pkg|web\/src\/core-pkg|dist)\b/;

/// Backticked words and link targets that look like paths of the tree.
export function namedPaths(text: string, page: string): string[] {
  const found = new Set<string>();
  for (const m of text.matchAll(/`([^`\s]+)`/g)) found.add(m[1]);
  for (const m of text.matchAll(/\]\(([^)\s#]+)(#[^)]*)?\)/g)) {
    if (/^[a-z]+:/.test(m[1])) continue;
    const base = page.includes('/') ? page.slice(0, page.lastIndexOf('/') + 1) : '';
    found.add(new URL(m[1], `file:///${base}`).pathname.slice(1));
  }
  return [...found]
    .map((p) => p.replace(/[,.;:]+$/, '').replace(/:\d+(-\d+)?$/, ''))
    .filter((p) => TOP.test(p) && !BUILT.test(p) && !/[*{}<>…]/.test(p));
}

/// Backticked source-file names without a folder (`hill.rs`, `link.ts`).
export function bareNames(text: string): string[] {
  return [...text.matchAll(/`([\w\-/.]+\.(rs|ts|mjs|sh|toml))`/g)]
    .map((m) => m[1])
    .filter((p) => !TOP.test(p) && !BUILT.test(p));
}

describe('the documentation', () => {
  it('names only paths that exist', () => {
    const missing: string[] = [];
    for (const page of pages) {
      for (const p of namedPaths(readFileSync(`${root}${page}`, 'utf8'), page)) {
        if (!existsSync(`${root}${p}`)) missing.push(`${page}: ${p}`);
      }
    }
    expect(missing).toEqual([]);
  });

  it('names only source files that exist, by their bare names too', () => {
    const files = execFileSync('git', ['ls-files', '--cached', '--others', '--exclude-standard'], {
      cwd: root,
      encoding: 'utf8',
    }).split('\n');
    const stale: string[] = [];
    for (const page of pages) {
      for (const name of bareNames(readFileSync(`${root}${page}`, 'utf8'))) {
        if (!files.some((f) => f === name || f.endsWith(`/${name}`))) stale.push(`${page}: ${name}`);
      }
    }
    expect(stale).toEqual([]);
  });

  it('finds a path that does not exist (the check can fail)', () => {
    expect(namedPaths('see `core-rs/src/nowhere.rs` and [x](docs/none.md)', 'README.md')).toEqual([
      'core-rs/src/nowhere.rs',
      'docs/none.md',
    ]);
    expect(bareNames('in `model.rs` and `core-rs/src/x.rs`')).toEqual(['model.rs']);
  });

  it('has docs/results.md as the committed benchmark runs give it', () => {
    execFileSync('node', [`${root}scripts/results.mjs`, '--check'], { stdio: 'pipe' });
  });
});
