// Where the page's memory goes on a long recording: JawMoCap ping-ponged to N frames (default 36,000, 10
// minutes at 60 Hz) loaded, prepared and inverted in the built site (dist/), and every 3 s the PSS of
// chromium's processes by type, each page worker's wasm memory and the main thread's JS heap, one JSON
// line each; at the end V8's garbage collected in the page and its workers (--expose-gc) and sampled
// again, so that what is held and what is garbage not yet collected can be told apart.
// Usage: node scripts/memory-timeline.mjs [N]   (npm run bench gives the peak alone: bench-browser.mjs)
import { chromium } from 'playwright-core';
import { readFileSync, readdirSync, writeFileSync, unlinkSync } from 'node:fs';
import os from 'node:os';
import { fileURLToPath } from 'node:url';
import { CHROMIUM_ARGS } from './chromium.mjs';
import { startServer } from './serve.mjs';
import { longTrc } from './long-trc.mjs';

const root = fileURLToPath(new URL('..', import.meta.url));
const shared = process.env.FACEDYN_SHARED ?? `${root}../shared`;
const launchChromium = () =>
  chromium.launch({
    executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
    args: [...CHROMIUM_ARGS, '--js-flags=--expose-gc'],
  });
const N = Number(process.argv[2] ?? 36000);
/** PSS (MB) of the browser's descendants, in all and by chromium process type; with `cpu`, their
 * CPU seconds (user + system) by type are added to it. */
function pss(rootPid, cpu = null) {
  const kids = new Map(),
    v = new Map(),
    ticks = new Map(),
    type = new Map();
  for (const d of readdirSync('/proc')) {
    if (!/^\d+$/.test(d)) continue;
    try {
      const st = readFileSync(`/proc/${d}/stat`, 'utf8');
      const fields = st.slice(st.lastIndexOf(')') + 2).split(' ');
      const ppid = Number(fields[1]);
      ticks.set(Number(d), Number(fields[11]) + Number(fields[12]));
      (kids.get(ppid) ?? kids.set(ppid, []).get(ppid)).push(Number(d));
      const m = /Pss:\s+(\d+) kB/.exec(readFileSync(`/proc/${d}/smaps_rollup`, 'utf8'));
      v.set(Number(d), m ? Number(m[1]) / 1024 : 0);
      const cmd = readFileSync(`/proc/${d}/cmdline`, 'utf8');
      const t = /--type=([a-z-]+)/.exec(cmd);
      type.set(Number(d), t ? t[1] : /chrom/.test(cmd) ? 'browser' : 'other');
    } catch {}
  }
  const by = {};
  let total = 0;
  const stack = [...(kids.get(rootPid) ?? [])];
  while (stack.length) {
    const p = stack.pop();
    const t = type.get(p);
    if (t !== 'other') {
      by[t] = Math.round((by[t] ?? 0) + v.get(p));
      total += v.get(p);
      if (cpu) cpu[t] = (cpu[t] ?? 0) + ticks.get(p) / 100;
    }
    stack.push(...(kids.get(p) ?? []));
  }
  return { total: Math.round(total), ...by };
}
const server = await startServer(0, true);
const url = `http://127.0.0.1:${server.address().port}/`;
const browser = await launchChromium();
const ctx = await browser.newContext({ viewport: { width: 1280, height: 800 } });
const page = await ctx.newPage();
await page.goto(url + '?still');
await page.waitForFunction(() => document.body.dataset.ready === '1', null, { timeout: 30000 });
const t00 = Date.now();
const probe = async () => {
  const w = await Promise.all(
    page
      .workers()
      .map((w) =>
        w
          .evaluate(() => [self.facedynWasmBytes?.() ?? null, performance.memory?.usedJSHeapSize ?? null])
          .catch(() => null),
      ),
  );
  const h = await page.evaluate(() => performance.memory?.usedJSHeapSize ?? null).catch(() => null);
  return { workers: w.map((x) => x && x.map((y) => y && Math.round(y / 2 ** 20))), main: h && Math.round(h / 2 ** 20) };
};
const rows = [];
let phase = 'idle';
const sample = async () => {
  const r = { t: (Date.now() - t00) / 1000, phase, ...pss(process.pid), ...(await probe()) };
  rows.push(r);
  console.log(JSON.stringify(r));
};
await sample();
const timer = setInterval(sample, 3000);
const path = `${os.tmpdir()}/facedyn-memory-${N}.trc`;
writeFileSync(path, Buffer.from(longTrc(shared, N)));
phase = 'load';
await page.setInputFiles('#file', path);
await page.waitForFunction((n) => Number(document.body.dataset.prepared ?? 0) === n, N, { timeout: 300000 });
phase = 'invert';
const t1 = Date.now();
const cpu0 = {};
pss(process.pid, cpu0);
await page.click('#invert');
await page.waitForFunction(() => document.body.dataset.invertDone, null, { timeout: 3600000, polling: 2000 });
phase = 'done';
const cpu1 = {};
pss(process.pid, cpu1);
const cpu = Object.fromEntries(Object.entries(cpu1).map(([k, v]) => [k, +(v - (cpu0[k] ?? 0)).toFixed(1)]));
console.log(
  `inverted ${N} frames in ${((Date.now() - t1) / 1000).toFixed(1)} s; CPU s by process: ${JSON.stringify(cpu)}`,
);
await page.waitForTimeout(6000);
clearInterval(timer);
await sample();
phase = 'gc';
await page.evaluate(() => gc());
for (const w of page.workers()) await w.evaluate(() => gc()).catch(() => {});
await page.waitForTimeout(2000);
await sample();
await page.evaluate(() => gc());
for (const w of page.workers()) await w.evaluate(() => gc()).catch(() => {});
await page.waitForTimeout(4000);
await sample();
const peak = rows.reduce((a, r) => (r.total > a.total ? r : a));
console.log('PEAK', JSON.stringify(peak));
unlinkSync(path);
await browser.close();
server.close();
