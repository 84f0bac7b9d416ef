// A take without jaw markers (JawMoCap with its chin markers taken out): the inversion solves the jaw
// beside the commands, in segments, and the playback opens the mouth.
import { assert, check, jawTrc, newPage } from './harness.mjs';
import { readFileSync, writeFileSync } from 'node:fs';
import os from 'node:os';

export const name = 'no-jaw';

/** Runs this journey's check in a page of its own (`t`: the run's browser, site and errors). */
export async function run(t) {
  await check(
    'a take without jaw markers (JawMoCap without its chin markers): the inversion solves the jaw beside the commands, in segments, and the playback opens the mouth',
    async () => {
      const { context: ctx8, page: p8 } = await newPage(t, 'no jaw markers');
      await p8.goto(t.url + '?fresh');
      await p8.waitForFunction(
        () => document.body.dataset.ready === '1' || Number(document.body.dataset.progressDone ?? 0) > 0,
        null,
        { timeout: 60000 },
      );
      // the Chin* columns taken out of the TRC: nothing below the lower lip rides with the jaw
      const lines = readFileSync(jawTrc, 'utf8').split('\n');
      const names = lines[3]
        .split('\t')
        .slice(2)
        .filter((n) => n.trim() !== '');
      const keep = names
        .map((n, i) => [n, i])
        .filter(([n]) => !n.startsWith('Chin'))
        .map(([, i]) => i);
      const hdr = lines[2].split('\t');
      hdr[3] = String(keep.length);
      const out = [
        lines[0],
        lines[1],
        hdr.join('\t'),
        ['Frame#', 'Time', ...keep.flatMap((i) => [names[i], '', ''])].join('\t'),
        ['', '', ...keep.flatMap((_, j) => [`X${j + 1}`, `Y${j + 1}`, `Z${j + 1}`])].join('\t'),
      ];
      for (const l of lines.slice(5))
        if (l.trim())
          out.push(
            [...l.split('\t').slice(0, 2), ...keep.flatMap((i) => l.split('\t').slice(2 + 3 * i, 5 + 3 * i))].join(
              '\t',
            ),
          );
      const path = `${os.tmpdir()}/facedyn-e2e-nojaw.trc`;
      writeFileSync(path, out.join('\n') + '\n');
      await p8.setInputFiles('#file', path);
      await p8.waitForFunction(() => Number(document.body.dataset.prepared ?? 0) === 1590, null, { timeout: 60000 });
      const chosen = (await p8.textContent('#setup-chosen')) ?? '';
      assert(/no jaw markers found — the inversion solves the jaw/.test(chosen), `the setup shown: ${chosen}`);
      await p8.click('#invert');
      await p8.waitForFunction(() => document.body.dataset.invertDone === '1590', null, { timeout: 300000 });
      const workers = Number(await p8.evaluate(() => document.body.dataset.invertWorkers));
      const rms = Number(await p8.evaluate(() => document.body.dataset.rmsMedian));
      // the lower lip (MediaPipe 17) at the take's wide openings, against frame 0: the mouth opens with
      // the solved jaw (kept shut, the lip moves a few mm at most)
      const lip = async (f) => (await p8.evaluate((f) => window.facedynPositionsAt(f), f))[3 * 17 + 1];
      const y0 = await lip(0);
      let drop = 0;
      for (const f of [350, 400, 450, 600, 650, 950]) drop = Math.max(drop, (y0 - (await lip(f))) * 1000);
      assert(drop > 8, `the lower lip drops by at most ${drop.toFixed(1)} mm`);
      assert(rms > 0 && rms < 2, `RMS median ${rms} mm`);
      const res = (await p8.textContent('#results')) ?? '';
      assert(
        /jaw: .*solved by the inversion beside the commands/.test(res),
        `the results do not say the jaw was solved: ${res.slice(0, 200)}`,
      );
      console.log(
        `    no jaw markers: solved in ${workers} worker(s), RMS median ${rms.toFixed(3)} mm, the lower lip drops ${drop.toFixed(1)} mm at the wide openings`,
      );
      await ctx8.close();
    },
  );
}
