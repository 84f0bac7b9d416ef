// `node scripts/screenshot.mjs`: the README's picture (docs/app.png) — the built site (dist/, `npm run
// build` first) in headless chromium, JawMoCap's first 600 frames loaded, prepared and inverted, the face
// paused on a wide frame with its panels beside it. Uses Debian's chromium, as the e2e test does.
import { launchChromium } from './chromium.mjs';
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { startServer } from './serve.mjs';

const root = fileURLToPath(new URL('..', import.meta.url));
const shared = process.env.FACEDYN_SHARED ?? `${root}../shared`;
const server = await startServer(0, true);
const browser = await launchChromium();
try {
  const page = await (await browser.newContext({ viewport: { width: 1280, height: 800 } })).newPage();
  await page.goto(`http://127.0.0.1:${server.address().port}/`);
  await page.waitForFunction(() => document.body.dataset.ready === '1', null, { timeout: 30000 });
  await page.waitForFunction(() => document.body.dataset.invertDone === '36', null, { timeout: 60000 });
  const take = readFileSync(`${shared}/data/animface/JawMoCap.trc`);
  await page.setInputFiles('#file', { name: 'JawMoCap.trc', mimeType: 'text/plain', buffer: take });
  await page.waitForFunction(() => Number(document.body.dataset.prepared ?? 0) > 0, null, { timeout: 60000 });
  await page.fill('#first', '0');
  await page.fill('#last', '599');
  await page.click('#prepare');
  await page.waitForFunction(() => document.body.dataset.prepared === '600', null, { timeout: 60000 });
  await page.click('#invert');
  await page.waitForFunction(() => document.body.dataset.invertDone === '600', null, { timeout: 300000 });
  await page.waitForTimeout(1500);
  await page.screenshot({ path: `${root}docs/app.png` });
  console.log(
    `docs/app.png: JawMoCap 600 frames, RMS median ${await page.evaluate(() => document.body.dataset.rmsMedian)} mm`,
  );
} finally {
  await browser.close();
  server.close();
}
