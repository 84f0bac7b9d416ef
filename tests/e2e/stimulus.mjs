// Stimuli: the link replayed bit for bit in a fresh context, frame-exact export and a stimulus set,
// the embeddable player under Player.js, the jsPsych example, and a take whose jaw is solved.
import { OUT, assert, check, jawTrc } from './harness.mjs';
import { checkSetFiles } from './set-files.mjs';
import { writeFileSync } from 'node:fs';
import os from 'node:os';

/** Runs this part's checks in order (`t`: the run's browser, page and what the checks share). */
export async function run({ browser, context, page, url, shared, problems }) {
  await check('stimulus link: a fresh browser context replays it bit for bit', async () => {
    await page.waitForSelector('#invert:not([disabled])', { timeout: 60000 });
    await page.click('#invert');
    const started = await page.evaluate(() => document.body.dataset.invertDone);
    assert(
      started === '',
      `the inversion did not start: ${await page.textContent('#error')} / ${await page.textContent('#status')}`,
    );
    await page.waitForFunction(() => document.body.dataset.invertDone === '300', null, { timeout: 180000 });
    await page.click('#sec-stimulus summary');
    await page.fill('#cmd-scale', '0.8');
    await page.dispatchEvent('#cmd-scale', 'change');
    await page.fill('#bg-color', '#204060');
    await page.selectOption('#dot-region', 'lips');
    await page.click('#copy-link');
    await page.waitForFunction(() => !!document.body.dataset.link, null, { timeout: 5000 });
    const link = await page.evaluate(() => document.body.dataset.link);
    shared.link = link;
    const a = await page.evaluate(() => window.facedynPositionsAt(150));
    const ctx2 = await browser.newContext({ viewport: { width: 1000, height: 700 }, acceptDownloads: true });
    const p2 = await ctx2.newPage();
    p2.on('pageerror', (e) => problems.push(`page error (link): ${e.message}`));
    await p2.goto(link);
    await p2.waitForFunction(() => document.body.dataset.stimulus === '300', null, { timeout: 30000 });
    const b = await p2.evaluate(() => window.facedynPositionsAt(150));
    const bg = await p2.inputValue('#bg-color');
    assert(bg === '#204060', `the link's background came back as ${bg}`);
    const region = await p2.inputValue('#dot-region');
    assert(region === 'lips', `the link's dot region came back as ${region}`);
    assert(a.length === b.length && a.length > 1000, `lengths ${a.length} ${b.length}`);
    let diff = 0;
    for (let i = 0; i < a.length; i++) if (a[i] !== b[i]) diff++;
    assert(diff === 0, `${diff} of ${a.length} coordinates differ`);
    console.log(
      `    stimulus link: ${link.length} characters for 300 frames (5 s); 0 of ${a.length} coordinates differ at frame 150`,
    );
    // the stimulus as a video (MediaRecorder, WebM, at the data rate)
    await p2.evaluate(() => (document.getElementById('sec-stimulus').open = true));
    const [dl] = await Promise.all([p2.waitForEvent('download', { timeout: 60000 }), p2.click('#video')]);
    const path = await dl.path();
    const { statSync } = await import('node:fs');
    const size = statSync(path).size;
    assert(/\.webm$/.test(dl.suggestedFilename()) && size > 10000, `video ${dl.suggestedFilename()} ${size} bytes`);
    console.log(`    video: ${dl.suggestedFilename()}, ${(size / 1024).toFixed(0)} KB for 5 s`);
    shared.p2 = p2; // closed by the export check that follows
    shared.ctx2 = ctx2;
  });

  await check(
    'frame-exact export: the 300-frame stimulus at 60 fps has exactly 300 frames and its audio starts at the offset; a 2 × 2 set exports a manifest whose links replay',
    async () => {
      const p2 = shared.p2;
      assert(p2, 'no stimulus page from the check before');
      // the first page is done with (nothing below uses it): its playback loop would share the two cores
      // and the software renderer with the export and make its timing the machine's, not the export's
      await page.goto('about:blank');
      // a 1 s tone as the speech audio, 100 ms late
      const { writeFileSync, readFileSync } = await import('node:fs');
      const rate = 48000,
        n = rate,
        wav = Buffer.alloc(44 + 2 * n);
      wav.write('RIFF', 0);
      wav.writeUInt32LE(36 + 2 * n, 4);
      wav.write('WAVEfmt ', 8);
      wav.writeUInt32LE(16, 16);
      wav.writeUInt16LE(1, 20);
      wav.writeUInt16LE(1, 22);
      wav.writeUInt32LE(rate, 24);
      wav.writeUInt32LE(2 * rate, 28);
      wav.writeUInt16LE(2, 32);
      wav.writeUInt16LE(16, 34);
      wav.write('data', 36);
      wav.writeUInt32LE(2 * n, 40);
      for (let i = 0; i < n; i++)
        wav.writeInt16LE(Math.round(8000 * Math.sin((2 * Math.PI * 440 * i) / rate)), 44 + 2 * i);
      const tone = new URL('tone.wav', OUT).pathname;
      writeFileSync(tone, wav);
      await p2.setInputFiles('#audio', tone);
      await p2.fill('#audio-offset', '0.1');
      await p2.selectOption('#export-fps', '60');
      await p2.selectOption('#export-size', '640x480');
      const t0 = Date.now();
      const downloads = [];
      p2.on('download', (d) => downloads.push(d));
      await p2.click('#export-video');
      await p2.waitForFunction(
        () => document.body.dataset.exportFrames === '300' || !!document.body.dataset.lastError,
        null,
        { timeout: 120000 },
      );
      const err = await p2.evaluate(() => document.body.dataset.lastError);
      assert(!err, `export: ${err}`);
      const secs = (Date.now() - t0) / 1000;
      for (let i = 0; i < 50 && downloads.length < 2; i++) await new Promise((r) => setTimeout(r, 100));
      const vid = downloads.find((d) => /\.(mp4|webm)$/.test(d.suggestedFilename()));
      const csv = downloads.find((d) => /timing\.csv$/.test(d.suggestedFilename()));
      assert(vid && csv, `downloads ${downloads.map((d) => d.suggestedFilename())}`);
      // counted by an independent reader: mediabunny's demuxer, in Node
      const { Input, ALL_FORMATS, BufferSource, EncodedPacketSink } = await import('mediabunny');
      const input = new Input({ source: new BufferSource(readFileSync(await vid.path())), formats: ALL_FORMATS });
      const vt = await input.getPrimaryVideoTrack();
      let frames = 0;
      for await (const _ of new EncodedPacketSink(vt).packets()) frames++;
      const at = await input.getPrimaryAudioTrack();
      assert(at, 'no audio track');
      const first = await new EncodedPacketSink(at).getFirstPacket();
      // the first packet carries the codec's priming samples, which a decoder drops: Opus' pre-skip
      // (OpusHead bytes 10–11, at 48 kHz); the sound starts after them
      const cfg = await at.getDecoderConfig();
      const d = cfg?.description;
      const head = !d
        ? null
        : d instanceof ArrayBuffer
          ? new Uint8Array(d)
          : new Uint8Array(d.buffer, d.byteOffset, d.byteLength);
      assert(
        !head || String.fromCharCode(...head.slice(0, 8)) === 'OpusHead' || at.codec !== 'opus',
        'an Opus track without its OpusHead',
      );
      const preSkip = at.codec === 'opus' && head && head.length >= 12 ? (head[10] | (head[11] << 8)) / 48000 : 0;
      const audioStart = first.timestamp + preSkip;
      const rows = readFileSync(await csv.path(), 'utf8')
        .trim()
        .split('\n');
      const codec = await p2.evaluate(() => document.body.dataset.exportCodec);
      console.log(
        `    export: ${vid.suggestedFilename()} (${codec}), ${frames} video frames, audio from ${(audioStart * 1000).toFixed(2)} ms (first packet ${(first.timestamp * 1000).toFixed(2)} ms + priming ${(preSkip * 1000).toFixed(2)} ms), ${rows.length - 1} timing rows; ${secs.toFixed(1)} s for 5 s of stimulus (${(secs / 5).toFixed(2)} × real time)`,
      );
      assert(frames === 300, `${frames} frames in the video`);
      assert(
        vt.codedWidth === 640 && vt.codedHeight === 480,
        `the video is ${vt.codedWidth} × ${vt.codedHeight}, not the 640 × 480 chosen`,
      );
      assert(
        rows.length === 301 && rows[1] === '0,0.000000,0' && rows[300].startsWith('299,'),
        `timing CSV ${rows.length} lines`,
      );
      assert(Math.abs(audioStart - 0.1) <= 0.001, `the audio starts at ${audioStart} s, not 0.1 s`);
      shared.exportSeconds = secs;
      // a 2 × 2 stimulus set: a manifest whose links replay what its rows say
      await p2.fill('#set-scales', '1, 0.5');
      await p2.fill('#set-views', 'face, points');
      await p2.fill('#set-offsets', '0');
      const [man] = await Promise.all([p2.waitForEvent('download', { timeout: 10000 }), p2.click('#export-set')]);
      const lines = readFileSync(await man.path(), 'utf8')
        .trim()
        .split('\n');
      assert(
        lines.length === 5 &&
          lines[0] === 'file,link,command_scale,view,audio_offset_ms,duration_s,frames,face,head_motion',
        `manifest: ${lines.length} lines, ${lines[0]}`,
      );
      const last = lines[4].split(',');
      assert(
        last[2] === '0.5' && last[3] === 'points' && last[6] === '300',
        `row 4: ${lines[4].slice(0, 40)}… ${last.slice(2).join(',')}`,
      );
      const p3 = await shared.ctx2.newPage();
      await p3.goto(last[1]);
      await p3.waitForFunction(() => document.body.dataset.stimulus === '300', null, { timeout: 30000 });
      const [cs, vm] = [await p3.inputValue('#cmd-scale'), await p3.inputValue('#view-mode')];
      assert(cs === '0.5' && vm === 'points', `row 4's link opens with scale ${cs}, view ${vm}`);
      console.log(`    stimulus set: 4 stimuli in the manifest; row 4's link opens at command scale ${cs}, ${vm}`);
      await p3.close();
    },
  );

  await check(
    'a 2 × 2 stimulus set as files: 4 videos of exactly round(duration × fps) frames, their timing CSVs and a manifest naming them, in one zip after a Cancel and a resume that keeps the rows written; npm run render writes the same set from the manifest alone',
    async () => {
      try {
        assert(shared.p2, 'no stimulus page from the checks before');
        await checkSetFiles(shared.p2, new URL('tone.wav', OUT).pathname);
      } finally {
        await shared.ctx2?.close();
      }
    },
  );

  await check(
    'the embeddable player, framed by a page of another origin, speaks Player.js: ready, getDuration, play to ended',
    async () => {
      assert(shared.link.includes('#s='), 'no stimulus link from the check before');
      const embedUrl = `${url}embed.html${shared.link.slice(shared.link.indexOf('#'))}`;
      // the parent: another origin (another port), a few lines of the Player.js player side
      const parentHtml = `<!doctype html><body><iframe id="f" src="${embedUrl}" width="320" height="240"></iframe><script>
      window.log = [];
      const f = document.getElementById('f');
      const call = (method, value, listener) => f.contentWindow.postMessage(JSON.stringify({ context: 'player.js', method, value, listener }), '*');
      window.addEventListener('message', (e) => { try { window.log.push(JSON.parse(e.data)); } catch { window.log.push({ bad: String(e.data) }); } });
      f.addEventListener('load', () => { for (const ev of ['ready', 'play', 'ended']) call('addEventListener', ev, ev); });
      window.call = call;
    </script></body>`;
      const { createServer } = await import('node:http');
      const other = createServer((req, res) => res.writeHead(200, { 'content-type': 'text/html' }).end(parentHtml));
      await new Promise((r) => other.listen(0, '127.0.0.1', r));
      try {
        const pp = await context.newPage();
        pp.on('pageerror', (e) => problems.push(`page error (embed parent): ${e.message}`));
        await pp.goto(`http://localhost:${other.address().port}/`);
        const events = (name) => pp.evaluate((n) => window.log.filter((m) => m.event === n), name);
        await pp.waitForFunction(() => window.log.some((m) => m.event === 'ready'), null, { timeout: 30000 });
        const ready = (await events('ready'))[0];
        assert(ready.context === 'player.js' && ready.value.methods.includes('getDuration'), JSON.stringify(ready));
        // malformed calls are ignored: no answer, no error
        await pp.evaluate(() => {
          window.call('getDuration', undefined, 7);
          window.call('nope');
          window.call('setCurrentTime', 'x');
        });
        await pp.waitForFunction(() => window.log.some((m) => m.event === 'getDuration'), null, { timeout: 5000 });
        const d = (await events('getDuration'))[0];
        assert(
          Math.abs(d.value - 5) < 1e-9 && d.listener === 7,
          `getDuration answered ${JSON.stringify(d)} (the stimulus is 300 frames at 60 Hz)`,
        );
        await pp.evaluate(() => window.call('play'));
        await pp.waitForFunction(() => window.log.some((m) => m.event === 'ended'), null, { timeout: 60000 });
        assert((await events('play')).length === 1, 'one play event');
        await pp.evaluate(() => window.call('getCurrentTime', undefined, 't'));
        await pp.waitForFunction(() => window.log.some((m) => m.event === 'getCurrentTime'), null, { timeout: 5000 });
        const t = (await events('getCurrentTime'))[0];
        assert(t.value > 4.9, `at the end the time is ${t.value} s`);
        const frame = pp.frames().find((f) => f.url().includes('embed.html'));
        const shown = await frame.evaluate(() => [
          document.body.dataset.playerReady,
          document.body.dataset.playerEnded,
        ]);
        assert(shown[0] === '300' && shown[1] === '1', `embed dataset ${shown}`);
        console.log(
          `    embedded player: ready with ${shown[0]} frames, getDuration ${d.value} s, played to ended (time ${t.value.toFixed(3)} s)`,
        );
        await pp.close();
      } finally {
        other.close();
      }
    },
  );

  await check(
    'the example jsPsych experiment runs its three trials (amplitude 1 / 0.5, audio ±100 ms) to the data table',
    async () => {
      const pe = await context.newPage();
      pe.on('pageerror', (e) => problems.push(`page error (experiment): ${e.message}`));
      await pe.goto(`${url}example-experiment.html`);
      // answer F in the first trial once its face is playing
      await pe.waitForFunction(() => !!document.querySelector('iframe'), null, { timeout: 30000 });
      const player = await (await pe.waitForSelector('iframe')).contentFrame();
      await player.waitForFunction(() => Number(document.body.dataset.playerFrame ?? 0) > 10, null, { timeout: 30000 });
      await pe.keyboard.press('f');
      await pe.waitForFunction(() => document.body.dataset.experimentDone === '3', null, { timeout: 90000 });
      const rows = await pe.$$eval('#experiment-data tbody tr', (trs) =>
        trs.map((tr) => Array.from(tr.children).map((td) => td.textContent)),
      );
      const head = await pe.$$eval('#experiment-data thead th', (th) => th.map((x) => x.textContent));
      const col = (r, name) => r[head.indexOf(name)];
      assert(rows.length === 3, `${rows.length} rows`);
      assert(
        rows.map((r) => col(r, 'amplitude')).join() === '1,0.5,1' &&
          rows.map((r) => col(r, 'audio_offset_ms')).join() === '0,100,-100',
        JSON.stringify(rows),
      );
      assert(
        rows.every((r) => col(r, 'ended') === 'true' && Math.abs(Number(col(r, 'duration_s')) - 1.5) < 1e-9),
        JSON.stringify(rows),
      );
      assert(
        col(rows[0], 'response') === 'f' && Number(col(rows[0], 'rt')) > 0,
        `first trial: response ${col(rows[0], 'response')}, rt ${col(rows[0], 'rt')}`,
      );
      console.log(
        `    example experiment: 3 trials; trial 1 answered F at ${col(rows[0], 'rt')} ms after its first frame; audio played: ${rows.map((r) => col(r, 'audio_played')).join(', ')}`,
      );
      await pe.screenshot({ path: new URL('example-experiment.png', OUT).pathname });
      await pe.close();
    },
  );

  await check(
    'a take without jaw markers (JawMoCap without its chin markers): the inversion solves the jaw beside the commands, in segments, and the playback opens the mouth',
    async () => {
      const ctx8 = await browser.newContext({ viewport: { width: 1000, height: 700 } });
      const p8 = await ctx8.newPage();
      p8.on('pageerror', (e) => problems.push(`page error (no jaw markers): ${e.message}`));
      await p8.goto(url + '?fresh');
      await p8.waitForFunction(
        () => document.body.dataset.ready === '1' || Number(document.body.dataset.progressDone ?? 0) > 0,
        null,
        { timeout: 60000 },
      );
      // the Chin* columns taken out of the TRC: nothing below the lower lip rides with the jaw
      const lines = (await import('node:fs')).readFileSync(jawTrc, 'utf8').split('\n');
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
