// A stimulus set exported as files, in the page (one zip; a folder of another set refused) and by
// `npm run render` from the manifest alone: every video counted by mediabunny's demuxer, the timing
// CSVs, the manifest's video column; a cancelled export resumed keeps the rows it had written.
import { OUT, assert } from './harness.mjs';
import { execFile } from 'node:child_process';
import { mkdirSync, readFileSync, readdirSync, rmSync, writeFileSync } from 'node:fs';
import { createHash } from 'node:crypto';
import { join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { promisify } from 'node:util';

const sha = (bytes) => createHash('sha256').update(bytes).digest('hex');

/** Video frames in `bytes` and whether it has an audio track, by mediabunny's demuxer in Node. */
async function demux(bytes) {
  const { Input, ALL_FORMATS, BufferSource, EncodedPacketSink } = await import('mediabunny');
  const input = new Input({ source: new BufferSource(bytes), formats: ALL_FORMATS });
  let frames = 0;
  for await (const _ of new EncodedPacketSink(await input.getPrimaryVideoTrack()).packets()) frames++;
  const at = await input.getPrimaryAudioTrack();
  return { frames, audio: !!at };
}

/** Checks a set's files (name → bytes): `rows` videos of `frames` frames, their timing CSVs, the
 * manifest naming them; returns the manifest's lines. */
async function checkSet(files, rows, frames, where) {
  const manifest = new TextDecoder().decode(files['manifest.csv']).trim().split('\n');
  assert(manifest.length === rows + 1 && manifest[0].endsWith(',video'), `${where}: manifest ${manifest[0]}`);
  for (const line of manifest.slice(1)) {
    const c = line.split(',');
    const video = c[c.length - 1];
    assert(files[video], `${where}: the manifest names ${video}, which is not there`);
    const d = await demux(files[video]);
    assert(
      d.frames === frames && d.audio,
      `${where}: ${video} has ${d.frames} frames (audio ${d.audio}), not ${frames}`,
    );
    const timing = new TextDecoder().decode(files[`${c[0]}-timing.csv`]).trim().split('\n');
    assert(timing.length === frames + 1 && timing[1] === '0,0.000000,0', `${where}: ${c[0]}'s timing CSV`);
  }
  return manifest;
}

/** The staging folder's files of the page's set export (name → sha-256), read in the page. */
const staged = (p) =>
  p.evaluate(async () => {
    const root = await navigator.storage.getDirectory();
    const out = {};
    for await (const [name, dir] of root.entries()) {
      if (!name.startsWith('facedyn-set-') || dir.kind !== 'directory') continue;
      for await (const [f, h] of dir.entries()) {
        const d = await crypto.subtle.digest('SHA-256', await (await h.getFile()).arrayBuffer());
        out[f] = Array.from(new Uint8Array(d), (b) => b.toString(16).padStart(2, '0')).join('');
      }
    }
    return out;
  });

/** In page `p` (a stimulus of 300 frames at 60 Hz, the speech audio `tone` chosen): the set as files. */
export async function checkSetFiles(p, tone) {
  await p.selectOption('#export-fps', '25');
  await p.selectOption('#export-size', '640x480');
  await p.fill('#audio-offset', '0');
  await p.fill('#set-scales', '1, 0.5');
  await p.fill('#set-views', 'face, points');
  await p.fill('#set-offsets', '100');
  const frames = 125; // 5 s at 25 fps
  // a folder holding another set is refused and left as it was (the picker stubbed by a private folder)
  await p.evaluate(async () => {
    const root = await navigator.storage.getDirectory();
    const d = await root.getDirectoryHandle('picked-other', { create: true });
    const w = await (await d.getFileHandle('manifest.csv', { create: true })).createWritable();
    await w.write('file,link\nother,#s=1.x\n');
    await w.close();
    window.showDirectoryPicker = async () => d;
    delete document.body.dataset.lastError;
  });
  await p.selectOption('#set-target', 'folder');
  await p.click('#export-set-files');
  await p.waitForFunction(() => !!document.body.dataset.lastError, null, { timeout: 30000 });
  const refused = await p.evaluate(() => document.body.dataset.lastError);
  assert(/holds another set/.test(refused), `a folder of another set: ${refused}`);
  const left = await p.evaluate(async () => {
    const d = await (await navigator.storage.getDirectory()).getDirectoryHandle('picked-other');
    const names = [];
    for await (const k of d.keys()) names.push(k);
    return names;
  });
  assert(left.length === 1 && left[0] === 'manifest.csv', `the other set's folder now holds ${left}`);

  // one zip: cancelled once two rows are written, then resumed
  await p.selectOption('#set-target', 'zip');
  await p.evaluate(() => delete document.body.dataset.lastError);
  const t0 = Date.now();
  await p.click('#export-set-files');
  await p.waitForFunction(() => document.body.dataset.setWritten === '2', null, { timeout: 300000 });
  await p.click('#set-cancel');
  await p.waitForFunction(() => !!document.body.dataset.setCancelled || !!document.body.dataset.lastError, null, {
    timeout: 60000,
  });
  const err = await p.evaluate(() => document.body.dataset.lastError);
  assert(!err, `set export: ${err}`);
  const cancelled = await p.evaluate(() => document.body.dataset.setCancelled);
  const before = await staged(p);
  assert(
    Number(cancelled) >= 2 && Object.keys(before).some((n) => /^stimulus-002\.(mp4|webm)$/.test(n)),
    `cancelled with ${cancelled} rows; staged ${JSON.stringify(Object.keys(before))}`,
  );
  const downloads = [];
  p.on('download', (d) => downloads.push(d));
  await p.click('#export-set-files');
  await p.waitForFunction(() => !!document.body.dataset.setDone || !!document.body.dataset.lastError, null, {
    timeout: 300000,
  });
  const secs = (Date.now() - t0) / 1000;
  const [done, kept, written, err2] = await p.evaluate(() => {
    const b = document.body.dataset;
    return [b.setDone, b.setKept, b.setWritten, b.lastError];
  });
  assert(!err2 && done === 'zip', `resumed set: ${err2 ?? done}`);
  assert(kept === cancelled && Number(kept) + Number(written) === 4, `kept ${kept}, written ${written}`);
  for (let i = 0; i < 50 && downloads.length < 1; i++) await new Promise((r) => setTimeout(r, 100));
  const zip = downloads.find((d) => /-set\.zip$/.test(d.suggestedFilename()));
  assert(zip, `downloads ${downloads.map((d) => d.suggestedFilename())}`);
  const { unzipSync } = await import('fflate');
  const files = unzipSync(readFileSync(await zip.path()));
  const names = Object.keys(files).sort();
  assert(names.length === 10, `the zip holds ${names}`);
  const manifest = await checkSet(files, 4, frames, 'page');
  for (const name of Object.keys(before).filter((n) => /^stimulus-00[12]/.test(n)))
    assert(sha(files[name]) === before[name], `${name} was not kept as written before the cancel`);
  assert((await staged(p))['manifest.csv'] === undefined, 'the staging folder stayed after the zip');
  console.log(
    `    set as videos: ${names.length} files in the zip (4 × ${frames} frames, ${frames} timing rows each, set.json, manifest with a video column); cancelled with ${cancelled} rows written, resumed keeping ${kept} byte for byte; ${secs.toFixed(0)} s`,
  );

  // npm run render: the same files from the manifest alone (the page is done with: its playback would
  // share the two cores with the render's own browser)
  await p.goto('about:blank');
  const dir = fileURLToPath(new URL('render-set/', OUT));
  rmSync(dir, { recursive: true, force: true });
  mkdirSync(dir, { recursive: true });
  const manifestFile = join(dir, '..', 'render-manifest.csv');
  // the manifest as the page's Export set wrote it (no video column), links of this page's origin
  writeFileSync(manifestFile, manifest.map((l) => l.replace(/,[^,]*$/, '')).join('\n') + '\n');
  const render = (out) =>
    promisify(execFile)(
      'node',
      [
        fileURLToPath(new URL('../../scripts/render.mjs', import.meta.url)),
        manifestFile,
        '--out',
        out,
        '--audio',
        tone,
        '--fps',
        '25',
        '--size',
        '640x480',
      ],
      { timeout: 600000 },
    );
  const t1 = Date.now();
  await render(dir);
  const rendered = Object.fromEntries(readdirSync(dir).map((n) => [n, readFileSync(join(dir, n))]));
  assert(Object.keys(rendered).sort().join() === names.join(), `render wrote ${Object.keys(rendered).sort()}`);
  await checkSet(rendered, 4, frames, 'render');
  for (const n of names.filter((n) => !/\.(mp4|webm)$/.test(n)))
    assert(sha(rendered[n]) === sha(files[n]), `render's ${n} differs from the page's`);
  // the encoder need not be deterministic: how many videos came out the same bytes is reported, not required
  const same = names.filter((n) => /\.(mp4|webm)$/.test(n) && sha(rendered[n]) === sha(files[n])).length;
  const again = await render(dir);
  assert(/4 kept from before/.test(again.stdout), `render again: ${again.stdout.trim()}`);
  // a folder of another set is refused by the script too, and left as it was
  writeFileSync(join(dir, 'manifest.csv'), 'file,link\nother,#s=1.x\n');
  const other = await render(dir).then(
    () => null,
    (e) => e.stderr,
  );
  assert(/holds another set/.test(other ?? ''), `render into another set's folder: ${other}`);
  console.log(
    `    npm run render: the same 10 files from the manifest (manifest, set.json and timing CSVs byte for byte, 4 × ${frames} frames, ${same} of 4 videos the same bytes) in ${((Date.now() - t1) / 1000).toFixed(0)} s; run again, 4 rows kept; another set's folder refused`,
  );
}
