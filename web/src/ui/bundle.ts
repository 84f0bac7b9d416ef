// A stimulus bundle: a link cannot carry a photo, so *Export bundle* writes a zip of the stimulus link
// (`stimulus.txt`, its hash), the photo the face is textured from (`texture.png`) and the photo's 468
// landmarks (`landmarks.json`, x and y in 0…1 of the photo); *Open bundle* reads one back: the stimulus
// plays, textured. Every file is checked before anything is replaced.
import { strToU8, zipSync } from 'fflate';
import { MAX_BUNDLE, readBundle } from '../app/bundle-format';
import { download } from '../page/dom';
import { $, body, client, showError, status } from '../page/page';
import type { App } from '../app/app';
import { baseName } from '../app/derived';
import { makeLink } from '../app/link';

/** Wires *Export bundle* and *open a bundle* (main.ts calls it once). */
export function createBundlePanel(app: App) {
  $('export-bundle').addEventListener('click', async () => {
    const s = app.commands.stimulus.call();
    if (!s) return showError('bundle', 'invert a recording or open a stimulus first');
    let files: Record<string, Uint8Array>;
    try {
      files = { 'stimulus.txt': strToU8(`#${(await makeLink(client, s)).hash}\n`) };
    } catch (e) {
      return showError('bundle', e instanceof Error ? e.message : String(e));
    }
    const p = app.photo.get();
    if (p) {
      const png = await new Promise<Blob | null>((r) => p.canvas.toBlob(r, 'image/png'));
      if (!png) return showError('bundle', 'the photo could not be written as PNG');
      files['texture.png'] = new Uint8Array(await png.arrayBuffer());
      files['landmarks.json'] = strToU8(JSON.stringify(Array.from(p.points)));
    }
    download(`${baseName(app)}-bundle.zip`, zipSync(files, { level: 6 }), 'application/zip');
    status.textContent = `bundle saved: the stimulus link${p ? ', the photo and its landmarks' : ' (no photo: it plays untextured)'}`;
  });
  $('bundle').addEventListener('change', async (ev) => {
    const input = ev.target as HTMLInputElement;
    const file = input.files?.[0];
    input.value = '';
    if (!file) return;
    if (file.size > MAX_BUNDLE)
      return showError(
        'bundle',
        `${file.name} is ${(file.size / 2 ** 20).toFixed(0)} MB; bundles over ${MAX_BUNDLE >> 20} MB are refused`,
      );
    try {
      const b = await readBundle(new Uint8Array(await file.arrayBuffer()));
      // the bundle's stimulus replaces what the page had (the recording and everything after it) once
      // its link is read
      if (!(await app.commands.openLink.call({ hash: b.hash, rebuild: true }))) return;
      history.replaceState(null, '', b.hash);
      if (b.photo) app.photo.set(b.photo);
      body.bundle = b.photo ? 'photo' : 'link';
      status.textContent = `bundle ${file.name}: the stimulus${b.photo ? ', textured from its photo' : ''}`;
    } catch (e) {
      showError('bundle', e instanceof Error ? e.message : String(e));
    }
  });
}
