// Links and other labs' takes: a tampered link, another lab's take with a swaying head, a reload in
// the middle of an inversion, blinks and brows.
import { OUT, assert, check, loadJawMoCap } from './harness.mjs';
import { longTrc } from '../../scripts/long-trc.mjs';
import { unlinkSync, writeFileSync } from 'node:fs';
import os from 'node:os';

export const name = 'lab-takes';

/** Runs this journey's checks, each in a context of its own (`t`: the run's browser, site, errors and
 * the shared data). */
export async function run({ browser, url, problems, sharedDir }) {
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
}
