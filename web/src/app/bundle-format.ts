// A stimulus bundle's format (the app's *Export bundle* / *open a bundle*, and the embeddable player's
// `?bundle=`): a zip of `stimulus.txt` (the link's hash), `texture.png` (the photo the face is textured
// from) and `landmarks.json` (its 468 landmarks, x and y in 0…1 of the photo). A link cannot carry a
// photo; a bundle does.
import { strFromU8, unzipSync } from 'fflate';

export const MAX_BUNDLE = 64 * 1024 * 1024;

/** Texture coordinates from landmarks (v up, as the texture's rows run from the photo's bottom). */
export function uvFromLandmarks(points: Float32Array, vertexCount: number): Float32Array {
  const uv = new Float32Array(2 * vertexCount);
  for (let v = 0; v < Math.min(468, vertexCount); v++) uv.set([points[2 * v], 1 - points[2 * v + 1]], 2 * v);
  return uv;
}

/** Reads a bundle's files; throws with what is wrong. */
export async function readBundle(
  bytes: Uint8Array,
): Promise<{ hash: string; photo: { canvas: HTMLCanvasElement; points: Float32Array } | null }> {
  let files: Record<string, Uint8Array>;
  try {
    files = unzipSync(bytes, {
      filter: (f) => ['stimulus.txt', 'texture.png', 'landmarks.json'].includes(f.name) && f.originalSize <= MAX_BUNDLE,
    });
  } catch {
    throw new Error('the file is not a zip (a bundle is the zip that Export bundle writes)');
  }
  if (!files['stimulus.txt']) throw new Error('the bundle has no stimulus.txt');
  const hash = strFromU8(files['stimulus.txt']).trim();
  if (!!files['texture.png'] !== !!files['landmarks.json'])
    throw new Error('the bundle has a texture without its landmarks (or landmarks without a texture)');
  if (!files['texture.png']) return { hash, photo: null };
  let points: Float32Array;
  try {
    const a = JSON.parse(strFromU8(files['landmarks.json'])) as unknown;
    if (
      !Array.isArray(a) ||
      a.length !== 2 * 468 ||
      !a.every((v) => typeof v === 'number' && Number.isFinite(v) && v >= -1 && v <= 2)
    )
      throw new Error();
    points = Float32Array.from(a as number[]);
  } catch {
    throw new Error("the bundle's landmarks.json is not 936 numbers (x, y of 468 landmarks)");
  }
  let bitmap: ImageBitmap;
  try {
    bitmap = await createImageBitmap(new Blob([files['texture.png'].slice()], { type: 'image/png' }));
  } catch {
    throw new Error("the bundle's texture.png is not an image");
  }
  const canvas = document.createElement('canvas');
  [canvas.width, canvas.height] = [bitmap.width, bitmap.height];
  canvas.getContext('2d')!.drawImage(bitmap, 0, 0);
  return { hash, photo: { canvas, points } };
}
