// End-to-end test in headless Chromium (Debian's, driven by playwright-core): the built site is
// served and each journey of a user runs in a browser context and page of its own (any order, alone
// or together: `npm run e2e -- --grep NAME` runs the journeys whose name contains NAME). Within a
// journey the checks run in order, each on what the one before left. Saves screenshots to
// target/e2e/. Prints "e2e: N passed, M failed"; the run fails on any page or console error.
import { startServer } from '../../scripts/serve.mjs';
import { assert, check, jawMoCapLink, launch, newPage, openStill, results, sharedDir } from './harness.mjs';
import * as firstView from './first-view.mjs';
import * as recording from './recording.mjs';
import * as stimulus from './stimulus.mjs';
import * as player from './player.mjs';
import * as noJaw from './no-jaw.mjs';
import * as labTakes from './lab-takes.mjs';
import * as photo from './photo.mjs';

const JOURNEYS = [firstView, recording, stimulus, player, noJaw, labTakes, photo];

const args = process.argv.slice(2);
const grep = args.includes('--grep') ? args[args.indexOf('--grep') + 1] : null;
if (args.includes('--grep') && !grep) throw new Error('--grep needs a journey name: ' + JOURNEYS.map((j) => j.name));
const chosen = JOURNEYS.filter((j) => !grep || j.name.includes(grep));
if (chosen.length === 0) throw new Error(`no journey is named like ${grep}: ${JOURNEYS.map((j) => j.name).join(', ')}`);

const server = await startServer(0, true);
const url = `http://127.0.0.1:${server.address().port}/`;
const browser = await launch();
const problems = [];
/** What every journey is given: the browser, the site, where errors go, the shared data, and JawMoCap's
 * stimulus link — made once in a page of its own when a journey first asks for it (or given by the
 * journey that made one as its users do): a value, not a page's state. */
const t = { browser, url, problems, sharedDir, link: null, rememberLink: null };
let link = null;
t.link = () =>
  (link ??= (async () => {
    const { context, page } = await newPage(t, 'link');
    try {
      await openStill(page, url);
      return await jawMoCapLink(page);
    } finally {
      await context.close();
    }
  })());
t.rememberLink = (l) => (link ??= Promise.resolve(l));
try {
  for (const journey of chosen) {
    console.log(`${journey.name}:`);
    await journey.run(t);
  }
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
