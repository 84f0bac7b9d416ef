// A stimulus set's rows, manifest and files: every combination in order, links that decode to what the
// row says, the `video` column, the manifest read back (and refused by line), and which rows a resume
// keeps. The links are the core's (as the page's worker makes them).
import { describe, expect, it } from 'vitest';
import type { Stimulus } from '../../web/src/app/link';
import { decodeStimulus, encodeStimulus } from '../../web/src/worker/link-codec';
import { loadCore } from './load';
import { paperStimulus } from './stimulus-fixture';
import {
  MANIFEST_COLUMNS,
  manifestCsv,
  parseManifest,
  rowsToWrite,
  setRows,
  timingName,
  videoName,
} from '../../web/src/app/stimulus-set';

loadCore();
const encode = async (s: Stimulus) => encodeStimulus(s);

function base(frames = 120): Stimulus {
  const c = new Float64Array(7 * frames).map((_, i) => 0.5 + 0.4 * Math.sin(0.01 * i));
  const j = new Float64Array(frames).map((_, f) => 0.1 * Math.sin(0.03 * f));
  return paperStimulus(c, j, {
    view: { mode: 'face', dotPx: 4 },
    manipulation: { amplitude: 1, timeScale: 1, frameRange: null, lowpassHz: null, source: 'take.trc' },
  });
}
const levels = { scales: '1, 0.5', views: 'face, points', offsets: '0, 120', faces: 'shown', heads: 'shown' };
const none = { talker: null, head: null };

describe('stimulus set', () => {
  it('crosses every level in the manifest order, each link decoding to its row', async () => {
    const rows = await setRows(base(), levels, 'https://lab.example/facedyn/', none, encode);
    expect(rows.map((r) => r.file)).toEqual(Array.from({ length: 8 }, (_, k) => `stimulus-00${k + 1}`));
    expect(rows.map((r) => [r.stimulus.commandScale, r.stimulus.view.mode, r.audioOffsetMs])).toEqual([
      [1, 'face', 0],
      [1, 'face', 120],
      [1, 'points', 0],
      [1, 'points', 120],
      [0.5, 'face', 0],
      [0.5, 'face', 120],
      [0.5, 'points', 0],
      [0.5, 'points', 120],
    ]);
    const s = decodeStimulus(rows[6].link.slice(rows[6].link.indexOf('#')), { modelVersion: '0.1.0', rateHz: 60 });
    expect([s.commandScale, s.view.mode, s.jaw.length]).toEqual([0.5, 'points', 120]);
    // the row holds the stimulus as its link does: quantised, to the bit
    expect(Array.from(s.commands)).toEqual(Array.from(rows[6].stimulus.commands));
    expect(Array.from(s.commands)).toEqual(Array.from(encodeStimulus(base()).stimulus.commands));
    expect(s.commands.some((v, i) => v !== base().commands[i])).toBe(true);
  });

  it('refuses a bad level by name, and a talker face or head motion there is none of', async () => {
    const at = (o: Partial<typeof levels>) => expect(setRows(base(), { ...levels, ...o }, 'x/', none, encode)).rejects;
    await at({ scales: '1, 4' }).toThrow('command scales: 4 is not a number between 0 and 3');
    await at({ views: 'face, side' }).toThrow('views: side is not face or points');
    await at({ offsets: '' }).toThrow('audio offsets: none is not');
    await at({ faces: 'talker' }).toThrow("faces: there is no talker's face");
    await at({ heads: 'on' }).toThrow("head motion: the recording's head motion was not kept");
  });

  it('writes a manifest with a video column that reads back, and refuses a broken one by line', async () => {
    const rows = await setRows(base(), levels, 'https://lab.example/', none, encode);
    const plain = manifestCsv(rows);
    expect(plain.split('\n')[0]).toBe(MANIFEST_COLUMNS.join(','));
    const csv = manifestCsv(rows, 'mp4');
    const lines = csv.trim().split('\n');
    expect(lines[0]).toBe(`${MANIFEST_COLUMNS.join(',')},video`);
    expect(lines[8]).toBe(`${plain.trim().split('\n')[8]},stimulus-008.mp4`);
    const back = parseManifest(csv);
    expect(back.map((r) => [r.file, r.audioOffsetMs, r.frames, r.video])[1]).toEqual([
      'stimulus-002',
      120,
      120,
      'stimulus-002.mp4',
    ]);
    expect(back[3].link).toBe(rows[3].link);
    expect(parseManifest(plain)[0].video).toBeNull();
    const broken = (k: number, col: number, v: string) => {
      const l = plain.trim().split('\n');
      const c = l[k].split(',');
      c[col] = v;
      l[k] = c.join(',');
      return () => parseManifest(l.join('\n'));
    };
    // lines[k] is the file's line k + 1 (the header is line 1)
    expect(broken(3, 0, '../etc')).toThrow('line 4: the file name ../etc is not letters');
    expect(broken(3, 0, 'stimulus-002')).toThrow('line 4: the file name stimulus-002 is used twice');
    expect(broken(4, 1, 'https://x/')).toThrow('line 5: https://x/… is not a stimulus link');
    expect(broken(5, 4, 'soon')).toThrow('line 6: audio_offset_ms soon is not a number');
    expect(broken(6, 6, '0')).toThrow('line 7: frames 0 is not a positive integer');
    expect(() => parseManifest('file,link\n')).toThrow('the manifest has no rows');
    expect(() => parseManifest('file,link,frames\na,#s=1,3\n')).toThrow('no column audio_offset_ms');
  });

  it('keeps on resume exactly the rows whose video and timing CSV are both there', async () => {
    const rows = await setRows(base(), levels, 'x/', none, encode);
    const present = new Set([
      videoName('stimulus-001', 'mp4'),
      timingName('stimulus-001'),
      timingName('stimulus-002'), // its video was not written: redone
      videoName('stimulus-003', 'webm'), // another container: not this set's
      timingName('stimulus-003'),
    ]);
    expect(rowsToWrite(rows, present, 'mp4').map((r) => r.file)).toEqual(rows.slice(1).map((r) => r.file));
    expect(rowsToWrite(rows, present, 'webm').map((r) => r.file)).not.toContain('stimulus-003');
  });
});
