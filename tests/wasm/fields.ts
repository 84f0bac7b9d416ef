// Reading the page's TypeScript copies of the core's types (web/src/worker/protocol.ts) to check them
// against what the core emits: an interface's fields with their type text, whether a JSON value fits a
// type text, and a whole value checked against an interface and the interfaces it names.
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';

export const protocol = readFileSync(
  fileURLToPath(new URL('../../web/src/worker/protocol.ts', import.meta.url)),
  'utf8',
);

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

/** A type text's alternatives (`a | b`), split where no bracket is open. */
function alternatives(type: string): string[] {
  const out: string[] = [];
  let d = 0;
  let cur = '';
  for (const ch of type) {
    if ('{[(<'.includes(ch)) d++;
    if ('}])>'.includes(ch)) d--;
    if (ch === '|' && d === 0) {
      out.push(cur.trim());
      cur = '';
    } else cur += ch;
  }
  return [...out, cur.trim()].filter(Boolean);
}

/** Whether a JSON value fits a TypeScript type text of the kinds protocol.ts uses. */
export function fits(value: unknown, type: string): boolean {
  return alternatives(type).some((t) => {
    if (t === 'number') return typeof value === 'number';
    if (t === 'string') return typeof value === 'string';
    if (t === 'boolean') return typeof value === 'boolean';
    if (t === 'null') return value === null;
    if (t === 'unknown') return true;
    if (t === 'string[]') return Array.isArray(value) && value.every((v) => typeof v === 'string');
    if (t === '[number, number]') return Array.isArray(value) && value.length === 2 && value.every(Number.isFinite);
    if (t.startsWith('Record<string, number>'))
      return typeof value === 'object' && value !== null && Object.values(value).every((v) => typeof v === 'number');
    if (t.endsWith('[]')) return Array.isArray(value);
    if (t.startsWith('{') && t.endsWith('}'))
      return typeof value === 'object' && value !== null && !Array.isArray(value);
    if (/^'[^']*'$/.test(t)) return value === t.slice(1, -1);
    return /^[A-Z]\w*$/.test(t); // a named type (e.g. MuscleSet): checked by its own test
  });
}

/** The fields of `name` (in protocol.ts) that `value` lacks or holds with another type, and the same for the
 * interfaces a field names (`nested`: field → interface), as `path: type` lines; [] when the copy is
 * the core's as far as it goes. */
export function mismatches(name: string, value: unknown, nested: Record<string, string> = {}, at = ''): string[] {
  return check(interfaceFields(protocol, name), value, nested, at || name);
}

function check(fields: Map<string, string>, value: unknown, nested: Record<string, string>, at: string): string[] {
  const out: string[] = [];
  if (typeof value !== 'object' || value === null) return [`${at}: not an object`];
  const v = value as Record<string, unknown>;
  for (const [k, t] of fields) {
    const path = `${at}.${k}`;
    if (!(k in v)) out.push(`${path}: missing (${t})`);
    else if (!fits(v[k], t)) out.push(`${path}: ${JSON.stringify(v[k])?.slice(0, 40)} is not ${t}`);
    const x = Array.isArray(v[k]) ? (v[k] as unknown[])[0] : v[k];
    if (x === undefined || x === null) continue;
    // a field of a named interface, or of an object type written inline, is checked in turn
    const inline = alternatives(t).find((a) => a.startsWith('{') && a.endsWith('}'));
    if (nested[k]) out.push(...check(interfaceFields(protocol, nested[k]), x, nested, path));
    else if (inline) out.push(...check(interfaceFields(`export interface T ${inline}`, 'T'), x, nested, path));
  }
  return out;
}
