// A recording in the page: one that fails to prepare, JawMoCap inverted to the end, the face adapted
// to the talker, markers re-corresponded by clicking the face.
import { existsSync, readFileSync } from 'node:fs';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { OUT, assert, check, loadJawMoCap, newPage, openWithDemo, prepareAgain } from './harness.mjs';

export const name = 'recording';

/** Runs this journey's checks in order, in a page of its own that starts on the demo (`t`: the run's
 * browser, site and errors). */
export async function run(t) {
  const { browser, problems } = t;
  const { context, page } = await newPage(t, 'recording', { viewport: { width: 1280, height: 800 } });
  await openWithDemo(page, t.url);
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

  await check(
    'JawMoCap (first 300 frames, head and jaw found in the data) inverts in the browser to the end',
    async () => {
      await loadJawMoCap(page);
      // nothing of the demo's playback stays on the transport once the recording is prepared
      const label = (await page.textContent('#frame-label')) ?? '';
      assert(label === '', `the transport shows a frame with nothing to play: ${label}`);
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
      // the median of five answers, 100 ms apart: one answer can wait behind a software-GL frame on a
      // loaded machine (350-520 ms measured on this shared machine when it ran 1.8 times slower than
      // usual); a main thread that the inversion blocked answers seconds late every time
      const pings = [];
      for (let k = 0; k < 5; k++) {
        const p0 = Date.now();
        await page.evaluate(() => 1 + 1);
        pings.push(Date.now() - p0);
        await new Promise((r) => setTimeout(r, 100));
      }
      const pingMs = pings.sort((a, b) => a - b)[2];
      assert(pingMs < 1000, `the page took ${pings.join(', ')} ms to answer while inverting`);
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
    "the markers' replayed nodes export as C3D and TRC: every frame, the markers' names, the same points",
    async () => {
      const file = async (id) => {
        const [dl] = await Promise.all([page.waitForEvent('download', { timeout: 30000 }), page.click(id)]);
        return { name: dl.suggestedFilename(), bytes: readFileSync(await dl.path()) };
      };
      const c3d = await file('#export-c3d');
      const trc = await file('#export-trc');
      assert(/\.c3d$/.test(c3d.name) && /\.trc$/.test(trc.name), `downloads ${c3d.name}, ${trc.name}`);
      const b = c3d.bytes;
      const word = (k) => b.readUInt16LE(2 * (k - 1));
      const lines = trc.bytes.toString('utf8').split('\n');
      const [, , frames, markers] = lines[2].split('\t').map(Number);
      const names = lines[3].split('\t').slice(2).filter(Boolean);
      assert(b[1] === 0x50 && word(4) === 1 && word(5) === 300, `C3D header: frames ${word(4)} … ${word(5)}`);
      assert(
        b.readFloatLE(12) < 0 && word(2) === markers && frames === 300,
        `${word(2)} points, TRC ${markers} × ${frames}`,
      );
      assert(names.includes('Mouth_Up') && names.includes('Chin'), `TRC names ${names.slice(0, 5)}`);
      // the first frame's first point: the C3D's float32 and the TRC's decimal agree to 0.001 mm
      const data = (word(9) - 1) * 512;
      const first = lines[6].split('\t').slice(2, 5).map(Number);
      const worst = Math.max(...first.map((v, a) => Math.abs(v - b.readFloatLE(data + 4 * a))));
      assert(worst <= 1e-3 && Math.abs(first[0]) + Math.abs(first[1]) > 1, `C3D vs TRC: ${worst} mm (${first})`);
      console.log(`    C3D ${b.length} bytes and TRC: ${markers} markers × ${frames} frames`);
    },
  );

  await check(
    "the replayed face exports as an animated glTF that three.js's GLTFLoader reads: 468 vertices, one morph target per frame, the jaw",
    async () => {
      const [dl] = await Promise.all([page.waitForEvent('download', { timeout: 60000 }), page.click('#export-glb')]);
      assert(/\.glb$/.test(dl.suggestedFilename()), `download ${dl.suggestedFilename()}`);
      const bytes = readFileSync(await dl.path());
      const buf = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.length);
      const gltf = await new Promise((resolve, reject) => new GLTFLoader().parse(buf, '', resolve, reject));
      const skin = gltf.scene.getObjectByName('skin');
      assert(skin?.geometry.getAttribute('position').count === 468, 'the skin is not the 468-vertex epidermis');
      const targets = skin.geometry.morphAttributes.position;
      assert(targets?.length === 300, `${targets?.length} morph targets for 300 frames`);
      const clip = gltf.animations[0];
      assert(clip && Math.abs(clip.duration - 299 / 60) < 1e-4, `animation of ${clip?.duration} s`);
      const jawTracks = clip.tracks.filter((t) => /^lowerJaw\.(quaternion|position)$/.test(t.name));
      assert(jawTracks.length === 2 && jawTracks[0].times.length === 300, 'the jaw is not animated per frame');
      assert(gltf.scene.getObjectByName('lowerJaw')?.children.length > 0, 'no lower teeth');
      // frame 150 as the page replays it: frame 0's shape plus its target, to float32's rounding
      const want = await page.evaluate(() => window.facedynPositionsAt(150));
      const base = skin.geometry.getAttribute('position').array;
      const d = targets[150].array;
      let worst = 0;
      for (let i = 0; i < 3 * 468; i++) worst = Math.max(worst, Math.abs(base[i] + d[i] - want[i]));
      assert(worst < 1e-6, `frame 150 is ${worst * 1000} mm from the page's replay`);
      console.log(
        `    glTF: ${bytes.length} bytes, 300 morph targets, ${clip.tracks.length} tracks; frame 150 within ${(worst * 1e9).toFixed(1)} nm`,
      );
    },
  );

  await check(
    'with a test part the results give it apart beside the floor; Calibrate fits the talker on the training part, Cancel leaves the face as it was',
    async () => {
      const invert = async () => {
        await page.click('#invert');
        await page.waitForFunction(() => document.body.dataset.invertDone === '480', null, { timeout: 120000 });
        return Number(await page.evaluate(() => document.body.dataset.testRmsMedian));
      };
      try {
        // a weight the core refuses: its message, and the form usable again
        const wChange = await page.inputValue('#w-change');
        await page.fill('#w-change', '5');
        await page.click('#invert');
        await page.waitForFunction(() => /^invert: /.test(document.getElementById('error').textContent ?? ''), null, {
          timeout: 10000,
        });
        const refused = (await page.textContent('#error')) ?? '';
        assert(/w_change.*between 0 and 1 m²/.test(refused), `the error: ${refused}`);
        assert(!(await page.isDisabled('#invert')) && (await page.isDisabled('#cancel')), 'Invert not usable again');
        await page.fill('#w-change', wChange);
        // 300 frames are too few for a 30 % test part: the core says why
        await page.fill('#test-split', '30');
        await page.click('#prepare');
        await page.waitForFunction(() => /^prepare: /.test(document.getElementById('error').textContent ?? ''), null, {
          timeout: 10000,
        });
        const why = (await page.textContent('#error')) ?? '';
        assert(/each part needs at least 2 s/.test(why), `the error: ${why}`);
        await page.fill('#last', '479');
        await prepareAgain(page, 480);
        const before = await invert();
        const parts = (await page.textContent('#results')) ?? '';
        assert(/Training and test parts/.test(parts) && /over floor/.test(parts), 'no training and test parts shown');
        assert(before > 0 && before < 10, `test part RMS median ${before} mm`);
        // Cancel: nothing applied, the buttons back
        await page.click('#calibrate');
        await page.waitForFunction(() => document.body.dataset.calibrating === '1', null, { timeout: 5000 });
        await page.click('#calibrate-cancel');
        await page.waitForFunction(() => document.body.dataset.calibrating === '', null, { timeout: 10000 });
        const cancelled = (await page.textContent('#calibrate-text')) ?? '';
        assert(/cancelled/.test(cancelled), `after Cancel: ${cancelled}`);
        assert(
          !(await page.isDisabled('#calibrate')) && (await page.isDisabled('#calibrate-clear')),
          'buttons after Cancel',
        );
        assert((await page.evaluate(() => document.body.dataset.calibrated)) === '', 'calibrated after Cancel');
        const t0 = Date.now();
        await page.click('#calibrate');
        await page.waitForFunction(() => document.body.dataset.calibrated === '1', null, { timeout: 240000 });
        const secs = (Date.now() - t0) / 1000;
        const said = (await page.textContent('#calibrate-text')) ?? '';
        assert(/calibrated on 276 training frames/.test(said), `the calibration says: ${said}`);
        assert(!(await page.textContent('#results'))?.includes('Training and test'), 'the old results are still shown');
        await page.evaluate(() => delete document.body.dataset.savedFrames);
        const after = await invert();
        // the work saved with its frames before the reload
        await page.waitForFunction(() => document.body.dataset.savedFrames === '480', null, { timeout: 30000 });
        assert(after > 0 && after < 10, `test part RMS median after calibrating ${after} mm`);
        // the page's whole path (the form, the workers) gives the command line's figure to the bit
        // (`facedyn invert --test-split 0.3 --calibrate` on the same frames, written by scripts/test.sh)
        const ref = new URL('../../core-rs/target/native-calibrated.json', import.meta.url);
        assert(existsSync(ref), `${ref.pathname} is missing (scripts/test.sh writes it)`);
        const native = JSON.parse(readFileSync(ref, 'utf8')).evaluation.test.table3.median;
        assert(after === native, `the page's calibrated test RMS ${after} mm, the CLI's ${native} mm`);
        console.log(
          `    JawMoCap 480 frames, 30 % test part: test RMS median ${before.toFixed(3)} mm on the default face, ${after.toFixed(3)} mm calibrated (${secs.toFixed(1)} s in the page); ${said}`,
        );
        // a reload restores the calibration with the work: the same test figures
        await page.reload();
        // saved as done, or as inverting with every frame (the last write may be the progress's): it replays
        await page.waitForFunction(() => ['done', 'inverting'].includes(document.body.dataset.restored ?? ''), null, {
          timeout: 60000,
        });
        await page.waitForFunction(() => document.body.dataset.invertDone === '480', null, { timeout: 120000 });
        const restored = await page.evaluate(() => ({ ...document.body.dataset }));
        assert(restored.calibrated === '1', 'the calibration was not restored');
        assert(
          Number(restored.testRmsMedian) === after,
          `after the reload: ${restored.testRmsMedian} mm, not ${after}`,
        );
        await checkCorrectionDrawn(page, browser, problems);
      } finally {
        // back to the default face's physics, 300 frames and no test part for what follows, pass or fail
        if (await page.evaluate(() => document.body.dataset.calibrating === '1')) await page.click('#calibrate-cancel');
        if (!(await page.isDisabled('#calibrate-clear'))) {
          await page.click('#calibrate-clear');
          await page.waitForFunction(() => document.body.dataset.calibrated === '', null, { timeout: 5000 });
        }
        await page.fill('#test-split', '0');
        await page.fill('#last', '299');
        await prepareAgain(page, 300);
        await page.click('#invert');
        await page.waitForFunction(() => document.body.dataset.invertDone === '300', null, { timeout: 120000 });
      }
    },
  );

  await check(
    'the face adapted to the talker is inverted and replayed, and the toggle replays it on the default face',
    async () => {
      assert(await page.isDisabled('#show-generic'), 'the default-face toggle is enabled on the default face');
      await page.check('#adapt');
      await prepareAgain(page, 300);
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
      await prepareAgain(page, 300);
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
  await context.close();
}

/** The calibrated face is drawn as its figures measure it (the physics plus the profile's corrective),
 * the physics alone with *draw the corrective* off; a link made of it carries the profile and replays
 * the same face, corrective included, bit for bit in a fresh context. */
async function checkCorrectionDrawn(page, browser, problems) {
  assert(!(await page.isDisabled('#show-correction')), 'no corrective to draw after calibrating');
  const at = () => page.evaluate(() => window.facedynPositionsAt(150));
  const drawn = await at();
  await page.uncheck('#show-correction');
  const physics = await at();
  let moved = 0;
  let most = 0;
  for (let v = 0; v < drawn.length / 3; v++) {
    const d = Math.hypot(...[0, 1, 2].map((k) => drawn[3 * v + k] - physics[3 * v + k]));
    if (d > 0) moved++;
    most = Math.max(most, d);
  }
  assert(moved > 100 && most > 1e-4 && most < 0.01, `the corrective moves ${moved} nodes, at most ${most} m`);
  await page.check('#show-correction');
  const again = await at();
  assert(
    again.every((v, i) => v === drawn[i]),
    'the corrective drawn again is not the same face',
  );
  await page.click('#sec-stimulus summary');
  await page.evaluate(() => delete document.body.dataset.link);
  await page.click('#copy-link');
  await page.waitForFunction(() => !!document.body.dataset.link, null, { timeout: 10000 });
  const link = await page.evaluate(() => document.body.dataset.link);
  // from the link on, the page plays what the link holds (the commands quantised); the address keeps
  // no link for the checks that follow (a reload would open it)
  const linked = await at();
  await page.evaluate(() => history.replaceState(null, '', location.pathname + location.search));
  const ctx = await browser.newContext({ viewport: { width: 800, height: 600 } });
  try {
    const p = await ctx.newPage();
    p.on('pageerror', (e) => problems.push(`page error (calibrated link): ${e.message}`));
    await p.goto(link);
    await p.waitForFunction(() => document.body.dataset.stimulus === '480', null, { timeout: 60000 });
    const replayed = await p.evaluate(() => window.facedynPositionsAt(150));
    const differ = replayed.filter((v, i) => v !== linked[i]).length;
    assert(differ === 0, `${differ} of ${drawn.length} coordinates differ in the calibrated link's replay`);
    console.log(
      `    the corrective drawn: ${moved} of ${drawn.length / 3} nodes moved, at most ${(most * 1000).toFixed(2)} mm at frame 150; the link (${link.length} characters, with the profile) replays it bit for bit`,
    );
  } finally {
    await ctx.close();
  }
}
