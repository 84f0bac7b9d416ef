// The face textured from a photo of the talker: MediaPipe's face mesh finds the photo's 468 landmarks
// (in `landmarks.html`, framed here: it needs 'unsafe-eval', which this page's policy does not allow),
// and each epidermal vertex — the model's vertices are MediaPipe's, id for id — takes its landmark's
// place in the photo as texture coordinates. A link cannot carry a photo: a stimulus plays untextured
// without it.
//
// For scripts and tests: `document.body.dataset.photo` (landmarks found, "468") and `photoError`.
import type { App } from '../app/app';
import { uvFromLandmarks } from '../app/bundle-format';
import { $, body, showError, status, viewer } from '../page/page';

let frame: { el: HTMLIFrameElement; ready: Promise<void> } | null = null;
const waiting = new Map<number, { resolve: (p: Float32Array) => void; reject: (e: Error) => void }>();
let nextId = 1;
let readyResolve: (() => void) | null = null;

function landmarksFrame() {
  if (!frame) {
    const el = document.createElement('iframe');
    el.src = 'landmarks.html';
    el.title = 'face landmarks';
    el.hidden = true;
    const ready = new Promise<void>((r) => (readyResolve = r));
    document.body.appendChild(el);
    frame = { el, ready };
  }
  return frame;
}

/** The 468 landmarks of the face in `image` (x, y in 0…1 of its width and height). */
export async function photoLandmarks(image: ImageBitmap): Promise<Float32Array> {
  const f = landmarksFrame();
  await f.ready;
  const id = nextId++;
  return new Promise((resolve, reject) => {
    waiting.set(id, { resolve, reject });
    f.el.contentWindow!.postMessage({ type: 'detect', id, image }, location.origin, [image]);
  });
}

const MAX_SIDE = 2048;

/** Wires the face photo: its file input, its removal, and the landmark finder's replies; the face is
 * textured from the model's photo (this panel's, or a bundle's) (main.ts calls it once). */
export function createPhotoPanel(app: App) {
  app.photo.subscribe((p) => {
    if (p) {
      viewer.setTexture(p.canvas, uvFromLandmarks(p.points, app.engine.get()?.info.nodes_per_layer ?? 468));
      body.photo = '468';
    } else {
      viewer.setTexture(null, null);
      delete body.photo;
    }
    ($('photo-clear') as HTMLButtonElement).disabled = !p;
  });
  window.addEventListener('message', (ev: MessageEvent) => {
    if (!frame || ev.origin !== location.origin || ev.source !== frame.el.contentWindow) return;
    const m = ev.data as { type?: string; id?: number; points?: unknown; message?: unknown };
    if (m?.type === 'ready') return readyResolve?.();
    const w = typeof m?.id === 'number' ? waiting.get(m.id) : undefined;
    if (!w) return;
    waiting.delete(m.id!);
    if (m.type === 'landmarks' && m.points instanceof Float32Array && m.points.length === 2 * 468) w.resolve(m.points);
    else w.reject(new Error(typeof m.message === 'string' ? m.message : 'the face mesh gave no landmarks'));
  });
  $('photo').addEventListener('change', async (ev) => {
    const input = ev.target as HTMLInputElement;
    const file = input.files?.[0];
    if (!file) return;
    delete body.photo;
    delete body.photoError;
    let bitmap: ImageBitmap;
    try {
      bitmap = await createImageBitmap(file);
    } catch {
      body.photoError = '1';
      return showError('photo', `${file.name} is not an image this browser can read`);
    }
    // the texture, at most 2048 pixels a side
    const k = Math.min(1, MAX_SIDE / Math.max(bitmap.width, bitmap.height));
    const canvas = document.createElement('canvas');
    [canvas.width, canvas.height] = [
      Math.max(1, Math.round(bitmap.width * k)),
      Math.max(1, Math.round(bitmap.height * k)),
    ];
    canvas.getContext('2d')!.drawImage(bitmap, 0, 0, canvas.width, canvas.height);
    status.textContent = `finding the face in ${file.name}…`;
    try {
      app.photo.set({ canvas, points: await photoLandmarks(bitmap) });
      status.textContent = `the face is textured from ${file.name} (468 landmarks found)`;
    } catch (e) {
      body.photoError = '1';
      showError('photo', e instanceof Error ? e.message : String(e));
    } finally {
      input.value = '';
    }
  });
  $('photo-clear').addEventListener('click', () => {
    app.photo.set(null);
    status.textContent = 'the photo texture is removed';
  });
}
