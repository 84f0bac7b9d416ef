// The e2e harness: the checks' bookkeeping, Chromium launched as the tests launch it (Debian's, headless,
// WebGL by SwiftShader), and what several parts share (JawMoCap loaded into a page).
import { launchChromium } from '../../scripts/chromium.mjs';
import { mkdirSync } from 'node:fs';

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

export const jawTrc = new URL('../../../shared/data/animface/JawMoCap.trc', import.meta.url).pathname;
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
