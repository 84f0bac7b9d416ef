// End-to-end test in headless Chromium (Debian's, driven by playwright-core): the built site is
// served, the first view must show the face and play the demo, a slider must move the face, and
// nothing may fail. Saves screenshots to target/e2e/. Prints "e2e: N passed, M failed". The checks
// run in order on one page (later parts use what earlier ones left: the demo, a link, a page), in
// parts by subject: first-view, recording, stimulus, lab-takes, photo.
import { fileURLToPath } from 'node:url';
import { startServer } from '../../scripts/serve.mjs';
import { assert, check, launch, results } from './harness.mjs';
import * as firstView from './first-view.mjs';
import * as recording from './recording.mjs';
import * as stimulus from './stimulus.mjs';
import * as labTakes from './lab-takes.mjs';
import * as photo from './photo.mjs';

const server = await startServer(0, true);
const url = `http://127.0.0.1:${server.address().port}/`;
const browser = await launch();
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

  const t = { browser, context, page, url, shared, problems, sharedDir };
  for (const part of [firstView, recording, stimulus, labTakes, photo]) await part.run(t);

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
