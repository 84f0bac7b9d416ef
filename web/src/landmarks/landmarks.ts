// The photo texture's landmarks: MediaPipe's face mesh (the package the project has, served by the site
// from mediapipe/) finds the 468 landmarks of the face in a photo. This page is framed by the app and
// answers its messages only: { type: 'detect', id, image: ImageBitmap } → { type: 'landmarks', id,
// points: Float32Array (x, y per landmark, 0…1 of the image's width and height) } or { type: 'error',
// id, message }. Anything else, or from anywhere but the page that framed it, is ignored.

interface FaceMeshResults {
  multiFaceLandmarks?: { x: number; y: number; z: number }[][];
}
interface FaceMesh {
  setOptions(o: Record<string, unknown>): void;
  onResults(cb: (r: FaceMeshResults) => void): void;
  send(input: { image: HTMLCanvasElement }): Promise<void>;
  initialize(): Promise<void>;
}

let mesh: Promise<FaceMesh> | null = null;

/** The face mesh, loaded once: a global script (not a module), so added as a script element. */
function faceMesh(): Promise<FaceMesh> {
  mesh ??= new Promise<void>((resolve, reject) => {
    const s = document.createElement('script');
    s.src = 'mediapipe/face_mesh.js';
    s.onload = () => resolve();
    s.onerror = () => reject(new Error('the face mesh (mediapipe/face_mesh.js) could not be loaded'));
    document.head.appendChild(s);
  }).then(async () => {
    const Ctor = (window as unknown as { FaceMesh: new (o: { locateFile: (f: string) => string }) => FaceMesh })
      .FaceMesh;
    const fm = new Ctor({ locateFile: (f) => `mediapipe/${f}` });
    // the CPU path: the same landmarks on machines without a GPU (and, measured in headless chromium with
    // software GL, 0.5 s a photo against 2.4 s on the GL path). minDetectionConfidence is not set: the
    // package rewrites the detector's options with it and its graph then fails (num_classes lost)
    fm.setOptions({ maxNumFaces: 1, refineLandmarks: false, useCpuInference: true });
    await fm.initialize();
    return fm;
  });
  return mesh;
}

async function detect(image: ImageBitmap): Promise<Float32Array> {
  const fm = await faceMesh();
  const canvas = document.createElement('canvas');
  [canvas.width, canvas.height] = [image.width, image.height];
  canvas.getContext('2d')!.drawImage(image, 0, 0);
  const got = new Promise<FaceMeshResults>((resolve) => fm.onResults(resolve));
  await fm.send({ image: canvas });
  const lm = (await got).multiFaceLandmarks?.[0];
  if (!lm || lm.length < 468)
    throw new Error('no face was found in the photo (a frontal photo with the whole face, evenly lit, works best)');
  const out = new Float32Array(2 * 468);
  for (let k = 0; k < 468; k++) out.set([lm[k].x, lm[k].y], 2 * k);
  if (!out.every(Number.isFinite)) throw new Error('the face mesh gave non-finite landmarks');
  return out;
}

window.addEventListener('message', async (ev: MessageEvent) => {
  if (ev.origin !== location.origin || ev.source !== window.parent) return;
  const m = ev.data as { type?: unknown; id?: unknown; image?: unknown };
  if (!m || m.type !== 'detect' || typeof m.id !== 'number' || !(m.image instanceof ImageBitmap)) return;
  try {
    const points = await detect(m.image);
    window.parent.postMessage({ type: 'landmarks', id: m.id, points }, location.origin, [points.buffer]);
  } catch (e) {
    window.parent.postMessage(
      { type: 'error', id: m.id, message: e instanceof Error ? e.message : String(e) },
      location.origin,
    );
  }
});
window.parent.postMessage({ type: 'ready' }, location.origin);
