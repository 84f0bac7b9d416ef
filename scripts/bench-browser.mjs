// Browser budgets, measured in headless Debian chromium on the built site (dist/):
// - first view: page load → first simulated frame on screen (median of 3 fresh contexts; and when its
//   message reached the page, `first_frame_message_ms`, the measure of the runs before 2026-12-24-3);
// - a long recording: JawMoCap.trc played forward and backward until LONG_FRAMES frames (default
//   36,000 = 10 min at 60 Hz), loaded, prepared, inverted to the end in the worker and played; the peak
//   resident memory of all chromium processes (sampled every second from /proc) and the inversion's
//   frames per second are reported.
// Usage: node scripts/bench-browser.mjs [--json] [--long-frames N]   (N = 0 skips the long run)
import { launchChromium } from './chromium.mjs';
import { readFileSync, readdirSync, existsSync, writeFileSync, unlinkSync } from 'node:fs';
import os from 'node:os';
import { execFileSync } from 'node:child_process';
import { fileURLToPath } from 'node:url';
import { startServer } from './serve.mjs';
import { longTrc } from './long-trc.mjs';

const root = fileURLToPath(new URL('..', import.meta.url));
const json = process.argv.includes('--json');
const li = process.argv.indexOf('--long-frames');
const LONG = li > 0 ? Number(process.argv[li + 1]) : 36000;
const log = (...a) => {
  if (!json) console.error(...a);
};
const shared = process.env.FACEDYN_SHARED ?? `${root}../shared`;

function rssOfTree(rootPid, byType = null) {
  // every descendant of the browser process (renderers, GPU, utility), in bytes; with `byType`, also
  // summed per chromium process type (renderer = the page, its worker and the wasm memory)
  const kids = new Map();
  const rss = new Map();
  const type = new Map();
  for (const d of readdirSync('/proc')) {
    if (!/^\d+$/.test(d)) continue;
    try {
      const st = readFileSync(`/proc/${d}/stat`, 'utf8');
      const ppid = Number(st.slice(st.lastIndexOf(')') + 2).split(' ')[1]);
      (kids.get(ppid) ?? kids.set(ppid, []).get(ppid)).push(Number(d));
      // PSS: shared pages divided among the processes sharing them, so that the sum is not inflated
      const m = /Pss:\s+(\d+) kB/.exec(readFileSync(`/proc/${d}/smaps_rollup`, 'utf8'));
      rss.set(Number(d), m ? Number(m[1]) * 1024 : 0);
      if (byType) {
        const cmd = readFileSync(`/proc/${d}/cmdline`, 'utf8');
        const t = /--type=([a-z-]+)/.exec(cmd);
        type.set(Number(d), t ? t[1] : /chrom/.test(cmd) ? 'browser' : 'other');
      }
    } catch {}
  }
  let total = 0;
  const stack = [rootPid];
  while (stack.length) {
    const p = stack.pop();
    total += rss.get(p) ?? 0;
    if (byType && p !== rootPid) byType[type.get(p)] = (byType[type.get(p)] ?? 0) + (rss.get(p) ?? 0);
    stack.push(...(kids.get(p) ?? []));
  }
  return total;
}

if (!existsSync(`${root}dist/index.html`)) throw new Error('dist/ is missing: run `npm run build` first');
const server = await startServer(0, true);
const url = `http://127.0.0.1:${server.address().port}/`;
const browser = await launchChromium();
const out = {};
try {
  // the first view ends when the face is on the screen: the first simulated frame's message handled
  // (its figures on the page), then two animation frames, the second of which runs once the frame
  // holding the draw has been committed (with software GL the commit waits for the draw)
  const times = [];
  const arrived = [];
  for (let r = 0; r < 3; r++) {
    const ctx = await browser.newContext({ viewport: { width: 1280, height: 800 } });
    const page = await ctx.newPage();
    const t0 = Date.now();
    await page.goto(url + '?still');
    await page.waitForFunction(() => Number(document.body.dataset.frames ?? 0) >= 1, null, { timeout: 30000 });
    arrived.push(Date.now() - t0);
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    times.push(Date.now() - t0);
    await ctx.close();
  }
  times.sort((a, b) => a - b);
  arrived.sort((a, b) => a - b);
  out.first_view_ms = times[1];
  out.first_view_ms_runs = times;
  out.first_frame_message_ms = arrived[1];
  log(`first view: ${times.join(', ')} ms (the first frame's message: ${arrived.join(', ')} ms)`);

  // The frame-exact export (issue #13's `export` key): the 300-frame stimulus of JawMoCap (frames
  // 0–299, written by `facedyn batch` as the link a lab would share) rendered offline at 60 fps and
  // encoded, seconds ÷ its 5 s; the page is alone in the browser (nothing else playing).
  const bin = `${root}core-rs/target/release/facedyn`;
  if (existsSync(bin)) {
    const dir = `${os.tmpdir()}/facedyn-bench-export`;
    execFileSync(
      bin,
      [
        'batch',
        `${shared}/data/animface/JawMoCap.trc`,
        '--out',
        dir,
        '--range',
        '0:299',
        '--held-out',
        'Mouth_UpR1,Mouth_DownR,Chin_R2',
        '--force',
        '--jobs',
        '1',
      ],
      { stdio: 'ignore' },
    );
    const link = readFileSync(`${dir}/JawMoCap.link.txt`, 'utf8').trim();
    const ctx = await browser.newContext({ viewport: { width: 1280, height: 800 } });
    const page = await ctx.newPage();
    await page.goto(url + link.slice(link.indexOf('#')));
    await page.waitForFunction(() => document.body.dataset.stimulus === '300', null, { timeout: 60000 });
    await page.selectOption('#export-fps', '60');
    await page.waitForTimeout(1000);
    const t0 = Date.now();
    await page.click('#export-video');
    await page.waitForFunction(
      () => document.body.dataset.exportFrames === '300' || !!document.body.dataset.lastError,
      null,
      { timeout: 600000 },
    );
    const seconds = (Date.now() - t0) / 1000;
    const [err, codec, phases] = await page.evaluate(() => [
      document.body.dataset.lastError ?? null,
      document.body.dataset.exportCodec ?? null,
      document.body.dataset.exportPhasesMs ?? null,
    ]);
    out.export = {
      frames: 300,
      duration_s: 5,
      fps: 60,
      codec,
      seconds: +seconds.toFixed(2),
      over_real_time: +(seconds / 5).toFixed(3),
      // mean ms per output frame: waiting for the worker's frame, drawing it, handing it to the encoder
      phases_ms_per_frame: phases ? JSON.parse(phases) : null,
      error: err,
    };
    log(`export: ${JSON.stringify(out.export)}`);
    await ctx.close();
  }

  if (LONG > 0) {
    // chromium is a child of this node process: its whole tree minus node itself
    const self = () => {
      const m = /Pss:\s+(\d+) kB/.exec(readFileSync('/proc/self/smaps_rollup', 'utf8'));
      return m ? Number(m[1]) * 1024 : 0;
    };
    const chromiumRss = () => rssOfTree(process.pid) - self();
    const ctx = await browser.newContext({ viewport: { width: 1280, height: 800 } });
    const page = await ctx.newPage();
    await page.goto(url + '?still');
    await page.waitForFunction(() => document.body.dataset.ready === '1', null, { timeout: 30000 });
    let peak = chromiumRss();
    const base = peak;
    const typesAt = () => {
      const t = {};
      rssOfTree(process.pid, t);
      return t;
    };
    const baseTypes = typesAt();
    let peakRenderer = baseTypes.renderer ?? 0;
    let peakTypes = baseTypes;
    // what the renderer holds: each worker's wasm memory (`facedynWasmBytes`, web/src/worker/wasm-memory.ts)
    // and the main thread's JS heap, read when the renderer is at its peak
    const mb = (v) => (v === null || v === undefined ? null : +(v / 2 ** 20).toFixed(0));
    const probe = async () => ({
      workers_wasm_mb: (
        await Promise.all(
          page.workers().map((w) => w.evaluate(() => self.facedynWasmBytes?.() ?? null).catch(() => null)),
        )
      )
        .filter((v) => v !== null)
        .map(mb),
      main_thread_js_heap_mb: mb(
        await page.evaluate(() => performance.memory?.usedJSHeapSize ?? null).catch(() => null),
      ),
    });
    let peakProbe = null;
    const sampler = setInterval(async () => {
      peak = Math.max(peak, chromiumRss());
      const t = typesAt();
      if ((t.renderer ?? 0) > peakRenderer) {
        peakRenderer = t.renderer;
        peakTypes = t;
        peakProbe = await probe();
      }
    }, 3000);
    const trc = Buffer.from(longTrc(shared, LONG));
    log(`long recording: ${LONG} frames, ${(trc.length / 2 ** 20).toFixed(1)} MB of TRC`);
    const t0 = Date.now();
    // from a file on disk, as a file picker gives it: a buffer would be pushed through the DevTools
    // protocol into the page as base64 and counted in the renderer (measured: 890 vs 364 MB)
    const path = `${os.tmpdir()}/facedyn-long-${LONG}.trc`;
    writeFileSync(path, trc);
    await page.setInputFiles('#file', path);
    await page.waitForFunction((n) => Number(document.body.dataset.prepared ?? 0) === n, LONG, { timeout: 300000 });
    const loadS = (Date.now() - t0) / 1000;
    log(`loaded and prepared in ${loadS.toFixed(1)} s; inverting…`);
    const t1 = Date.now();
    await page.click('#invert');
    let last = 0;
    for (;;) {
      const done = await page.evaluate(() => document.body.dataset.invertDone);
      if (done) break;
      await page.waitForTimeout(5000);
      const p = Number(await page.evaluate(() => document.body.dataset.progressDone ?? 0));
      if (p - last >= 3000) {
        log(`  ${p} / ${LONG} frames, peak ${(peak / 2 ** 20).toFixed(0)} MB`);
        last = p;
      }
    }
    const invS = (Date.now() - t1) / 1000;
    // play, then seek around (snapshot restore + re-simulation)
    await page.waitForTimeout(5000);
    for (const f of [LONG - 1, Math.floor(LONG / 2), 17, LONG - 500]) {
      await page.fill('#scrub', String(f));
      await page.dispatchEvent('#scrub', 'input');
      await page.waitForFunction((k) => Number(document.body.dataset.playFrame) === k, f, { timeout: 60000 });
    }
    clearInterval(sampler);
    peak = Math.max(peak, chromiumRss());
    const heap = await page.evaluate(() => (performance.memory ? performance.memory.usedJSHeapSize : null));
    out.long = {
      frames: LONG,
      trc_mb: +(trc.length / 2 ** 20).toFixed(1),
      load_prepare_s: +loadS.toFixed(1),
      invert_s: +invS.toFixed(1),
      invert_frames_per_s: +(LONG / invS).toFixed(1),
      invert_workers: Number(await page.evaluate(() => document.body.dataset.invertWorkers ?? 1)),
      worker_fps_reported: Number(await page.evaluate(() => document.body.dataset.invertFps)),
      rms_median_mm: Number(await page.evaluate(() => document.body.dataset.rmsMedian)),
      peak_pss_mb_all_chromium_processes: +(peak / 2 ** 20).toFixed(0),
      idle_pss_mb_before_loading: +(base / 2 ** 20).toFixed(0),
      peak_renderer_pss_mb: +(peakRenderer / 2 ** 20).toFixed(0),
      by_process_type_at_renderer_peak_mb: Object.fromEntries(
        Object.entries(peakTypes).map(([k, v]) => [k, +(v / 2 ** 20).toFixed(0)]),
      ),
      idle_by_process_type_mb: Object.fromEntries(
        Object.entries(baseTypes).map(([k, v]) => [k, +(v / 2 ** 20).toFixed(0)]),
      ),
      main_thread_js_heap_mb: heap ? +(heap / 2 ** 20).toFixed(0) : null,
      at_renderer_peak: peakProbe,
      at_end: await probe(),
    };
    log(JSON.stringify(out.long));
    await ctx.close();
    // the same recording in one worker (`?segments=1`), timed only: the parallel run's ratio to it
    if (out.long.invert_workers > 1 && process.env.BENCH_LONG_SEQUENTIAL !== '0') {
      log('the same recording in one worker, for the ratio…');
      const c2 = await browser.newContext({ viewport: { width: 1280, height: 800 } });
      const p2 = await c2.newPage();
      await p2.goto(url + '?still&segments=1');
      await p2.waitForFunction(() => document.body.dataset.ready === '1', null, { timeout: 30000 });
      await p2.setInputFiles('#file', path);
      await p2.waitForFunction((n) => Number(document.body.dataset.prepared ?? 0) === n, LONG, { timeout: 300000 });
      const t2 = Date.now();
      await p2.click('#invert');
      await p2.waitForFunction(() => document.body.dataset.invertDone, null, {
        timeout: 3 * 3600 * 1000,
        polling: 5000,
      });
      const seqS = (Date.now() - t2) / 1000;
      const rms1 = Number(await p2.evaluate(() => document.body.dataset.rmsMedian));
      out.parallel_long = {
        frames: LONG,
        workers: out.long.invert_workers,
        segments: out.long.invert_workers,
        frames_per_second: out.long.invert_frames_per_s,
        frames_per_second_sequential: +(LONG / seqS).toFixed(1),
        over_sequential: +(invS / seqS).toFixed(3),
        rms_median_mm: out.long.rms_median_mm,
        rms_median_mm_sequential: rms1,
      };
      log(JSON.stringify(out.parallel_long));
      await c2.close();
    }
    unlinkSync(path);
  }
} finally {
  await browser.close();
  server.close();
}
console.log(JSON.stringify(out));
