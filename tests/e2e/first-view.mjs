// The first view: the face, the demo inverted in the worker and playing, a lit canvas, the muscle
// explorer, and a bad file's clear message.
import { OUT, assert, check, newPage } from './harness.mjs';

export const name = 'first-view';

/** Runs this journey's checks in order, in a page of its own (`t`: the run's browser, site and errors). */
export async function run(t) {
  const { url } = t;
  const { context, page } = await newPage(t, 'first view', { viewport: { width: 1280, height: 800 } });
  let firstViewMs = 0;
  await check('first view: the face loads, the Experiment 1 demo inverts in the worker and plays', async () => {
    const t0 = Date.now();
    await page.goto(url);
    await page.waitForFunction(() => document.body.dataset.ready === '1', null, { timeout: 20000 });
    await page.waitForFunction(() => Number(document.body.dataset.frames ?? 0) >= 1, null, { timeout: 20000 });
    // on the screen: the frame holding its draw committed (as `npm run bench` measures it)
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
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
    // the face follows within a few hundred ms; a loaded machine steps slower: wait up to 10 s, then judge
    await page
      .waitForFunction((r) => Number(document.body.dataset.cornerY) - r > 1.0, rest, { timeout: 10000 })
      .catch(() => {});
    const up = Number(await page.evaluate(() => document.body.dataset.cornerY));
    assert(up - rest > 1.0, `corner moved ${(up - rest).toFixed(3)} mm (rest ${rest}, now ${up})`);
    const bar = await page.evaluate(() => document.querySelectorAll('.slider .bar span')[1].style.width);
    assert(parseFloat(bar) > 90, `activity bar ${bar}`);
    await page.screenshot({ path: new URL('smile.png', OUT).pathname });
    await page.fill('#ctl-jaw', '15');
    await page
      .waitForFunction(
        () => /jaw15\.0°/.test((document.getElementById('readout')?.textContent ?? '').replace(/\s+/g, '')),
        null,
        {
          timeout: 10000,
        },
      )
      .catch(() => {});
    const jaw = await page.textContent('#readout');
    assert(/jaw15\.0°/.test((jaw ?? '').replace(/\s+/g, '')), `readout: ${jaw}`);
    // a face at rest is neither stepped nor drawn again: no frame once it has settled (half a second
    // still), and the next slider move brings the frames back
    const frames = () => page.evaluate(() => Number(document.body.dataset.frames));
    let settled = false;
    let f0 = 0;
    for (let i = 0; i < 20 && !settled; i++) {
      f0 = await frames();
      await page.waitForTimeout(800);
      settled = (await frames()) === f0;
    }
    assert(settled, `the explorer at rest still draws (${f0} → ${await frames()} frames)`);
    await page.fill('#ctl-jaw', '5');
    await page.waitForFunction((f) => Number(document.body.dataset.frames) > f + 10, f0, { timeout: 10000 });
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
  await context.close();
}
