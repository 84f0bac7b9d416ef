// A photo texture: the face mesh finds the landmarks, the skin takes the photo, a bundle carries it to
// another page and the embeddable player.
import { OUT, assert, check } from './harness.mjs';
import { unlinkSync, writeFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';

export const name = 'photo';

/** Runs this journey's check in a context of its own (`t`: the run's browser, site, errors and JawMoCap's
 * stimulus link). */
export async function run({ browser, url, problems, link: stimulusLink }) {
  await check(
    "a photo textures the face: MediaPipe's face mesh (served by the site, in its own framed page) finds the 468 landmarks and the skin takes the photo's colours; a bundle carries the link and the photo to another page and to the embeddable player",
    async () => {
      const link = await stimulusLink();
      const ctxP = await browser.newContext({ viewport: { width: 1000, height: 700 }, acceptDownloads: true });
      const pp = await ctxP.newPage();
      pp.on('pageerror', (e) => problems.push(`page error (photo): ${e.message}`));
      pp.on('console', (m) => {
        if (m.type() === 'error') problems.push(`console error (photo): ${m.text()}`);
      });
      await pp.goto(link);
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
}
