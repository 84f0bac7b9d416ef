// End-to-end test in headless Chromium (Debian's, driven by playwright-core): the built site is
// served, the first view must show the face and play the demo, a slider must move the face, and
// nothing may fail. Saves screenshots to target/e2e/. Prints "e2e: N passed, M failed".
import { chromium } from 'playwright-core';
import { mkdirSync } from 'node:fs';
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
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
});
const problems = [];
try {
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  const page = await context.newPage();
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('console', (m) => {
    if (m.type() === 'error') problems.push(`console error: ${m.text()}`);
  });

  let firstViewMs = 0;
  await check('first view: the face model loads and the demo plays', async () => {
    const t0 = Date.now();
    await page.goto(url);
    await page.waitForFunction(() => document.body.dataset.ready === '1', null, { timeout: 20000 });
    await page.waitForFunction(() => Number(document.body.dataset.frames ?? 0) >= 1, null, { timeout: 20000 });
    firstViewMs = Date.now() - t0;
    await page.waitForFunction(() => Number(document.body.dataset.frames ?? 0) >= 30, null, { timeout: 20000 });
    const status = await page.textContent('#status');
    assert(/demo|model ready/.test(status ?? ''), `status: ${status}`);
    console.log(`    first view (page load to first simulated frame on screen): ${firstViewMs} ms`);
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

  await check('a slider drives the simulation in the worker: LAO+ZYG raises the lip corner', async () => {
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
  });

  await check('the jaw slider opens the mouth', async () => {
    await page.fill('#ctl-jaw', '15');
    await page.waitForTimeout(800);
    const jaw = await page.textContent('#readout');
    assert(/jaw15\.0°|jaw\s*15\.0°/.test((jaw ?? '').replace(/\s+/g, '')), `readout: ${jaw}`);
    await page.screenshot({ path: new URL('jaw.png', OUT).pathname });
  });

  await check('no error message and no page or console error', async () => {
    const hidden = await page.evaluate(() => document.getElementById('error').hidden);
    assert(hidden, `error shown: ${await page.textContent('#error')}`);
    assert(problems.length === 0, problems.join('; '));
  });
} finally {
  await browser.close();
  server.close();
}
const passed = results.filter((r) => r.ok).length;
console.log(`e2e: ${passed} passed, ${results.length - passed} failed`);
process.exit(passed === results.length ? 0 : 1);
