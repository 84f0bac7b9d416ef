// npm run render -- MANIFEST.csv --out DIR [--audio FILE] [--fps 60] [--size 1280x720]
//
// A stimulus set's videos on a lab's render machine: each row of a manifest that the page's Export set
// wrote is opened by its link in the built page (headless Debian chromium, as the tests run it) and
// exported there frame-exact (the page's own Export video: the same renderer as the page's Export set
// as videos), with the speech audio at the row's offset. DIR gets what the page's set export writes:
// `stimulus-001.mp4` (or `.webm`) and `stimulus-001-timing.csv` per row, `manifest.csv` with a `video`
// column naming them, and `set.json` (the encoding). Run again on the same DIR, the rows already there
// are kept and the rest rendered (resume); a DIR holding another set is refused and left as it was.
import { existsSync, mkdirSync, readFileSync, readdirSync, writeFileSync } from 'node:fs';
import { basename, join, resolve } from 'node:path';
import { parseArgs } from 'node:util';
import { fileURLToPath } from 'node:url';
import { launchChromium } from './chromium.mjs';
import { startServer } from './serve.mjs';

const USAGE = 'usage: npm run render -- MANIFEST.csv --out DIR [--audio FILE] [--fps 25|30|50|60] [--size 1280x720]';
const SIZES = ['640x480', '1280x720', '1920x1080'];

function fail(message) {
  console.error(`render: ${message}`);
  process.exit(1);
}

/** The command line, checked: a message names what is wrong. */
function options() {
  let a;
  try {
    a = parseArgs({
      allowPositionals: true,
      options: {
        out: { type: 'string' },
        audio: { type: 'string' },
        fps: { type: 'string', default: '60' },
        size: { type: 'string', default: '1280x720' },
      },
    });
  } catch (e) {
    fail(`${e.message}\n${USAGE}`);
  }
  const [manifest] = a.positionals;
  if (!manifest || !a.values.out || a.positionals.length !== 1) fail(USAGE);
  if (!existsSync(manifest)) fail(`no manifest at ${manifest}`);
  if (a.values.audio && !existsSync(a.values.audio)) fail(`no audio file at ${a.values.audio}`);
  if (!['25', '30', '50', '60'].includes(a.values.fps)) fail(`--fps ${a.values.fps}: one of 25, 30, 50, 60`);
  if (!SIZES.includes(a.values.size)) fail(`--size ${a.values.size}: one of ${SIZES.join(', ')}`);
  const [w, h] = a.values.size.split('x').map(Number);
  return {
    manifest,
    out: resolve(a.values.out),
    audio: a.values.audio ?? null,
    fps: Number(a.values.fps),
    size: [w, h],
  };
}

/** The manifest as the page writes it for a set of `ext` videos: its rows with the `video` column. */
function manifestWithVideos(text, rows, ext) {
  const lines = text.split(/\r?\n/).filter((l) => l.trim() !== '');
  const head = lines[0].split(',');
  const v = head.indexOf('video');
  const drop = (l) =>
    v < 0
      ? l
      : l
          .split(',')
          .filter((_, i) => i !== v)
          .join(',');
  const body = lines.slice(1).map((l, k) => `${drop(l)},${rows[k].file}.${ext}`);
  return [`${drop(lines[0])},video`, ...body].join('\n') + '\n';
}

/** Rows already in DIR (video and timing CSV both there), or a message when DIR holds another set. */
function kept(out, rows, text, settingsKey) {
  const present = new Set(existsSync(out) ? readdirSync(out) : []);
  const ext = (r) => ['mp4', 'webm'].find((e) => present.has(`${r.file}.${e}`));
  if (present.has('manifest.csv')) {
    const had = readFileSync(join(out, 'manifest.csv'), 'utf8');
    const same = ['mp4', 'webm'].some((e) => manifestWithVideos(text, rows, e) === had);
    const s = present.has('set.json') ? JSON.parse(readFileSync(join(out, 'set.json'), 'utf8')) : null;
    if (!same || !s || JSON.stringify([s.size, s.fps, s.audio]) !== settingsKey)
      return `${out} holds another set (its manifest.csv or set.json differ: other stimuli, size, fps or audio): choose an empty folder`;
  } else {
    const clash = rows.find((r) => ext(r) || present.has(`${r.file}-timing.csv`));
    if (clash) return `${out} holds files of ${clash.file} but no manifest.csv: choose an empty folder`;
  }
  return new Set(rows.filter((r) => ext(r) && present.has(`${r.file}-timing.csv`)).map((r) => r.file));
}

/** Opens one row's link in `page` (loaded the first time; then by its hash, as a link pasted into the
 * open page) and exports its video there; returns the codec (`mp4:avc+aac`). */
async function renderRow(page, site, row, o) {
  const hash = row.link.slice(row.link.indexOf('#'));
  const fresh = !page.url().startsWith(site);
  if (fresh) await page.goto(`${site}${hash}`);
  else
    await page.evaluate((h) => {
      delete document.body.dataset.stimulus;
      location.hash = h;
    }, hash);
  await page.waitForFunction(
    (n) => document.body.dataset.stimulus === String(n) || !!document.body.dataset.lastError,
    row.frames,
    { timeout: 120000 },
  );
  const linkError = await page.evaluate(() => document.body.dataset.lastError);
  if (linkError) throw new Error(linkError);
  if (fresh) {
    // the audio, fps and size stay chosen across the links opened after
    await page.evaluate(() => (document.getElementById('sec-stimulus').open = true));
    if (o.audio) await page.setInputFiles('#audio', o.audio);
    await page.selectOption('#export-fps', String(o.fps));
    await page.selectOption('#export-size', o.size.join('x'));
  }
  await page.fill('#audio-offset', String(row.audioOffsetMs / 1000));
  const downloads = [];
  const saved = (d) => downloads.push(d);
  page.on('download', saved);
  try {
    await page.evaluate(() => delete document.body.dataset.exportFrames);
    await page.click('#export-video');
    await page.waitForFunction(() => !!document.body.dataset.exportFrames || !!document.body.dataset.lastError, null, {
      timeout: 1800000,
    });
    const err = await page.evaluate(() => document.body.dataset.lastError);
    if (err) throw new Error(err);
    for (let i = 0; i < 100 && downloads.length < 2; i++) await new Promise((r) => setTimeout(r, 100));
  } finally {
    page.off('download', saved);
  }
  const video = downloads.find((d) => /\.(mp4|webm)$/.test(d.suggestedFilename()));
  const timing = downloads.find((d) => /-timing\.csv$/.test(d.suggestedFilename()));
  if (!video || !timing) throw new Error(`the page saved ${downloads.map((d) => d.suggestedFilename()).join(', ')}`);
  const ext = video.suggestedFilename().split('.').pop();
  // the timing CSV first: a row counts as written once its video is there too
  await timing.saveAs(join(o.out, `${row.file}-timing.csv`));
  await video.saveAs(join(o.out, `${row.file}.${ext}`));
  return page.evaluate(() => document.body.dataset.exportCodec);
}

async function main() {
  const o = options();
  const dist = fileURLToPath(new URL('../dist/index.html', import.meta.url));
  if (!existsSync(dist)) fail('dist/index.html is missing: run `npm run build` (or `npm start`) first');
  const text = readFileSync(o.manifest, 'utf8');
  const server = await startServer(0, true);
  const site = `http://localhost:${server.address().port}/`;
  const browser = await launchChromium();
  try {
    const context = await browser.newContext({ viewport: { width: 1000, height: 700 }, acceptDownloads: true });
    const first = await context.newPage();
    await first.goto(site);
    await first.waitForFunction(() => document.body.dataset.ready === '1', null, { timeout: 120000 });
    // the page reads the manifest (the same checks as in the page): a message names the line
    const rows = await first.evaluate((t) => {
      try {
        return window.facedynReadManifest(t);
      } catch (e) {
        return String(e instanceof Error ? e.message : e);
      }
    }, text);
    await first.close();
    if (typeof rows === 'string') fail(`${o.manifest}: ${rows}`);
    const audioName = o.audio ? basename(o.audio) : null;
    const have = kept(o.out, rows, text, JSON.stringify([o.size, o.fps, audioName]));
    if (typeof have === 'string') fail(have);
    mkdirSync(o.out, { recursive: true });
    let codec = null;
    const t0 = Date.now();
    const page = await context.newPage();
    const problems = [];
    page.on('pageerror', (e) => problems.push(e.message));
    for (const [k, row] of rows.entries()) {
      if (have.has(row.file)) continue;
      try {
        codec = await renderRow(page, site, row, o);
      } catch (e) {
        fail(`${row.file}: ${e.message}${problems.length ? ` (${problems.join('; ')})` : ''}`);
      }
      console.log(`  ${row.file}: ${codec} (${k + 1} of ${rows.length}, ${((Date.now() - t0) / 1000).toFixed(0)} s)`);
    }
    const old = existsSync(join(o.out, 'set.json')) ? JSON.parse(readFileSync(join(o.out, 'set.json'), 'utf8')) : null;
    const video = codec ? codec.split(':')[1].split('+')[0] : old.video;
    const ext = codec
      ? codec.split(':')[0]
      : ['mp4', 'webm'].find((e) => existsSync(join(o.out, `${rows[0].file}.${e}`)));
    writeFileSync(join(o.out, 'manifest.csv'), manifestWithVideos(text, rows, ext));
    writeFileSync(
      join(o.out, 'set.json'),
      JSON.stringify({ size: o.size, fps: o.fps, video, audio: audioName }) + '\n',
    );
    console.log(`render: ${rows.length} videos and timing CSVs in ${o.out} (${have.size} kept from before)`);
  } finally {
    await browser.close();
    server.close();
  }
}

await main();
