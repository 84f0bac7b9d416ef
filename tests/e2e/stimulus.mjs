// Stimuli: JawMoCap's link replayed bit for bit in a fresh context, as a video, frame-exact export with
// the speech audio at an offset, a stimulus set's manifest, and the set as files.
import { OUT, assert, check, jawMoCapLink, newPage, openStill } from './harness.mjs';
import { checkSetFiles } from './set-files.mjs';

export const name = 'stimulus';

/** Runs this journey's checks in order: a page makes the link, a page of another context opens it and
 * the exports run there (`t`: the run's browser, site and errors). */
export async function run(t) {
  /** the context and page that opened the link */
  let ctx2 = null;
  let p2 = null;
  await check('stimulus link: a fresh browser context replays it bit for bit', async () => {
    const maker = await newPage(t, 'stimulus', { viewport: { width: 1280, height: 800 } });
    const page = maker.page;
    await openStill(page, t.url);
    const link = await jawMoCapLink(page);
    t.rememberLink(link);
    const a = await page.evaluate(() => window.facedynPositionsAt(150));
    // the page it was made in is done with: its playback loop would share the two cores and the
    // software renderer with the exports below and make their timing the machine's
    await maker.context.close();
    ({ context: ctx2, page: p2 } = await newPage(t, 'link'));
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
  });

  await check(
    'frame-exact export: the 300-frame stimulus at 60 fps has exactly 300 frames and its audio starts at the offset; a 2 × 2 set exports a manifest whose links replay',
    async () => {
      assert(p2, 'no stimulus page from the check before');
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
      // the export's time by phase, mean ms per frame (the benchmark reads them): each a finite time,
      // together no more than the export took
      const phases = JSON.parse((await p2.evaluate(() => document.body.dataset.exportPhasesMs)) ?? 'null');
      const spent = phases ? [phases.frame, phases.draw, phases.encode] : [];
      assert(
        spent.length === 3 &&
          spent.every((v) => Number.isFinite(v) && v >= 0) &&
          (spent[0] + spent[1] + spent[2]) * 300 <= secs * 1000,
        `the export's phases ${JSON.stringify(phases)} for ${secs.toFixed(1)} s`,
      );
      console.log(
        `    export: ${vid.suggestedFilename()} (${codec}), ${frames} video frames, audio from ${(audioStart * 1000).toFixed(2)} ms (first packet ${(first.timestamp * 1000).toFixed(2)} ms + priming ${(preSkip * 1000).toFixed(2)} ms), ${rows.length - 1} timing rows; ${secs.toFixed(1)} s for 5 s of stimulus (${(secs / 5).toFixed(2)} × real time: ${phases.frame} ms per frame waiting for the worker's frame, ${phases.draw} drawing, ${phases.encode} to the encoder)`,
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
      const p3 = await ctx2.newPage();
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
        assert(p2, 'no stimulus page from the checks before');
        await checkSetFiles(p2, new URL('tone.wav', OUT).pathname);
      } finally {
        await ctx2?.close();
      }
    },
  );
}
