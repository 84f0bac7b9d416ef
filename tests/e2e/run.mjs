// End-to-end test in headless Chromium (Debian's, driven by playwright-core): the built site is
// served, the first view must show the face and play the demo, a slider must move the face, and
// nothing may fail. Saves screenshots to target/e2e/. Prints "e2e: N passed, M failed".
import { chromium } from 'playwright-core';
import { mkdirSync, unlinkSync, writeFileSync } from 'node:fs';
import os from 'node:os';
import { fileURLToPath } from 'node:url';
import { longTrc } from '../../scripts/long-trc.mjs';
import { startServer } from '../../scripts/serve.mjs';

const OUT = new URL('../../target/e2e/', import.meta.url);
mkdirSync(OUT, { recursive: true });
const results = [];
async function check(name, fn) {
  const t0 = Date.now();
  try {
    await fn();
    results.push({ name, ok: true });
    console.log(`  ✓ ${name} (${Date.now() - t0} ms)`);
  } catch (e) {
    results.push({ name, ok: false });
    console.log(`  ✗ ${name}: ${e.message}`);
  }
}
const assert = (c, msg) => {
  if (!c) throw new Error(msg);
};

const server = await startServer(0, true);
const url = `http://127.0.0.1:${server.address().port}/`;
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
  args: [
    '--no-sandbox',
    '--disable-gpu',
    '--disable-quic',
    '--no-first-run',
    '--disable-background-networking',
    '--disable-component-update',
    '--disable-sync',
    '--use-angle=swiftshader',
    '--enable-unsafe-swiftshader',
  ],
});
const problems = [];
const shared = { link: '', p2: null, exportSeconds: null };
const sharedDir = process.env.FACEDYN_SHARED ?? fileURLToPath(new URL('../../../shared', import.meta.url));
try {
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  const page = await context.newPage();
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('console', (m) => {
    if (m.type() === 'error') problems.push(`console error: ${m.text()}`);
  });

  let firstViewMs = 0;
  await check('first view: the face loads, the Experiment 1 demo inverts in the worker and plays', async () => {
    const t0 = Date.now();
    await page.goto(url);
    await page.waitForFunction(() => document.body.dataset.ready === '1', null, { timeout: 20000 });
    await page.waitForFunction(() => Number(document.body.dataset.frames ?? 0) >= 1, null, { timeout: 20000 });
    firstViewMs = Date.now() - t0;
    await page.waitForFunction(() => document.body.dataset.invertDone === '36', null, { timeout: 60000 });
    const demoMs = Date.now() - t0;
    const f0 = Number(await page.evaluate(() => document.body.dataset.frames));
    await page.waitForTimeout(500);
    const f1 = Number(await page.evaluate(() => document.body.dataset.frames));
    assert(f1 > f0 + 5, `playback is not running (${f0} → ${f1} frames)`);
    assert((await page.evaluate(() => document.body.dataset.mode)) === 'playback', 'not in playback');
    const rho = Number(await page.evaluate(() => document.body.dataset.meanRhoHeldOut));
    assert(rho > 0.9, `demo held-out mean rho ${rho}`);
    console.log(
      `    first view (page load to first simulated frame on screen): ${firstViewMs} ms; demo inverted and playing after ${demoMs} ms; held-out mean ρ ${rho.toFixed(3)}`,
    );
  });

  await check('the canvas shows a lit face (not a blank frame)', async () => {
    const stats = await page.evaluate(() => {
      const c = document.querySelector('#viewport canvas');
      const tmp = document.createElement('canvas');
      tmp.width = c.width;
      tmp.height = c.height;
      const g = tmp.getContext('2d');
      g.drawImage(c, 0, 0);
      const d = g.getImageData(0, 0, tmp.width, tmp.height).data;
      let skin = 0;
      const n = d.length / 4;
      for (let i = 0; i < d.length; i += 4) if (d[i] > 90 && d[i] > d[i + 2] + 20) skin++;
      return { skin, n };
    });
    assert(stats.skin / stats.n > 0.03, `only ${stats.skin} of ${stats.n} pixels look like skin`);
    await page.screenshot({ path: new URL('demo.png', OUT).pathname });
  });

  await check('muscle explorer: LAO+ZYG raises the lip corner, the jaw slider opens the mouth', async () => {
    await page.click('#sec-explore summary');
    await page.click('#reset');
    await page.waitForTimeout(600);
    const rest = Number(await page.evaluate(() => document.body.dataset.cornerY));
    await page.fill('#ctl-1', '1');
    await page.waitForTimeout(800);
    const up = Number(await page.evaluate(() => document.body.dataset.cornerY));
    assert(up - rest > 1.0, `corner moved ${(up - rest).toFixed(3)} mm (rest ${rest}, now ${up})`);
    const bar = await page.evaluate(() => document.querySelectorAll('.slider .bar span')[1].style.width);
    assert(parseFloat(bar) > 90, `activity bar ${bar}`);
    await page.screenshot({ path: new URL('smile.png', OUT).pathname });
    await page.fill('#ctl-jaw', '15');
    await page.waitForTimeout(800);
    const jaw = await page.textContent('#readout');
    assert(/jaw15\.0°/.test((jaw ?? '').replace(/\s+/g, '')), `readout: ${jaw}`);
    await page.click('#sec-explore summary');
  });

  await check('a bad file gets a clear message and the current work stays', async () => {
    const junk = Buffer.from(Array.from({ length: 3000 }, (_, i) => (i * 2654435761) >>> 24));
    await page.setInputFiles('#file', { name: 'junk.csv', mimeType: 'text/csv', buffer: junk });
    await page.waitForFunction(() => !document.getElementById('error').hidden, null, { timeout: 10000 });
    const msg = await page.textContent('#error');
    assert(/recording: .*byte \d+/.test(msg ?? ''), `message: ${msg}`);
    assert((await page.evaluate(() => document.body.dataset.invertDone)) === '36', 'the demo result was lost');
    const ragged =
      'PathFileType\t4\t(X/Y/Z)\tx.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\nq60\t60\t2\t1\tmm\nFrame#\tTime\tA\t\t\n\t\tX1\tY1\tZ1\n\n1\t0\t1\t2\t3\n';
    await page.setInputFiles('#file', { name: 'bad.trc', mimeType: 'text/plain', buffer: Buffer.from(ragged) });
    await page.waitForFunction(() => /line 3/.test(document.getElementById('error').textContent), null, {
      timeout: 10000,
    });
  });

  await check(
    'a recording that fails to prepare shows its error and nothing of the demo; the app stays usable',
    async () => {
      // two markers: it imports, but three are needed to register it to the face
      const two =
        'PathFileType\t4\t(X/Y/Z)\ttwo.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n60\t60\t3\t2\tmm\nFrame#\tTime\tP\t\t\tQ\t\t\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n1\t0\t1\t2\t3\t40\t2\t3\n2\t0.0167\t1\t2.5\t3\t40\t2\t3\n3\t0.0333\t1\t3\t3\t40\t2\t3\n';
      await page.setInputFiles('#file', { name: 'two.trc', mimeType: 'text/plain', buffer: Buffer.from(two) });
      await page.waitForFunction(() => /^prepare: /.test(document.getElementById('error').textContent ?? ''), null, {
        timeout: 10000,
      });
      const msg = await page.textContent('#error');
      assert(/at least 3/.test(msg ?? ''), `message: ${msg}`);
      const d = await page.evaluate(() => ({ ...document.body.dataset }));
      assert(
        d.prepared === undefined && d.invertDone === undefined && d.rmsMedian === undefined,
        `stale values shown: ${JSON.stringify(d)}`,
      );
      const rows = await page.$$eval('#corr tbody tr td:first-child', (s) => s.map((x) => x.textContent));
      assert(rows.length === 0, `the correspondence table still lists ${rows.slice(0, 4)}`);
      assert(await page.isDisabled('#invert'), 'Invert is enabled with nothing prepared');
      assert(!/n0|n37/.test((await page.textContent('#results')) ?? ''), 'the demo results are still shown');
    },
  );

  const jawTrc = new URL('../../../shared/data/animface/JawMoCap.trc', import.meta.url).pathname;
  async function loadJawMoCap(p, frames = 300) {
    await p.setInputFiles('#file', jawTrc);
    await p.waitForFunction(() => Number(document.body.dataset.prepared ?? 0) === 1590, null, { timeout: 30000 });
    await p.fill('#last', String(frames - 1));
    await p.selectOption('#held', ['Mouth_UpR1', 'Mouth_DownR', 'Chin_R2']);
    // wait for this preparation, not the automatic one after the import (both may have the same frames)
    await p.evaluate(() => delete document.body.dataset.prepared);
    await p.click('#prepare');
    await p.waitForFunction((n) => Number(document.body.dataset.prepared ?? 0) === n, frames, { timeout: 30000 });
  }

  await check(
    'JawMoCap (first 300 frames, head and jaw found in the data) inverts in the browser to the end',
    async () => {
      await loadJawMoCap(page);
      const head = await page.$$eval('#head option:checked', (o) => o.map((x) => x.value));
      assert(head.length >= 3 && !head.some((n) => /^(Mouth|Chin)/.test(n)), `head markers ${head}`);
      const jaw = await page.$$eval('#jaw option:checked', (o) => o.map((x) => x.value));
      assert(jaw.includes('Chin'), `jaw markers ${jaw}`);
      // three chin markers: the jaw turns, protrudes and shifts sideways (3 DOF)
      assert((await page.evaluate(() => document.body.dataset.jawDof)) === '3', 'the jaw is not 3-DOF');
      const chosen = (await page.textContent('#setup-chosen')) ?? '';
      assert(/found in the data/.test(chosen) && /rest frame: \d+/.test(chosen), `the setup shown: ${chosen}`);
      const roles = await page.$$eval('#corr select', (s) => s.map((x) => x.value));
      const names = await page.$$eval('#corr tbody tr td:first-child', (s) => s.map((x) => x.textContent));
      const tracked = names.filter((n, i) => roles[i] === 'tracked');
      assert(
        ['Mouth_Up', 'Mouth_Down', 'Mouth_Lend', 'Mouth_Rend', 'Chin'].every((n) => tracked.includes(n)),
        `tracked: ${tracked}`,
      );
      // the filter box: words of the name and role, all of them
      await page.fill('#corr-filter', 'mouth tracked');
      const shown = await page.$$eval('#corr tbody tr:not([hidden]) td:first-child', (s) =>
        s.map((x) => x.textContent),
      );
      assert(shown.length > 0 && shown.every((n) => /^Mouth/.test(n) && tracked.includes(n)), `filtered: ${shown}`);
      await page.fill('#corr-filter', '');
      const t0 = Date.now();
      await page.click('#invert');
      await page.waitForFunction(() => Number(document.body.dataset.progressDone ?? 0) >= 20, null, { timeout: 60000 });
      const p0 = Date.now();
      await page.evaluate(() => 1 + 1);
      const pingMs = Date.now() - p0;
      assert(pingMs < 250, `the page took ${pingMs} ms to answer while inverting`);
      await page.waitForFunction(() => document.body.dataset.invertDone === '300', null, { timeout: 180000 });
      const s = (Date.now() - t0) / 1000;
      const fps = await page.evaluate(() => document.body.dataset.invertFps);
      const rms = Number(await page.evaluate(() => document.body.dataset.rmsMedian));
      const rho = await page.evaluate(() => document.body.dataset.meanRhoHeldOut);
      const rows = await page.$$eval('#results table', (t) => t.length);
      assert(rows >= 3, 'result tables missing');
      assert(rms > 0 && rms < 3, `RMS median ${rms} mm`);
      const jawLine = (await page.textContent('#results')) ?? '';
      assert(
        /jaw: .*protrusion .* mm, sideways .* mm/.test(jawLine),
        `the results do not show the jaw's translation: ${jawLine.slice(0, 200)}`,
      );
      console.log(
        `    JawMoCap 300 frames: ${s.toFixed(1)} s wall, ${fps} frames/s in the worker, RMS median ${rms.toFixed(3)} mm, held-out mean ρ ${Number(rho).toFixed(3)}; page answered in ${pingMs} ms while inverting`,
      );
      await page.screenshot({ path: new URL('jawmocap.png', OUT).pathname });
    },
  );

  await check(
    'the face adapted to the talker is inverted and replayed, and the toggle replays it on the default face',
    async () => {
      const prepareAgain = async () => {
        await page.evaluate(() => delete document.body.dataset.prepared);
        await page.click('#prepare');
        await page.waitForFunction(() => Number(document.body.dataset.prepared ?? 0) === 300, null, { timeout: 30000 });
      };
      assert(await page.isDisabled('#show-generic'), 'the default-face toggle is enabled on the default face');
      await page.check('#adapt');
      await prepareAgain();
      const steps = (await page.textContent('#prepare-report')) ?? '';
      assert(/model adapted to the talker/.test(steps), 'no adaptation step in the report');
      assert(!(await page.isDisabled('#show-generic')), 'the toggle stays disabled on the adapted face');
      await page.click('#invert');
      await page.waitForFunction(() => document.body.dataset.invertDone === '300', null, { timeout: 120000 });
      const talker = await page.evaluate(() => window.facedynPositionsAt(150));
      await page.check('#show-generic');
      const generic = await page.evaluate(() => window.facedynPositionsAt(150));
      await page.uncheck('#show-generic');
      const back = await page.evaluate(() => window.facedynPositionsAt(150));
      let d = 0;
      for (let v = 0; v < talker.length / 3; v++)
        d += Math.hypot(
          talker[3 * v] - generic[3 * v],
          talker[3 * v + 1] - generic[3 * v + 1],
          talker[3 * v + 2] - generic[3 * v + 2],
        );
      d = (d / (talker.length / 3)) * 1000;
      assert(d > 1, `the default face is only ${d.toFixed(3)} mm from the talker's at frame 150`);
      assert(
        back.every((x, i) => x === talker[i]),
        "back on the talker's face, frame 150 is not the same",
      );
      const rms = Number(await page.evaluate(() => document.body.dataset.rmsMedian));
      console.log(
        `    adapted: RMS median ${rms.toFixed(3)} mm (300 frames); frame 150 replayed on the default face is ${d.toFixed(2)} mm from the talker's (mean over nodes)`,
      );
      // the link carries the talker's face: a fresh context rebuilds it and replays bit for bit, and the
      // stimulus panel there offers the default face (the same commands on another face)
      await page.evaluate(() => (document.getElementById('sec-stimulus').open = true));
      assert(
        (await page.inputValue('#stim-face')) === 'talker' && !(await page.isDisabled('#stim-face')),
        "the stimulus panel does not offer the talker's face",
      );
      await page.evaluate(() => delete document.body.dataset.link);
      await page.click('#copy-link');
      await page.waitForFunction(() => !!document.body.dataset.link, null, { timeout: 5000 });
      const faceLink = await page.evaluate(() => document.body.dataset.link);
      const a = await page.evaluate(() => window.facedynPositionsAt(150));
      const ctxF = await browser.newContext({ viewport: { width: 800, height: 600 } });
      const pf = await ctxF.newPage();
      pf.on('pageerror', (e) => problems.push(`page error (face link): ${e.message}`));
      await pf.goto(faceLink);
      await pf.waitForFunction(() => document.body.dataset.stimulus === '300', null, { timeout: 30000 });
      const b = await pf.evaluate(() => window.facedynPositionsAt(150));
      let diff = 0;
      for (let i = 0; i < a.length; i++) if (a[i] !== b[i]) diff++;
      assert(
        a.length === b.length && diff === 0,
        `the talker's face from the link: ${diff} of ${a.length} coordinates differ at frame 150`,
      );
      assert(
        (await pf.inputValue('#stim-face')) === 'talker' && !(await pf.isDisabled('#stim-face')),
        "the link's page does not offer its talker's face",
      );
      await pf.evaluate(() => (document.getElementById('sec-stimulus').open = true));
      await pf.selectOption('#stim-face', 'default');
      const c = await pf.evaluate(() => window.facedynPositionsAt(150));
      let dc = 0;
      for (let v = 0; v < b.length / 3; v++)
        dc += Math.hypot(b[3 * v] - c[3 * v], b[3 * v + 1] - c[3 * v + 1], b[3 * v + 2] - c[3 * v + 2]);
      dc = (dc / (b.length / 3)) * 1000;
      assert(
        dc > 1 && (await pf.isChecked('#show-generic')),
        `the link's commands on the default face are only ${dc.toFixed(3)} mm from the talker's`,
      );
      console.log(
        `    the talker's face travels in the link (${faceLink.length} characters): 0 of ${a.length} coordinates differ at frame 150; on the default face there ${dc.toFixed(2)} mm away`,
      );
      // the embeddable player rebuilds the talker's face too
      await pf.goto(faceLink.replace('/#', '/embed.html#'));
      await pf.waitForFunction(() => document.body.dataset.playerReady === '300', null, { timeout: 30000 });
      await ctxF.close();
      await page.evaluate(() => (document.getElementById('sec-stimulus').open = false));
      await page.uncheck('#adapt');
      await prepareAgain();
      assert(await page.isDisabled('#show-generic'), 'the toggle stays enabled after preparing without adaptation');
    },
  );

  await check(
    'a marker is re-corresponded by clicking the face, its mirror marker is offered the mirror node, a marker is picked in 3-D',
    async () => {
      const rowIdx = await page.$$eval('#corr tbody tr td:first-child', (s) =>
        s.findIndex((x) => x.textContent === 'Mouth_Up'),
      );
      await page.click(`#corr tbody tr:nth-child(${rowIdx + 1}) button:text("pick")`);
      const box = await page.locator('#viewport canvas').boundingBox();
      await page.mouse.click(box.x + box.width * 0.5, box.y + box.height * 0.55);
      await page.waitForFunction((i) => /→ node \d+/.test(document.getElementById('status').textContent), rowIdx, {
        timeout: 5000,
      });
      const status = await page.textContent('#status');
      assert(/Mouth_Up → node \d+/.test(status), status);
      // a marker off the midline: its mirror marker is offered the mirror node
      const lend = await page.$$eval('#corr tbody tr td:first-child', (s) =>
        s.findIndex((x) => x.textContent === 'Mouth_Lend'),
      );
      await page.click(`#corr tbody tr:nth-child(${lend + 1}) button:text("pick")`);
      await page.mouse.click(box.x + box.width * 0.56, box.y + box.height * 0.6);
      await page.waitForSelector('#mirror-offer:not([hidden])', { timeout: 5000 });
      const offer = await page.textContent('#mirror-offer');
      assert(/Also set Mouth_Rend → node \d+ \(the mirror of Mouth_Lend → \d+\)/.test(offer), offer);
      await page.click('#mirror-yes');
      await page.waitForFunction(
        () => /Mouth_Rend → node \d+ \(mirror\)/.test(document.getElementById('status').textContent),
        null,
        { timeout: 5000 },
      );
      console.log(`    mirror offer: ${offer.replace(/ yes no$/, '')}`);
      // a marker clicked in 3-D is selected (scan the face until a click lands on one), then the face sets its node
      let picked = null;
      for (let y = 0.3; y <= 0.8 && !picked; y += 0.02) {
        for (let x = 0.3; x <= 0.7 && !picked; x += 0.02) {
          await page.mouse.click(box.x + box.width * x, box.y + box.height * y);
          const st = (await page.textContent('#status')) ?? '';
          if (/selected: click the face/.test(st)) picked = st;
        }
      }
      assert(picked, 'no click on the face selected a marker');
      const name = picked.split(' (')[0];
      const sel = await page.$$eval('#corr tbody tr.sel td:first-child', (s) => s.map((x) => x.textContent));
      assert(sel.length === 1 && sel[0] === name, `the table selects ${sel}, the status says ${name}`);
      // unselect it with its row's button (the face click that would follow is tested above)
      await page.click('#corr tbody tr.sel button:text("click face…")');
      assert((await page.$$eval('#corr tbody tr.sel', (r) => r.length)) === 0, 'still selected');
      console.log(`    3-D pick: ${picked}`);
    },
  );

  await check('stimulus link: a fresh browser context replays it bit for bit', async () => {
    await page.waitForSelector('#invert:not([disabled])', { timeout: 60000 });
    await page.click('#invert');
    const started = await page.evaluate(() => document.body.dataset.invertDone);
    assert(
      started === '',
      `the inversion did not start: ${await page.textContent('#error')} / ${await page.textContent('#status')}`,
    );
    await page.waitForFunction(() => document.body.dataset.invertDone === '300', null, { timeout: 180000 });
    await page.click('#sec-stimulus summary');
    await page.fill('#cmd-scale', '0.8');
    await page.dispatchEvent('#cmd-scale', 'change');
    await page.fill('#bg-color', '#204060');
    await page.selectOption('#dot-region', 'lips');
    await page.click('#copy-link');
    await page.waitForFunction(() => !!document.body.dataset.link, null, { timeout: 5000 });
    const link = await page.evaluate(() => document.body.dataset.link);
    shared.link = link;
    const a = await page.evaluate(() => window.facedynPositionsAt(150));
    const ctx2 = await browser.newContext({ viewport: { width: 1000, height: 700 }, acceptDownloads: true });
    const p2 = await ctx2.newPage();
    p2.on('pageerror', (e) => problems.push(`page error (link): ${e.message}`));
    await p2.goto(link);
    await p2.waitForFunction(() => document.body.dataset.stimulus === '300', null, { timeout: 30000 });
    const b = await p2.evaluate(() => window.facedynPositionsAt(150));
    const bg = await p2.inputValue('#bg-color');
    assert(bg === '#204060', `the link's background came back as ${bg}`);
    const region = await p2.inputValue('#dot-region');
    assert(region === 'lips', `the link's dot region came back as ${region}`);
    assert(a.length === b.length && a.length > 1000, `lengths ${a.length} ${b.length}`);
    let diff = 0;
    for (let i = 0; i < a.length; i++) if (a[i] !== b[i]) diff++;
    assert(diff === 0, `${diff} of ${a.length} coordinates differ`);
    console.log(
      `    stimulus link: ${link.length} characters for 300 frames (5 s); 0 of ${a.length} coordinates differ at frame 150`,
    );
    // the stimulus as a video (MediaRecorder, WebM, at the data rate)
    await p2.evaluate(() => (document.getElementById('sec-stimulus').open = true));
    const [dl] = await Promise.all([p2.waitForEvent('download', { timeout: 60000 }), p2.click('#video')]);
    const path = await dl.path();
    const { statSync } = await import('node:fs');
    const size = statSync(path).size;
    assert(/\.webm$/.test(dl.suggestedFilename()) && size > 10000, `video ${dl.suggestedFilename()} ${size} bytes`);
    console.log(`    video: ${dl.suggestedFilename()}, ${(size / 1024).toFixed(0)} KB for 5 s`);
    shared.p2 = p2; // closed by the export check that follows
    shared.ctx2 = ctx2;
  });

  await check(
    'frame-exact export: the 300-frame stimulus at 60 fps has exactly 300 frames and its audio starts at the offset; a 2 × 2 set exports a manifest whose links replay',
    async () => {
      const p2 = shared.p2;
      assert(p2, 'no stimulus page from the check before');
      // the first page is done with (nothing below uses it): its playback loop would share the two cores
      // and the software renderer with the export and make its timing the machine's, not the export's
      await page.goto('about:blank');
      // a 1 s tone as the speech audio, 100 ms late
      const { writeFileSync, readFileSync } = await import('node:fs');
      const rate = 48000,
        n = rate,
        wav = Buffer.alloc(44 + 2 * n);
      wav.write('RIFF', 0);
      wav.writeUInt32LE(36 + 2 * n, 4);
      wav.write('WAVEfmt ', 8);
      wav.writeUInt32LE(16, 16);
      wav.writeUInt16LE(1, 20);
      wav.writeUInt16LE(1, 22);
      wav.writeUInt32LE(rate, 24);
      wav.writeUInt32LE(2 * rate, 28);
      wav.writeUInt16LE(2, 32);
      wav.writeUInt16LE(16, 34);
      wav.write('data', 36);
      wav.writeUInt32LE(2 * n, 40);
      for (let i = 0; i < n; i++)
        wav.writeInt16LE(Math.round(8000 * Math.sin((2 * Math.PI * 440 * i) / rate)), 44 + 2 * i);
      const tone = new URL('tone.wav', OUT).pathname;
      writeFileSync(tone, wav);
      await p2.setInputFiles('#audio', tone);
      await p2.fill('#audio-offset', '0.1');
      await p2.selectOption('#export-fps', '60');
      await p2.selectOption('#export-size', '640x480');
      const t0 = Date.now();
      const downloads = [];
      p2.on('download', (d) => downloads.push(d));
      await p2.click('#export-video');
      await p2.waitForFunction(
        () => document.body.dataset.exportFrames === '300' || !!document.body.dataset.lastError,
        null,
        { timeout: 120000 },
      );
      const err = await p2.evaluate(() => document.body.dataset.lastError);
      assert(!err, `export: ${err}`);
      const secs = (Date.now() - t0) / 1000;
      for (let i = 0; i < 50 && downloads.length < 2; i++) await new Promise((r) => setTimeout(r, 100));
      const vid = downloads.find((d) => /\.(mp4|webm)$/.test(d.suggestedFilename()));
      const csv = downloads.find((d) => /timing\.csv$/.test(d.suggestedFilename()));
      assert(vid && csv, `downloads ${downloads.map((d) => d.suggestedFilename())}`);
      // counted by an independent reader: mediabunny's demuxer, in Node
      const { Input, ALL_FORMATS, BufferSource, EncodedPacketSink } = await import('mediabunny');
      const input = new Input({ source: new BufferSource(readFileSync(await vid.path())), formats: ALL_FORMATS });
      const vt = await input.getPrimaryVideoTrack();
      let frames = 0;
      for await (const _ of new EncodedPacketSink(vt).packets()) frames++;
      const at = await input.getPrimaryAudioTrack();
      assert(at, 'no audio track');
      const first = await new EncodedPacketSink(at).getFirstPacket();
      // the first packet carries the codec's priming samples, which a decoder drops: Opus' pre-skip
      // (OpusHead bytes 10–11, at 48 kHz); the sound starts after them
      const cfg = await at.getDecoderConfig();
      const d = cfg?.description;
      const head = !d
        ? null
        : d instanceof ArrayBuffer
          ? new Uint8Array(d)
          : new Uint8Array(d.buffer, d.byteOffset, d.byteLength);
      assert(
        !head || String.fromCharCode(...head.slice(0, 8)) === 'OpusHead' || at.codec !== 'opus',
        'an Opus track without its OpusHead',
      );
      const preSkip = at.codec === 'opus' && head && head.length >= 12 ? (head[10] | (head[11] << 8)) / 48000 : 0;
      const audioStart = first.timestamp + preSkip;
      const rows = readFileSync(await csv.path(), 'utf8')
        .trim()
        .split('\n');
      const codec = await p2.evaluate(() => document.body.dataset.exportCodec);
      console.log(
        `    export: ${vid.suggestedFilename()} (${codec}), ${frames} video frames, audio from ${(audioStart * 1000).toFixed(2)} ms (first packet ${(first.timestamp * 1000).toFixed(2)} ms + priming ${(preSkip * 1000).toFixed(2)} ms), ${rows.length - 1} timing rows; ${secs.toFixed(1)} s for 5 s of stimulus (${(secs / 5).toFixed(2)} × real time)`,
      );
      assert(frames === 300, `${frames} frames in the video`);
      assert(
        vt.codedWidth === 640 && vt.codedHeight === 480,
        `the video is ${vt.codedWidth} × ${vt.codedHeight}, not the 640 × 480 chosen`,
      );
      assert(
        rows.length === 301 && rows[1] === '0,0.000000,0' && rows[300].startsWith('299,'),
        `timing CSV ${rows.length} lines`,
      );
      assert(Math.abs(audioStart - 0.1) <= 0.001, `the audio starts at ${audioStart} s, not 0.1 s`);
      shared.exportSeconds = secs;
      // a 2 × 2 stimulus set: a manifest whose links replay what its rows say
      await p2.fill('#set-scales', '1, 0.5');
      await p2.fill('#set-views', 'face, points');
      await p2.fill('#set-offsets', '0');
      const [man] = await Promise.all([p2.waitForEvent('download', { timeout: 10000 }), p2.click('#export-set')]);
      const lines = readFileSync(await man.path(), 'utf8')
        .trim()
        .split('\n');
      assert(
        lines.length === 5 &&
          lines[0] === 'file,link,command_scale,view,audio_offset_ms,duration_s,frames,face,head_motion',
        `manifest: ${lines.length} lines, ${lines[0]}`,
      );
      const last = lines[4].split(',');
      assert(
        last[2] === '0.5' && last[3] === 'points' && last[6] === '300',
        `row 4: ${lines[4].slice(0, 40)}… ${last.slice(2).join(',')}`,
      );
      const p3 = await shared.ctx2.newPage();
      await p3.goto(last[1]);
      await p3.waitForFunction(() => document.body.dataset.stimulus === '300', null, { timeout: 30000 });
      const [cs, vm] = [await p3.inputValue('#cmd-scale'), await p3.inputValue('#view-mode')];
      assert(cs === '0.5' && vm === 'points', `row 4's link opens with scale ${cs}, view ${vm}`);
      console.log(`    stimulus set: 4 stimuli in the manifest; row 4's link opens at command scale ${cs}, ${vm}`);
      await shared.ctx2.close();
    },
  );

  await check(
    'the embeddable player, framed by a page of another origin, speaks Player.js: ready, getDuration, play to ended',
    async () => {
      assert(shared.link.includes('#s='), 'no stimulus link from the check before');
      const embedUrl = `${url}embed.html${shared.link.slice(shared.link.indexOf('#'))}`;
      // the parent: another origin (another port), a few lines of the Player.js player side
      const parentHtml = `<!doctype html><body><iframe id="f" src="${embedUrl}" width="320" height="240"></iframe><script>
      window.log = [];
      const f = document.getElementById('f');
      const call = (method, value, listener) => f.contentWindow.postMessage(JSON.stringify({ context: 'player.js', method, value, listener }), '*');
      window.addEventListener('message', (e) => { try { window.log.push(JSON.parse(e.data)); } catch { window.log.push({ bad: String(e.data) }); } });
      f.addEventListener('load', () => { for (const ev of ['ready', 'play', 'ended']) call('addEventListener', ev, ev); });
      window.call = call;
    </script></body>`;
      const { createServer } = await import('node:http');
      const other = createServer((req, res) => res.writeHead(200, { 'content-type': 'text/html' }).end(parentHtml));
      await new Promise((r) => other.listen(0, '127.0.0.1', r));
      try {
        const pp = await context.newPage();
        pp.on('pageerror', (e) => problems.push(`page error (embed parent): ${e.message}`));
        await pp.goto(`http://localhost:${other.address().port}/`);
        const events = (name) => pp.evaluate((n) => window.log.filter((m) => m.event === n), name);
        await pp.waitForFunction(() => window.log.some((m) => m.event === 'ready'), null, { timeout: 30000 });
        const ready = (await events('ready'))[0];
        assert(ready.context === 'player.js' && ready.value.methods.includes('getDuration'), JSON.stringify(ready));
        // malformed calls are ignored: no answer, no error
        await pp.evaluate(() => {
          window.call('getDuration', undefined, 7);
          window.call('nope');
          window.call('setCurrentTime', 'x');
        });
        await pp.waitForFunction(() => window.log.some((m) => m.event === 'getDuration'), null, { timeout: 5000 });
        const d = (await events('getDuration'))[0];
        assert(
          Math.abs(d.value - 5) < 1e-9 && d.listener === 7,
          `getDuration answered ${JSON.stringify(d)} (the stimulus is 300 frames at 60 Hz)`,
        );
        await pp.evaluate(() => window.call('play'));
        await pp.waitForFunction(() => window.log.some((m) => m.event === 'ended'), null, { timeout: 60000 });
        assert((await events('play')).length === 1, 'one play event');
        await pp.evaluate(() => window.call('getCurrentTime', undefined, 't'));
        await pp.waitForFunction(() => window.log.some((m) => m.event === 'getCurrentTime'), null, { timeout: 5000 });
        const t = (await events('getCurrentTime'))[0];
        assert(t.value > 4.9, `at the end the time is ${t.value} s`);
        const frame = pp.frames().find((f) => f.url().includes('embed.html'));
        const shown = await frame.evaluate(() => [
          document.body.dataset.playerReady,
          document.body.dataset.playerEnded,
        ]);
        assert(shown[0] === '300' && shown[1] === '1', `embed dataset ${shown}`);
        console.log(
          `    embedded player: ready with ${shown[0]} frames, getDuration ${d.value} s, played to ended (time ${t.value.toFixed(3)} s)`,
        );
        await pp.close();
      } finally {
        other.close();
      }
    },
  );

  await check(
    'the example jsPsych experiment runs its three trials (amplitude 1 / 0.5, audio ±100 ms) to the data table',
    async () => {
      const pe = await context.newPage();
      pe.on('pageerror', (e) => problems.push(`page error (experiment): ${e.message}`));
      await pe.goto(`${url}example-experiment.html`);
      // answer F in the first trial once its face is playing
      await pe.waitForFunction(() => !!document.querySelector('iframe'), null, { timeout: 30000 });
      const player = await (await pe.waitForSelector('iframe')).contentFrame();
      await player.waitForFunction(() => Number(document.body.dataset.playerFrame ?? 0) > 10, null, { timeout: 30000 });
      await pe.keyboard.press('f');
      await pe.waitForFunction(() => document.body.dataset.experimentDone === '3', null, { timeout: 90000 });
      const rows = await pe.$$eval('#experiment-data tbody tr', (trs) =>
        trs.map((tr) => Array.from(tr.children).map((td) => td.textContent)),
      );
      const head = await pe.$$eval('#experiment-data thead th', (th) => th.map((x) => x.textContent));
      const col = (r, name) => r[head.indexOf(name)];
      assert(rows.length === 3, `${rows.length} rows`);
      assert(
        rows.map((r) => col(r, 'amplitude')).join() === '1,0.5,1' &&
          rows.map((r) => col(r, 'audio_offset_ms')).join() === '0,100,-100',
        JSON.stringify(rows),
      );
      assert(
        rows.every((r) => col(r, 'ended') === 'true' && Math.abs(Number(col(r, 'duration_s')) - 1.5) < 1e-9),
        JSON.stringify(rows),
      );
      assert(
        col(rows[0], 'response') === 'f' && Number(col(rows[0], 'rt')) > 0,
        `first trial: response ${col(rows[0], 'response')}, rt ${col(rows[0], 'rt')}`,
      );
      console.log(
        `    example experiment: 3 trials; trial 1 answered F at ${col(rows[0], 'rt')} ms after its first frame; audio played: ${rows.map((r) => col(r, 'audio_played')).join(', ')}`,
      );
      await pe.screenshot({ path: new URL('example-experiment.png', OUT).pathname });
      await pe.close();
    },
  );

  await check(
    'a take without jaw markers (JawMoCap without its chin markers): the inversion solves the jaw beside the commands, in segments, and the playback opens the mouth',
    async () => {
      const ctx8 = await browser.newContext({ viewport: { width: 1000, height: 700 } });
      const p8 = await ctx8.newPage();
      p8.on('pageerror', (e) => problems.push(`page error (no jaw markers): ${e.message}`));
      await p8.goto(url + '?fresh');
      await p8.waitForFunction(
        () => document.body.dataset.ready === '1' || Number(document.body.dataset.progressDone ?? 0) > 0,
        null,
        { timeout: 60000 },
      );
      // the Chin* columns taken out of the TRC: nothing below the lower lip rides with the jaw
      const lines = (await import('node:fs')).readFileSync(jawTrc, 'utf8').split('\n');
      const names = lines[3]
        .split('\t')
        .slice(2)
        .filter((n) => n.trim() !== '');
      const keep = names
        .map((n, i) => [n, i])
        .filter(([n]) => !n.startsWith('Chin'))
        .map(([, i]) => i);
      const hdr = lines[2].split('\t');
      hdr[3] = String(keep.length);
      const out = [
        lines[0],
        lines[1],
        hdr.join('\t'),
        ['Frame#', 'Time', ...keep.flatMap((i) => [names[i], '', ''])].join('\t'),
        ['', '', ...keep.flatMap((_, j) => [`X${j + 1}`, `Y${j + 1}`, `Z${j + 1}`])].join('\t'),
      ];
      for (const l of lines.slice(5))
        if (l.trim())
          out.push(
            [...l.split('\t').slice(0, 2), ...keep.flatMap((i) => l.split('\t').slice(2 + 3 * i, 5 + 3 * i))].join(
              '\t',
            ),
          );
      const path = `${os.tmpdir()}/facedyn-e2e-nojaw.trc`;
      writeFileSync(path, out.join('\n') + '\n');
      await p8.setInputFiles('#file', path);
      await p8.waitForFunction(() => Number(document.body.dataset.prepared ?? 0) === 1590, null, { timeout: 60000 });
      const chosen = (await p8.textContent('#setup-chosen')) ?? '';
      assert(/no jaw markers found — the inversion solves the jaw/.test(chosen), `the setup shown: ${chosen}`);
      await p8.click('#invert');
      await p8.waitForFunction(() => document.body.dataset.invertDone === '1590', null, { timeout: 300000 });
      const workers = Number(await p8.evaluate(() => document.body.dataset.invertWorkers));
      const rms = Number(await p8.evaluate(() => document.body.dataset.rmsMedian));
      // the lower lip (MediaPipe 17) at the take's wide openings, against frame 0: the mouth opens with
      // the solved jaw (kept shut, the lip moves a few mm at most)
      const lip = async (f) => (await p8.evaluate((f) => window.facedynPositionsAt(f), f))[3 * 17 + 1];
      const y0 = await lip(0);
      let drop = 0;
      for (const f of [350, 400, 450, 600, 650, 950]) drop = Math.max(drop, (y0 - (await lip(f))) * 1000);
      assert(drop > 8, `the lower lip drops by at most ${drop.toFixed(1)} mm`);
      assert(rms > 0 && rms < 2, `RMS median ${rms} mm`);
      const res = (await p8.textContent('#results')) ?? '';
      assert(
        /jaw: .*solved by the inversion beside the commands/.test(res),
        `the results do not say the jaw was solved: ${res.slice(0, 200)}`,
      );
      console.log(
        `    no jaw markers: solved in ${workers} worker(s), RMS median ${rms.toFixed(3)} mm, the lower lip drops ${drop.toFixed(1)} mm at the wide openings`,
      );
      await ctx8.close();
    },
  );

  await check('a tampered link gets a clear message and the app still starts', async () => {
    const ctx3 = await browser.newContext();
    const p3 = await ctx3.newPage();
    await p3.goto(url + '#s=1.eJzLSM3JyVcozy_KSQEAGgQEXQ');
    await p3.waitForFunction(
      () => document.body.dataset.ready === '1' && document.body.dataset.linkError === '1',
      null,
      { timeout: 20000 },
    );
    const msg = await p3.textContent('#error');
    assert(/stimulus link: /.test(msg ?? ''), msg);
    await p3.waitForFunction(() => document.body.dataset.invertDone === '36', null, { timeout: 60000 });
    await ctx3.close();
  });

  await check(
    "another lab's take (markers M01…M41, Z up, the head swaying, the mouth open in frame 0, 1300 frames) prepares with no hand work and inverts in segments at once on every core",
    async () => {
      const ctx6 = await browser.newContext({ viewport: { width: 1000, height: 700 }, acceptDownloads: true });
      const p6 = await ctx6.newPage();
      p6.on('pageerror', (e) => problems.push(`page error (foreign take): ${e.message}`));
      await p6.goto(url + '?fresh');
      // the demo first, so that switching to the take must drop everything of it
      await p6.waitForFunction(() => Number(document.body.dataset.progressDone ?? 0) > 3, null, { timeout: 60000 });
      const frames = 1300;
      const path = `${os.tmpdir()}/facedyn-e2e-foreign-${frames}.trc`;
      writeFileSync(path, longTrc(sharedDir, frames, { foreign: true, moving: true }));
      await p6.setInputFiles('#file', path);
      await p6.waitForFunction((n) => Number(document.body.dataset.prepared ?? 0) === n, frames, { timeout: 60000 });
      const names = await p6.$$eval('#corr tbody tr td:first-child', (s) => s.map((x) => x.textContent));
      assert(
        names.length === 41 && names.every((n) => /^M\d\d$/.test(n ?? '')),
        `the table shows ${names.slice(0, 5)}…`,
      );
      const head = await p6.$$eval('#head option:checked', (o) => o.map((x) => x.value));
      assert(head.length >= 3, `head markers ${head}`);
      const dsBefore = await p6.evaluate(() => ({ ...document.body.dataset }));
      assert(
        !dsBefore.invertDone && !dsBefore.rmsMedian,
        `a value of the demo is still shown: ${JSON.stringify(dsBefore)}`,
      );
      const t0 = Date.now();
      await p6.click('#invert');
      await p6.waitForFunction((n) => document.body.dataset.invertDone === String(n), frames, { timeout: 300000 });
      const s = (Date.now() - t0) / 1000;
      const cores = await p6.evaluate(() => navigator.hardwareConcurrency);
      const workers = Number(await p6.evaluate(() => document.body.dataset.invertWorkers));
      assert(cores < 2 || workers >= 2, `${workers} worker(s) on ${cores} cores`);
      const rms = Number(await p6.evaluate(() => document.body.dataset.rmsMedian));
      assert(rms > 0 && rms <= 2, `RMS median ${rms} mm`);
      // the frames past the first segment play and seek
      await p6.fill('#scrub', String(frames - 1));
      await p6.dispatchEvent('#scrub', 'input');
      await p6.waitForFunction((k) => Number(document.body.dataset.playFrame) === k, frames - 1, { timeout: 60000 });
      console.log(
        `    foreign take, ${frames} frames: ${s.toFixed(1)} s wall in ${workers} workers (${cores} cores), RMS median ${rms.toFixed(3)} mm`,
      );
      // the head's own motion (a ±10° sway about the vertical, period 180 frames) re-applied to the
      // stimulus: the face turns by the sway between frames 45 and 135, and the link carries it
      const poseAtFrame = async (pg, k) => {
        if ((await pg.textContent('#play')) === '❚❚') await pg.click('#play');
        await pg.evaluate((k) => {
          const e = document.getElementById('scrub');
          e.value = String(k);
          e.dispatchEvent(new Event('input'));
        }, k);
        await pg.waitForFunction(
          (k) => Number(document.body.dataset.playFrame) === k && !!document.body.dataset.headPose,
          k,
          { timeout: 30000 },
        );
        return (await pg.evaluate(() => document.body.dataset.headPose)).split(',').map(Number);
      };
      await p6.evaluate(() => (document.getElementById('sec-stimulus').open = true));
      assert(!(await p6.isDisabled('#stim-head')), 'the head-motion choice is disabled on a take whose head moved');
      await p6.check('#stim-head');
      await p6.click('#copy-link');
      await p6.waitForFunction(() => !!document.body.dataset.link, null, { timeout: 5000 });
      const headLink = await p6.evaluate(() => document.body.dataset.link);
      const [q1, q2] = [await poseAtFrame(p6, 45), await poseAtFrame(p6, 135)];
      const turn =
        (2 * Math.acos(Math.min(1, Math.abs(q1[0] * q2[0] + q1[1] * q2[1] + q1[2] * q2[2] + q1[3] * q2[3]))) * 180) /
        Math.PI;
      assert(
        turn > 17 && turn < 23,
        `the re-applied head turns ${turn.toFixed(2)}° between frames 45 and 135 (the sway: 20°)`,
      );
      await p6.screenshot({ path: new URL('head-motion.png', OUT).pathname });
      const p7 = await ctx6.newPage();
      await p7.goto(headLink);
      await p7.waitForFunction((n) => document.body.dataset.stimulus === String(n), frames, { timeout: 30000 });
      assert(await p7.isChecked('#stim-head'), 'the link does not re-apply the head motion');
      const q1b = await poseAtFrame(p7, 45);
      assert(
        q1b.every((v, i) => v === q1[i]),
        `the link's head pose at frame 45 is ${q1b}, the app's ${q1}`,
      );
      // a set that crosses head motion on and off (and refuses a talker's face the take has not)
      await p6.fill('#set-scales', '1');
      await p6.fill('#set-views', 'face');
      await p6.fill('#set-faces', 'talker');
      await p6.fill('#set-heads', 'on, off');
      await p6.click('#export-set');
      assert(
        /no talker's face/.test((await p6.textContent('#error')) ?? ''),
        `faces: talker on a take not adapted: ${await p6.textContent('#error')}`,
      );
      await p6.fill('#set-faces', 'default');
      const [man] = await Promise.all([p6.waitForEvent('download', { timeout: 10000 }), p6.click('#export-set')]);
      const { readFileSync: rf } = await import('node:fs');
      const rowsH = rf(await man.path(), 'utf8')
        .trim()
        .split('\n')
        .slice(1)
        .map((l) => l.split(','));
      assert(
        rowsH.length === 2 &&
          rowsH[0][8] === 'on' &&
          rowsH[1][8] === 'off' &&
          rowsH.every((r) => r[7] === 'default') &&
          rowsH[0][1].length > rowsH[1][1].length,
        `the head-motion set: ${rowsH.map((r) => `${r[7]}/${r[8]} ${r[1].length}`)}`,
      );
      console.log(
        `    head motion re-applied: the face turns ${turn.toFixed(2)}° between frames 45 and 135 (sway 20°); the link (${headLink.length} characters) carries it`,
      );
      unlinkSync(path);
      await ctx6.close();
    },
  );

  await check('reload in the middle of an inversion: the frames done are kept and the run resumes', async () => {
    const ctx4 = await browser.newContext({ viewport: { width: 1000, height: 700 } });
    const p4 = await ctx4.newPage();
    p4.on('pageerror', (e) => problems.push(`page error (reload): ${e.message}`));
    await p4.goto(url);
    await p4.waitForFunction(() => document.body.dataset.invertDone === '36', null, { timeout: 60000 });
    await loadJawMoCap(p4, 1590); // the whole take, so that the reload comes mid-way
    // a fast machine inverts the take (~200 frames/s) before the first save with bytes lands: slow the
    // page down 6× so that the reload always comes in the middle
    const cdp = await ctx4.newCDPSession(p4);
    await cdp.send('Emulation.setCPUThrottlingRate', { rate: 6 });
    await p4.click('#invert');
    await p4.waitForFunction(() => Number(document.body.dataset.savedFrames ?? 0) >= 60, null, { timeout: 60000 });
    const before = Number(await p4.evaluate(() => document.body.dataset.savedFrames));
    assert(before < 1590, `the whole take was inverted before the reload (${before} frames saved)`);
    await p4.reload();
    await p4.waitForFunction(() => document.body.dataset.restored === 'inverting', null, { timeout: 60000 });
    await p4.waitForFunction(() => Number(document.body.dataset.progressDone ?? 0) > 0, null, { timeout: 60000 });
    const first = Number(await p4.evaluate(() => document.body.dataset.progressDone));
    assert(first > before, `after the reload the run restarted at frame ${first} (${before} were saved)`);
    await p4.waitForFunction(() => document.body.dataset.invertDone === '1590', null, { timeout: 300000 });
    console.log(`    reload with ≥ ${before} frames saved: resumed at frame ${first}, finished all 1590`);
    await ctx4.close();
  });

  await check(
    'the whole face: eyes in their sockets, a blink closes the eyelids from the explorer, the tour has a brow raise, a frown and a blink',
    async () => {
      const ctx5 = await browser.newContext({ viewport: { width: 1000, height: 700 } });
      const p5 = await ctx5.newPage();
      p5.on('pageerror', (e) => problems.push(`page error (whole face): ${e.message}`));
      await p5.goto(`${url}?still`);
      await p5.waitForFunction(
        () => document.body.dataset.ready === '1' && Number(document.body.dataset.frames ?? 0) > 5,
        null,
        { timeout: 30000 },
      );
      const ds = await p5.evaluate(() => ({ ...document.body.dataset }));
      assert(
        ds.muscles === 'face' && ds.controls === '20',
        `the first view is on ${ds.muscles} with ${ds.controls} controls`,
      );
      await p5.click('#sec-explore summary');
      const names = await p5.$$eval('#sliders label', (ls) => ls.map((l) => l.textContent));
      const oocp = names.indexOf('OOCp');
      assert(oocp >= 0 && names.includes('FROlat') && names.includes('CORR+PROC'), `sliders: ${names.join(' ')}`);
      const groups = await p5.$$eval('#sliders h4', (hs) => hs.map((h) => h.textContent));
      assert(groups.join() === 'upper face,lower face', `slider groups: ${groups}`);
      const open = Number(await p5.evaluate(() => document.body.dataset.lidY));
      // the OOCp slider (its id carries the control's index, 11)
      await p5.fill('#ctl-11', '1');
      await p5.waitForTimeout(800);
      const closed = Number(await p5.evaluate(() => document.body.dataset.lidY));
      assert(open - closed > 5, `the upper lid moved ${(open - closed).toFixed(2)} mm (open ${open}, now ${closed})`);
      await p5.screenshot({ path: new URL('blink.png', OUT).pathname });
      await p5.fill('#ctl-11', '0');
      await p5.fill('#ctl-8', '1'); // FROlat: the brows up
      await p5.waitForTimeout(800);
      await p5.screenshot({ path: new URL('brows.png', OUT).pathname });
      await p5.click('#tour');
      const seen = new Set();
      const t0 = Date.now();
      while (Date.now() - t0 < 25000 && seen.size < 3) {
        const st = (await p5.textContent('#status')) ?? '';
        for (const k of ['brow raise', 'frown (corrugator', 'blink']) if (st.startsWith(`tour: ${k}`)) seen.add(k);
        await p5.waitForTimeout(150);
      }
      assert(seen.size === 3, `the tour showed ${[...seen].join(', ')}`);
      console.log(
        `    whole face: ${names.length} sliders; the blink lowered the upper lid ${(open - closed).toFixed(2)} mm; the tour showed ${[...seen].join(', ')}`,
      );
      await ctx5.close();
    },
  );

  await check(
    "a photo textures the face: MediaPipe's face mesh (served by the site, in its own framed page) finds the 468 landmarks and the skin takes the photo's colours; a bundle carries the link and the photo to another page and to the embeddable player",
    async () => {
      assert(shared.link, 'no stimulus link from the check before');
      const ctxP = await browser.newContext({ viewport: { width: 1000, height: 700 }, acceptDownloads: true });
      const pp = await ctxP.newPage();
      pp.on('pageerror', (e) => problems.push(`page error (photo): ${e.message}`));
      pp.on('console', (m) => {
        if (m.type() === 'error') problems.push(`console error (photo): ${m.text()}`);
      });
      await pp.goto(shared.link);
      await pp.waitForFunction(() => document.body.dataset.stimulus === '300', null, { timeout: 30000 });
      if ((await pp.textContent('#play')) === '❚❚') await pp.click('#play');
      await pp.uncheck('#show-muscles');
      await pp.uncheck('#show-markers');
      await pp.selectOption('#dot-region', '');
      await pp.waitForTimeout(300);
      // the test photo: the app's own face, its red and blue swapped (a blue-skinned face)
      const photo = await pp.evaluate(async () => {
        const src = document.querySelector('#viewport canvas');
        const c = document.createElement('canvas');
        [c.width, c.height] = [src.width, src.height];
        const g = c.getContext('2d');
        g.drawImage(src, 0, 0);
        const d = g.getImageData(0, 0, c.width, c.height);
        for (let i = 0; i < d.data.length; i += 4) [d.data[i], d.data[i + 2]] = [d.data[i + 2], d.data[i]];
        g.putImageData(d, 0, 0);
        return c.toDataURL('image/png');
      });
      const photoPath = new URL('test-photo.png', OUT).pathname;
      writeFileSync(photoPath, Buffer.from(photo.split(',')[1], 'base64'));
      // the skin's colour where the face is (the view's middle)
      const skinStats = (pg) =>
        pg.evaluate(() => {
          const src = document.querySelector('#viewport canvas');
          const c = document.createElement('canvas');
          [c.width, c.height] = [src.width, src.height];
          const g = c.getContext('2d');
          g.drawImage(src, 0, 0);
          const d = g.getImageData(
            Math.round(c.width * 0.4),
            Math.round(c.height * 0.3),
            Math.round(c.width * 0.2),
            Math.round(c.height * 0.4),
          ).data;
          let [blue, n, sum, sum2] = [0, 0, 0, 0];
          for (let i = 0; i < d.length; i += 4) {
            if (d[i] + d[i + 1] + d[i + 2] < 90) continue; // the background
            n++;
            if (d[i + 2] > d[i] + 20) blue++;
            sum += d[i + 1];
            sum2 += d[i + 1] * d[i + 1];
          }
          return {
            n,
            blue: blue / Math.max(1, n),
            sd: Math.sqrt(Math.max(0, sum2 / Math.max(1, n) - (sum / Math.max(1, n)) ** 2)),
          };
        });
      const before = await skinStats(pp);
      const t0 = Date.now();
      await pp.evaluate(() => (document.getElementById('sec-stimulus').open = true));
      await pp.setInputFiles('#photo', photoPath);
      await pp.waitForFunction(
        () => document.body.dataset.photo === '468' || document.body.dataset.photoError === '1',
        null,
        { timeout: 60000 },
      );
      const err = await pp.evaluate(() => document.body.dataset.lastError);
      assert(!err, `photo: ${err}`);
      const secs = (Date.now() - t0) / 1000;
      await pp.waitForTimeout(300);
      const after = await skinStats(pp);
      await pp.screenshot({ path: new URL('photo-texture.png', OUT).pathname });
      assert(
        before.blue < 0.05 && after.blue > 0.5 && after.n > 1000,
        `blue skin before ${before.blue.toFixed(3)}, after ${after.blue.toFixed(3)} of ${after.n} face pixels`,
      );
      assert(after.sd > 5, `the textured skin is a flat colour (sd ${after.sd.toFixed(1)})`);
      // the bundle: the link and the photo, opened by a fresh page
      const [dl] = await Promise.all([pp.waitForEvent('download', { timeout: 10000 }), pp.click('#export-bundle')]);
      const bundlePath = await dl.path();
      const pb = await ctxP.newPage();
      await pb.goto(url + '?still');
      await pb.waitForFunction(() => document.body.dataset.ready === '1', null, { timeout: 30000 });
      await pb.uncheck('#show-muscles');
      await pb.uncheck('#show-markers');
      await pb.evaluate(() => (document.getElementById('sec-stimulus').open = true));
      await pb.setInputFiles('#bundle', bundlePath);
      await pb.waitForFunction(
        () => document.body.dataset.stimulus === '300' && document.body.dataset.photo === '468',
        null,
        { timeout: 30000 },
      );
      if ((await pb.textContent('#play')) === '❚❚') await pb.click('#play');
      await pb.waitForTimeout(500);
      const opened = await skinStats(pb);
      assert(opened.blue > 0.5, `the bundle's page shows ${opened.blue.toFixed(3)} of the skin blue`);
      // the embeddable player plays a bundle served by the site, textured
      const { copyFileSync } = await import('node:fs');
      const served = fileURLToPath(new URL('../../dist/e2e-bundle.zip', import.meta.url));
      copyFileSync(bundlePath, served);
      await pb.goto(url + 'embed.html?bundle=e2e-bundle.zip');
      await pb.waitForFunction(
        () => document.body.dataset.playerReady === '300' || !!document.body.dataset.playerError,
        null,
        { timeout: 30000 },
      );
      unlinkSync(served);
      assert(
        (await pb.evaluate(() => document.body.dataset.playerPhoto)) === '468',
        `the player: ${await pb.evaluate(() => document.body.dataset.playerError)}`,
      );
      const inPlayer = await skinStats(pb);
      assert(inPlayer.blue > 0.5, `the player shows ${inPlayer.blue.toFixed(3)} of the skin blue`);
      await pb.goto(url + 'embed.html?bundle=https://example.com/x.zip');
      await pb.waitForFunction(() => !!document.body.dataset.playerError, null, { timeout: 10000 });
      assert(
        /must come from this site/.test(await pb.evaluate(() => document.body.dataset.playerError)),
        'a bundle from another site is not refused',
      );
      // removed again: the skin's own colour
      await pp.click('#photo-clear');
      await pp.waitForTimeout(300);
      const cleared = await skinStats(pp);
      assert(cleared.blue < 0.05, `after removing the photo ${cleared.blue.toFixed(3)} of the skin is still blue`);
      console.log(
        `    photo texture: 468 landmarks in ${secs.toFixed(1)} s (first use: the face mesh loads); ${(after.blue * 100).toFixed(0)} % of the face's pixels take the photo's blue skin (before ${(before.blue * 100).toFixed(1)} %), green channel sd ${after.sd.toFixed(1)}; the bundle (${dl.suggestedFilename()}) opens textured in another page (${(opened.blue * 100).toFixed(0)} % blue) and in the embeddable player (${(inPlayer.blue * 100).toFixed(0)} %)`,
      );
      await ctxP.close();
    },
  );

  await check('no error message and no page or console error', async () => {
    assert(problems.length === 0, problems.join('; '));
  });
} finally {
  await browser.close();
  server.close();
}
const passed = results.filter((r) => r.ok).length;
console.log(`e2e: ${passed} passed, ${results.length - passed} failed`);
process.exit(passed === results.length ? 0 : 1);
