// The e2e harness: the checks' bookkeeping, Chromium launched as the tests launch it (Debian's, headless,
// WebGL by SwiftShader), a page of its own for each journey, and what several journeys do alike (the
// shared data's path, JawMoCap loaded into a page and made into a stimulus link).
import { launchChromium } from '../../scripts/chromium.mjs';
import { mkdirSync } from 'node:fs';
import { fileURLToPath } from 'node:url';

/** Where screenshots and files made by the checks go. */
export const OUT = new URL('../../target/e2e/', import.meta.url);
mkdirSync(OUT, { recursive: true });

/** Each check's name and outcome, in the order run. */
export const results = [];

/** Runs one named check: its failure is recorded and printed, and the run goes on. */
export async function check(name, fn) {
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

export const assert = (c, msg) => {
  if (!c) throw new Error(msg);
};

/** Headless Chromium with WebGL (scripts/chromium.mjs). */
export const launch = launchChromium;

/** The shared data (`FACEDYN_SHARED`, else `../shared` beside the checkout). */
export const sharedDir = process.env.FACEDYN_SHARED ?? fileURLToPath(new URL('../../../shared', import.meta.url));
export const jawTrc = `${sharedDir}/data/animface/JawMoCap.trc`;

/** A browser context and page of their own, whose page and console errors go to `t.problems` under
 * `label` (the run fails on any). */
export async function newPage(t, label, options = {}) {
  const context = await t.browser.newContext({
    viewport: { width: 1000, height: 700 },
    acceptDownloads: true,
    ...options,
  });
  const page = await context.newPage();
  page.on('pageerror', (e) => t.problems.push(`page error (${label}): ${e.message}`));
  page.on('console', (m) => {
    if (m.type() === 'error') t.problems.push(`console error (${label}): ${m.text()}`);
  });
  return { context, page };
}

/** Opens the app and waits until it has inverted the demo (Experiment 1's 36 frames). */
export async function openWithDemo(page, url) {
  await page.goto(url);
  await page.waitForFunction(() => document.body.dataset.invertDone === '36', null, { timeout: 60000 });
}

/** Opens the app without the demo or the saved work (`?still`) and waits until its engine is ready. */
export async function openStill(page, url) {
  await page.goto(`${url}?still`);
  await page.waitForFunction(() => document.body.dataset.ready === '1', null, { timeout: 30000 });
}

/** Inverts JawMoCap's first 300 frames in `page` (the app open) and copies its stimulus link with a look
 * of its own (command scale 0.8, a background, the lips' dots); returns the link. */
export async function jawMoCapLink(page) {
  await loadJawMoCap(page);
  await page.click('#invert');
  await page.waitForFunction(() => document.body.dataset.invertDone === '300', null, { timeout: 180000 });
  await page.click('#sec-stimulus summary');
  await page.fill('#cmd-scale', '0.8');
  await page.dispatchEvent('#cmd-scale', 'change');
  await page.fill('#bg-color', '#204060');
  await page.selectOption('#dot-region', 'lips');
  await page.click('#copy-link');
  await page.waitForFunction(() => !!document.body.dataset.link, null, { timeout: 5000 });
  return page.evaluate(() => document.body.dataset.link);
}
/** Loads JawMoCap into page `p` and prepares its first `frames` frames, three markers held out. */
export async function loadJawMoCap(p, frames = 300) {
  await p.setInputFiles('#file', jawTrc);
  await p.waitForFunction(() => Number(document.body.dataset.prepared ?? 0) === 1590, null, { timeout: 30000 });
  await p.fill('#last', String(frames - 1));
  await p.selectOption('#held', ['Mouth_UpR1', 'Mouth_DownR', 'Chin_R2']);
  // wait for this preparation, not the automatic one after the import (both may have the same frames)
  await prepareAgain(p, frames);
}

/** Presses Prepare again and waits for this preparation's `frames`. */
export async function prepareAgain(p, frames) {
  await p.evaluate(() => delete document.body.dataset.prepared);
  await p.click('#prepare');
  await p.waitForFunction((n) => Number(document.body.dataset.prepared ?? 0) === n, frames, { timeout: 30000 });
}
