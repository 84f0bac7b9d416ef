// A stimulus bundle read back: what is wrong with a bundle is said before anything is replaced; the
// landmarks' texture coordinates.
import { describe, expect, it } from 'vitest';
import { strToU8, zipSync } from 'fflate';
import { readBundle, uvFromLandmarks } from '../../web/src/app/bundle-format';

const link = strToU8('#s=1.abc\n');
const marks = strToU8(JSON.stringify(Array.from({ length: 936 }, (_, i) => (i % 2 ? 0.25 : 0.75))));

describe('stimulus bundle', () => {
  it('reads a link alone, and refuses a bundle by what is wrong', async () => {
    expect(await readBundle(zipSync({ 'stimulus.txt': link }))).toEqual({ hash: '#s=1.abc', photo: null });
    await expect(readBundle(strToU8('not a zip'))).rejects.toThrow(/not a zip/);
    await expect(readBundle(zipSync({ 'other.txt': link }))).rejects.toThrow(/no stimulus.txt/);
    await expect(readBundle(zipSync({ 'stimulus.txt': link, 'texture.png': new Uint8Array(8) }))).rejects.toThrow(
      /texture without its landmarks/,
    );
    await expect(readBundle(zipSync({ 'stimulus.txt': link, 'landmarks.json': marks }))).rejects.toThrow(
      /texture without its landmarks/,
    );
    for (const bad of ['[1,2]', 'x', JSON.stringify(Array(936).fill(null)), JSON.stringify(Array(936).fill(9))]) {
      await expect(
        readBundle(zipSync({ 'stimulus.txt': link, 'texture.png': new Uint8Array(8), 'landmarks.json': strToU8(bad) })),
      ).rejects.toThrow(/not 936 numbers/);
    }
  });
  it("gives each vertex its landmark's place in the photo, v up", () => {
    const uv = uvFromLandmarks(Float32Array.from(Array.from({ length: 936 }, (_, i) => (i % 2 ? 0.25 : 0.75))), 470);
    expect([uv[0], uv[1]]).toEqual([0.75, 0.75]);
    expect([uv[2 * 468], uv[2 * 469 + 1]]).toEqual([0, 0]);
  });
});
