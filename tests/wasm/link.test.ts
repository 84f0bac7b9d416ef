// Stimulus links through the core (core-rs/src/link/, reached as the page's worker reaches it:
// web/src/worker/link-codec.ts over the wasm module): encode → decode round trip (exact after
// quantisation), size, the format's golden bytes, and malformed links rejected with a clear message.
import { describe, expect, it } from 'vitest';
import { deflateSync, inflateSync } from 'fflate';
import { loadCore } from './load';
import { decodeStimulus, encodeStimulus as linkOf, linkSetup } from '../../web/src/worker/link-codec';
import { LinkError, MODEL_ID, type Stimulus } from '../../web/src/app/link';

loadCore();
const MAX_LINK_CHARS = 400_000;
/** The link's hash; the stimulus as the link holds it (quantised); what a link needs built first. */
const encodeStimulus = (s: Stimulus) => linkOf(s).hash;
const quantized = (s: Stimulus) => linkOf(s).stimulus;
const linkMuscles = (hash: string) => linkSetup(hash)?.muscles ?? null;
const linkFace = (hash: string) => linkSetup(hash)?.face ?? null;

const EXPECT = { modelVersion: '0.1.0', rateHz: 60 };

function stimulus(frames: number): Stimulus {
  const c = new Float64Array(7 * frames);
  const j = new Float64Array(frames);
  for (let f = 0; f < frames; f++) {
    for (let k = 0; k < 7; k++) c[7 * f + k] = Math.max(0, Math.sin(0.05 * f * (k + 1)) * 0.9 + 0.01 * k);
    j[f] = 0.1 * Math.sin(0.03 * f);
  }
  return quantized({
    model: { id: MODEL_ID, version: '0.1.0' },
    rateHz: 60,
    muscles: 'paper',
    commands: c,
    jaw: j,
    commandScale: 0.8,
    view: { mode: 'points' },
    manipulation: { amplitude: 1.5, timeScale: 2, frameRange: [10, 189], lowpassHz: 12, source: 'JawMoCap.trc' },
  });
}

const b64 = (bytes: Uint8Array) =>
  Buffer.from(bytes).toString('base64').replace(/\+/g, '-').replace(/\//g, '_').replace(/=+$/, '');
/** A link whose payload is `bytes` deflated (by fflate directly, not by the encoder under test). */
const raw = (bytes: number[] | Uint8Array) => `#s=1.${b64(deflateSync(Uint8Array.from(bytes)))}`;
/** "FDST", version 1, the header's length as a two-byte zigzag varint (2n = low 7 bits | 0x80, then
 * the rest: headers here are 64 … 8191 bytes), the header JSON, then `values` as literal bytes. */
function payload(header: object, values: number[]): number[] {
  const h = [...new TextEncoder().encode(JSON.stringify(header))];
  if (h.length < 64 || h.length > 8191) throw new Error('test header length outside the two-byte range');
  return [0x46, 0x44, 0x53, 0x54, 1, ((2 * h.length) & 0x7f) | 0x80, (2 * h.length) >> 7, ...h, ...values];
}
const goodHeader = {
  model: { id: MODEL_ID, version: '0.1.0' },
  rate_hz: 60,
  frames: 1,
  command_scale: 1,
  view: { mode: 'face' },
  manipulation: {},
};

describe('stimulus link', () => {
  it('round-trips exactly and is small', () => {
    const s = stimulus(180);
    const link = '#' + encodeStimulus(s);
    const d = decodeStimulus(link, EXPECT);
    expect(Array.from(d.commands)).toEqual(Array.from(s.commands));
    expect(Array.from(d.jaw)).toEqual(Array.from(s.jaw));
    expect(d.commandScale).toBe(0.8);
    expect(d.view.mode).toBe('points');
    expect(d.manipulation).toEqual(s.manipulation);
    // 3 s at 60 Hz
    expect(link.length).toBeLessThan(4000);
    console.log(`stimulus link for 3 s at 60 Hz: ${link.length} characters`);
  });

  // Golden bytes, worked out by hand from the format (zigzag: z = 2v for v ≥ 0, −2v − 1 below; varint:
  // 7 bits a byte, low first, 0x80 = more): 2 frames; control 0: 0.5 → 5000 → z 10000 = [0x90, 0x4e],
  // then −2500 → z 4999 = [0x87, 0x27]; control 2: 1 → 10000 → z 20000 = [0xa0, 0x9c, 0x01], then 0;
  // control 5: 0, then +1 (0.0001) → z 2; jaw 0.01 rad → 1000 → z 2000 = [0xd0, 0x0f], then −0.02 →
  // delta −3000 → z 5999 = [0xef, 0x2e]. The header (215 bytes) → z 430 = [0xae, 0x03].
  const GOLDEN_HEADER =
    '{"model":{"id":"facedyn-default-face","version":"0.1.0"},"rate_hz":60,"frames":2,"command_scale":1,"view":{"mode":"face"},"manipulation":{"amplitude":1,"timeScale":1,"frameRange":null,"lowpassHz":null,"source":"x"}}';
  const GOLDEN = [
    0x46,
    0x44,
    0x53,
    0x54,
    1,
    0xae,
    0x03,
    ...new TextEncoder().encode(GOLDEN_HEADER),
    0x90,
    0x4e,
    0x87,
    0x27,
    0,
    0,
    0xa0,
    0x9c,
    0x01,
    0,
    0,
    0,
    0,
    0,
    0,
    2,
    0,
    0,
    0xd0,
    0x0f,
    0xef,
    0x2e,
  ];
  const goldenStimulus: Stimulus = {
    model: { id: MODEL_ID, version: '0.1.0' },
    rateHz: 60,
    muscles: 'paper',
    commands: Float64Array.from([0.5, 0, 1, 0, 0, 0, 0, 0.25, 0, 1, 0, 0, 0.0001, 0]),
    jaw: Float64Array.from([0.01, -0.02]),
    commandScale: 1,
    view: { mode: 'face' },
    manipulation: { amplitude: 1, timeScale: 1, frameRange: null, lowpassHz: null, source: 'x' },
  };

  it('carries the whole face’s 20 controls, and refuses a set or a count it does not know', () => {
    const frames = 30;
    const c = new Float64Array(20 * frames).map((_, i) => Math.abs(Math.sin(i * 0.11)));
    const s: Stimulus = quantized({ ...stimulus(frames), muscles: 'face', commands: c });
    const d = decodeStimulus(`#${encodeStimulus(s)}`, EXPECT);
    expect(d.muscles).toBe('face');
    expect(Array.from(d.commands)).toEqual(Array.from(s.commands));
    // a link from before the whole face (no set in its header) is the paper's
    expect(decodeStimulus(raw(GOLDEN), EXPECT).muscles).toBe('paper');
    // read before the engine exists, to build the face the link needs once
    expect(linkMuscles(`#${encodeStimulus(s)}`)).toBe('face');
    expect(linkMuscles(raw(GOLDEN))).toBe('paper');
    expect(linkMuscles('#s=1.garbage')).toBeNull();
    expect(linkMuscles('')).toBeNull();
    const bad = (extra: object) => () =>
      decodeStimulus(raw(payload({ ...goodHeader, ...extra }, new Array(21).fill(0))), EXPECT);
    expect(bad({ muscles: 'nose' })).toThrow(/muscle set nose/);
    expect(bad({ muscles: 'face', controls: 7 })).toThrow(/7 controls; the face muscle set has 20/);
    expect(() => encodeStimulus({ ...s, commands: new Float64Array(7 * frames) })).toThrow(/20 controls/);
  });

  it('carries the background and the dot size when given, and none when not', () => {
    const s = stimulus(10);
    const plain = decodeStimulus(`#${encodeStimulus(s)}`, EXPECT);
    expect(plain.view).toEqual({ mode: s.view.mode });
    const styled = decodeStimulus(
      `#${encodeStimulus({ ...s, view: { mode: 'points', background: '#204060', dotPx: 7, dots: 'lips' } })}`,
      EXPECT,
    );
    expect(styled.view).toEqual({ mode: 'points', background: '#204060', dotPx: 7, dots: 'lips' });
  });

  it('encodes to the golden bytes of the format', () => {
    const link = encodeStimulus(goldenStimulus);
    expect(link.startsWith('s=1.')).toBe(true);
    const bytes = inflateSync(Buffer.from(link.slice(4).replace(/-/g, '+').replace(/_/g, '/'), 'base64'));
    // the encoder's header, read by the length it wrote (two-byte zigzag varint), is the golden text: a
    // differing header is named here rather than as a byte offset below
    const headerLength = ((bytes[5] & 0x7f) | (bytes[6] << 7)) / 2;
    expect(new TextDecoder().decode(bytes.subarray(7, 7 + headerLength))).toBe(GOLDEN_HEADER);
    expect(Array.from(bytes)).toEqual(GOLDEN);
  });

  it('decodes the golden bytes to the stimulus', () => {
    const d = decodeStimulus(raw(GOLDEN), EXPECT);
    expect(Array.from(d.commands)).toEqual(Array.from(goldenStimulus.commands));
    expect(Array.from(d.jaw)).toEqual([0.01, -0.02]);
    expect(d.manipulation.source).toBe('x');
  });

  it('quantisation is what the link keeps: decode(encode(x)) = quantize(x) bit for bit', () => {
    const c = Float64Array.from({ length: 70 }, (_, i) => ((i * 0.6180339887498949) % 1) * 1.2 - 0.1);
    const j = Float64Array.from({ length: 10 }, (_, i) => ((i * 0.7548776662466927) % 1) * 0.5);
    const s = quantized({ ...stimulus(10), commands: c, jaw: j });
    const d = decodeStimulus(encodeStimulus(s), EXPECT);
    for (let i = 0; i < 70; i++) expect(Object.is(d.commands[i], s.commands[i])).toBe(true);
    for (let i = 0; i < 10; i++) expect(Object.is(d.jaw[i], s.jaw[i])).toBe(true);
  });

  const good = encodeStimulus(stimulus(60));
  const data = good.slice(4);
  const bad: [string, string, RegExp][] = [
    ['empty', '', /not a facedyn stimulus link/],
    ['only a hash', '#', /not a facedyn stimulus link/],
    ['another app', '#view=3&x=2', /not a facedyn stimulus link/],
    ['future version', `#s=2.${data}`, /version 2 is not supported/],
    ['no data', '#s=1.', /no data/],
    ['not base64url', '#s=1.abc$def', /base64url/],
    ['truncated', `#s=1.${data.slice(0, data.length >> 1)}`, /truncated|corrupt|ends early/],
    ['truncated by one char', `#s=1.${data.slice(0, -1)}`, /truncated|corrupt|ends early|unexpected/],
    [
      'random junk',
      `#s=1.${b64(Uint8Array.from({ length: 300 }, (_, i) => (i * 2654435761) >>> 24))}`,
      /corrupt|truncated/,
    ],
    ['too long', `#s=1.${'A'.repeat(MAX_LINK_CHARS + 1)}`, /at most/],
    ['bad magic', raw([1, 2, 3, 4, 1, 0]), /bad magic/],
    ['bad inner version', raw([0x46, 0x44, 0x53, 0x54, 9]), /data version 9/],
    ['header not JSON', raw([0x46, 0x44, 0x53, 0x54, 1, 6, 0x7b, 0x7b, 0x7b]), /not valid JSON/],
    ['header length absurd', raw([0x46, 0x44, 0x53, 0x54, 1, 0xff, 0xff, 0x7f]), /header length/],
    ['foreign model', raw(payload({ ...goodHeader, model: { id: 'other-face', version: '1' } }, [])), /another model/],
    [
      'other model version',
      raw(payload({ ...goodHeader, model: { id: MODEL_ID, version: '9.9' } }, [])),
      /model version 9.9/,
    ],
    ['wrong rate', raw(payload({ ...goodHeader, rate_hz: 100 }, [])), /frame rate 100/],
    ['zero frames', raw(payload({ ...goodHeader, frames: 0 }, [])), /frame count 0/],
    ['a billion frames', raw(payload({ ...goodHeader, frames: 1e9 }, [])), /frame count/],
    ['fractional frames', raw(payload({ ...goodHeader, frames: 1.5 }, [])), /frame count/],
    ['negative command scale', raw(payload({ ...goodHeader, command_scale: -1 }, [])), /command scale/],
    ['unknown view', raw(payload({ ...goodHeader, view: { mode: '<img src=x onerror=alert(1)>' } }, [])), /view mode/],
    [
      'a background that is not a colour',
      raw(payload({ ...goodHeader, view: { mode: 'face', background: 'red;}' } }, [])),
      /background/,
    ],
    ['a dot size of 100 px', raw(payload({ ...goodHeader, view: { mode: 'points', dotPx: 100 } }, [])), /dot size 100/],
    [
      'an unknown dot region',
      raw(payload({ ...goodHeader, view: { mode: 'points', dots: 'ears' } }, [])),
      /dot region ears/,
    ],
    ['values missing', raw(payload(goodHeader, [2, 4, 6])), /truncated/],
    ['extra bytes', raw(payload(goodHeader, [0, 0, 0, 0, 0, 0, 0, 0, 5])), /1 unexpected bytes/],
    // 2,000,000 → z 4,000,000 = [0x80, 0x92, 0xf4, 0x01]
    [
      'command out of range',
      raw(payload(goodHeader, [0x80, 0x92, 0xf4, 0x01, 0, 0, 0, 0, 0, 0, 0])),
      /command 0 at frame 0 is out of range/,
    ],
    // 10,000,000 → z 20,000,000 = [0x80, 0xda, 0xc4, 0x09]
    [
      'jaw out of range',
      raw(payload(goodHeader, [0, 0, 0, 0, 0, 0, 0, 0x80, 0xda, 0xc4, 0x09])),
      /jaw angle at frame 0/,
    ],
    ['varint too long', raw(payload(goodHeader, [0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 1])), /too long/],
    ['deflate bomb', `#s=1.${b64(deflateSync(new Uint8Array(20 * 1024 * 1024)))}`, /inflates to more than/],
  ];
  it(`rejects ${bad.length} malformed links with a clear message`, () => {
    for (const [what, link, msg] of bad) {
      let err: unknown = null;
      try {
        decodeStimulus(link, EXPECT);
      } catch (e) {
        err = e;
      }
      expect(err, what).toBeInstanceOf(LinkError);
      expect((err as Error).message, what).toMatch(msg);
    }
  });
});

describe("a talker's face in the link", () => {
  const face = {
    landmarks: [0, 13, 14, 61, 291, 1].map(
      (n, k) =>
        [n, [0.01 * k - 0.025, 1 / (k + 3), -0.0123456789012345 * (k + 1)]] as [number, [number, number, number]],
    ),
    smoothing_m: 0.0005,
  };
  it('travels exactly, is read before the engine is built, and is absent on the default face', () => {
    const link = '#' + encodeStimulus({ ...stimulus(60), face });
    const d = decodeStimulus(link, EXPECT);
    expect(d.face).toEqual(face);
    // bit for bit: the face is rebuilt from these numbers
    expect(
      d.face!.landmarks.flatMap((l) => l[1]).every((v, i) => Object.is(v, face.landmarks.flatMap((l) => l[1])[i])),
    ).toBe(true);
    expect(linkFace(link)).toEqual(face);
    const plain = '#' + encodeStimulus(stimulus(60));
    expect(decodeStimulus(plain, EXPECT).face).toBeUndefined();
    expect(linkFace(plain)).toBeNull();
    expect(linkFace('#s=1.garbage')).toBeNull();
  });
  it('refuses a malformed face by what is wrong', () => {
    const bad: [unknown, RegExp][] = [
      [{ smoothing_m: 0 }, /no landmark list/],
      [{ landmarks: face.landmarks.slice(0, 3), smoothing_m: 0 }, /3 landmarks; 4 to 468/],
      [{ landmarks: [...face.landmarks.slice(0, 4), [13, [0, 0, 0]]], smoothing_m: 0 }, /node 13 twice/],
      [{ landmarks: [...face.landmarks.slice(0, 4), [500, [0, 0, 0]]], smoothing_m: 0 }, /landmark 4 is not/],
      [{ landmarks: [...face.landmarks.slice(0, 4), [7, [0, 2, 0]]], smoothing_m: 0 }, /landmark 4 is not/],
      [{ landmarks: [...face.landmarks.slice(0, 4), [7, [0, null, 0]]], smoothing_m: 0 }, /landmark 4 is not/],
      [{ landmarks: face.landmarks, smoothing_m: -1 }, /smoothing -1 is not between/],
      ['x', /no landmark list/],
    ];
    for (const [f, msg] of bad) {
      const link = raw(payload({ ...goodHeader, face: f }, new Array(8).fill(0)));
      expect(() => decodeStimulus(link, EXPECT), JSON.stringify(f)).toThrow(msg);
      expect(linkFace(link)).toBeNull();
    }
    expect(() => encodeStimulus({ ...stimulus(5), face: { landmarks: [], smoothing_m: 0 } })).toThrow(LinkError);
  });
});

describe('the jaw in the link', () => {
  it('never steps faster than the original when quantised, and a quantised trace comes back unchanged', () => {
    // a take opened from rest at the model's speed limit (4° a frame at 60 Hz), then held and closed
    const lim = (4 * Math.PI) / 180;
    const j = Float64Array.from({ length: 40 }, (_, f) =>
      f < 5 ? lim * (f + 1) : f < 20 ? 5 * lim : Math.max(0, 5 * lim - lim * (f - 19)),
    );
    const q = quantized({ ...stimulus(40), jaw: j }).jaw;
    let [pq, pj] = [0, 0];
    q.forEach((v, f) => {
      expect(Math.abs(v - pq)).toBeLessThanOrEqual(Math.abs(j[f] - pj) + 1e-12);
      expect(Math.abs(v - j[f])).toBeLessThan(1e-4);
      [pq, pj] = [v, j[f]];
    });
    // plain rounding would step past the limit here
    expect(
      j.some(
        (v, f) =>
          Math.abs(Math.round(v * 1e5) / 1e5 - (f ? Math.round(j[f - 1] * 1e5) / 1e5 : 0)) >
          Math.abs(v - (f ? j[f - 1] : 0)),
      ),
    ).toBe(true);
    expect(Array.from(quantized({ ...stimulus(40), jaw: q }).jaw)).toEqual(Array.from(q));
    const s = { ...stimulus(40), jaw: q, commands: new Float64Array(7 * 40) };
    expect(Array.from(decodeStimulus('#' + encodeStimulus(s), EXPECT).jaw)).toEqual(Array.from(q));
  });
});

describe("the 3-DOF jaw's translation in the link", () => {
  it('round-trips exactly, step-limited like the angle, after the angle as the core writes it', () => {
    const frames = 120;
    // protrusion opened from rest at the model's limit (150 mm/s: 2.5 mm a frame), a sideways drift
    const sh = new Float64Array(2 * frames);
    for (let f = 0; f < frames; f++)
      sh.set([Math.min(0.0025 * (f + 1), 0.006) - (f > 60 ? 0.00004 * (f - 60) : 0), -0.000013 * f], 2 * f);
    const q = quantized({ ...stimulus(frames), jawShift: sh }).jawShift!;
    let [pq, pj] = [
      [0, 0],
      [0, 0],
    ];
    for (let f = 0; f < frames; f++)
      for (const c of [0, 1]) {
        expect(Math.abs(q[2 * f + c] - pq[c])).toBeLessThanOrEqual(Math.abs(sh[2 * f + c] - pj[c]) + 1e-12);
        expect(Math.abs(q[2 * f + c] - sh[2 * f + c])).toBeLessThan(2e-6);
        [pq[c], pj[c]] = [q[2 * f + c], sh[2 * f + c]];
      }
    expect(Array.from(quantized({ ...stimulus(frames), jawShift: q }).jawShift!)).toEqual(Array.from(q));
    const s = { ...stimulus(frames), jawShift: q };
    const d = decodeStimulus('#' + encodeStimulus(s), EXPECT);
    expect(Array.from(d.jawShift!)).toEqual(Array.from(q));
    expect(Array.from(d.jaw)).toEqual(Array.from(s.jaw));
    expect(decodeStimulus('#' + encodeStimulus(stimulus(frames)), EXPECT).jawShift).toBeUndefined();
    // the bytes core-rs/src/link.rs writes for the same two frames (its test
    // a_translating_jaw_adds_two_series_after_the_angle): protrusion 1000, +500 µm; lateral 0, −2 µm
    const two = {
      ...stimulus(2),
      commands: new Float64Array(14),
      jaw: Float64Array.from([0.01, -0.02]),
      jawShift: Float64Array.from([0.001, 0, 0.0015, -0.000002]),
    };
    const bytes = inflateSync(
      Buffer.from(encodeStimulus(two).slice(4).replace(/-/g, '+').replace(/_/g, '/'), 'base64'),
    );
    expect(Array.from(bytes.slice(-6))).toEqual([0xd0, 0x0f, 0xe8, 0x07, 0, 3]);
  });
  it('refuses a translation that is not one, by what is wrong', () => {
    expect(() => encodeStimulus({ ...stimulus(10), jawShift: new Float64Array(18) })).toThrow(/9 values for 10 frames/);
    expect(() => encodeStimulus({ ...stimulus(10), jawShift: new Float64Array(20).fill(0.05) })).toThrow(
      /beyond ±20 mm/,
    );
    expect(() =>
      decodeStimulus(raw(payload({ ...goodHeader, jaw_shift: true }, new Array(8).fill(0))), EXPECT),
    ).toThrow(/jaw translation is truncated/);
    expect(() => decodeStimulus(raw(payload({ ...goodHeader, jaw_shift: 1 }, new Array(8).fill(0))), EXPECT)).toThrow(
      /jaw_shift 1 is not true/,
    );
    // 30 mm forward: beyond what a link carries
    expect(() =>
      decodeStimulus(
        raw(payload({ ...goodHeader, jaw_shift: true }, [...new Array(8).fill(0), 0xe0, 0xd4, 0x03, 0])),
        EXPECT,
      ),
    ).toThrow(/protrusion at frame 0 is out of range/);
  });
});

describe("the head's motion in the link", () => {
  function pose(frames: number): Float64Array {
    const p = new Float64Array(7 * frames);
    for (let f = 0; f < frames; f++) {
      const a = 0.2 * Math.sin(0.05 * f);
      // a turn about an oblique axis, and a sway of a few millimetres
      const ax = [0.2, 0.9, 0.1].map((v) => v / Math.hypot(0.2, 0.9, 0.1));
      p.set(
        [
          ax[0] * Math.sin(a / 2),
          ax[1] * Math.sin(a / 2),
          ax[2] * Math.sin(a / 2),
          Math.cos(a / 2),
          0.004 * Math.sin(0.03 * f),
          -0.002,
          0.01 * Math.cos(0.02 * f),
        ],
        7 * f,
      );
    }
    return quantized({ ...stimulus(frames), head: p }).head!;
  }
  it('round-trips exactly when re-applied, and is absent otherwise', () => {
    const s = { ...stimulus(120), head: pose(120) };
    const link = '#' + encodeStimulus(s);
    const d = decodeStimulus(link, EXPECT);
    expect(Array.from(d.head!)).toEqual(Array.from(s.head));
    expect(decodeStimulus('#' + encodeStimulus(stimulus(120)), EXPECT).head).toBeUndefined();
    console.log(`head motion: ${link.length - encodeStimulus(stimulus(120)).length - 1} more characters for 2 s`);
  });
  it('refuses to make a link no app would open, saying how to shorten it', () => {
    // 10 minutes at 60 Hz with a jittery head: too long for a link
    const frames = 36_000;
    const h = new Float64Array(7 * frames);
    for (let f = 0; f < frames; f++) {
      const a = 0.05 * Math.sin(f * 0.7) + 0.01 * Math.sin(f * 1.3);
      h.set(
        [
          0,
          Math.sin(a / 2),
          0,
          Math.cos(a / 2),
          0.003 * Math.sin(f * 0.9),
          0.002 * Math.cos(f * 1.1),
          0.001 * Math.sin(f * 2.3),
        ],
        7 * f,
      );
    }
    const big = { ...stimulus(frames), head: h };
    expect(() => encodeStimulus(big)).toThrow(
      /links of at most 400000 are opened: shorten it \(the frame range\) or leave the head motion out/,
    );
  });
  it('refuses a head motion that is not one, by what is wrong', () => {
    expect(() => encodeStimulus({ ...stimulus(10), head: pose(9) })).toThrow(/9 poses for 10 frames/);
    const h = pose(10);
    h[3] = 0.5; // |q| ≠ 1
    expect(() => decodeStimulus('#' + encodeStimulus({ ...stimulus(10), head: h }), EXPECT)).toThrow(
      /frame 0 is not a rotation/,
    );
    // the flag without the series, and a flag that is not true
    expect(() =>
      decodeStimulus(raw(payload({ ...goodHeader, head_motion: true }, new Array(8).fill(0))), EXPECT),
    ).toThrow(/head motion is truncated/);
    expect(() =>
      decodeStimulus(raw(payload({ ...goodHeader, head_motion: 'yes' }, new Array(8).fill(0))), EXPECT),
    ).toThrow(/head_motion yes is not true/);
  });
});

describe('stimulus link, corrupted at every character', () => {
  // A raw deflate stream has no checksum: a changed character may still inflate, to other bytes. Each
  // one-character change must either decode to a stimulus that passes every check, or be refused with
  // a LinkError — never another exception, never NaN.
  it('refuses or decodes cleanly, character by character', () => {
    const link = encodeStimulus(stimulus(30));
    const data = link.slice(4);
    let refused = 0;
    for (let i = 0; i < data.length; i++) {
      const c = data[i] === 'A' ? 'B' : 'A';
      try {
        const d = decodeStimulus(`#s=1.${data.slice(0, i)}${c}${data.slice(i + 1)}`, EXPECT);
        expect(d.commands.every(Number.isFinite) && d.jaw.every(Number.isFinite)).toBe(true);
      } catch (e) {
        expect(e).toBeInstanceOf(LinkError);
        refused++;
      }
    }
    expect(refused).toBeGreaterThan(data.length / 2);
  });
});

describe("a talker's profile in the link", () => {
  it('travels exactly (gains and corrective), and one of another muscle set is refused', () => {
    const f = 7 + 4;
    const profile = {
      version: 1,
      gains: [
        ['LLS', 1],
        ['LAO+ZYG', 1.2345678901234567],
      ] as [string, number][],
      fitted_on: ['JawMoCap.trc frames 0-335'],
      corrective: {
        features: f,
        ridge: 0.01,
        nodes: [13, 61],
        b: Array.from({ length: 3 * 2 * f }, (_, i) => (Math.sin(i * 0.7548776662466927) * 1e-3) / 3),
      },
    };
    const d = decodeStimulus(encodeStimulus({ ...stimulus(30), profile }), EXPECT);
    expect(d.profile).toEqual(profile);
    const b = (d.profile!.corrective as { b: number[] }).b;
    expect(b.every((v, i) => Object.is(v, profile.corrective.b[i]))).toBe(true);
    expect(() => encodeStimulus({ ...stimulus(30), profile: { ...profile, gains: [['FROmed', 1]] } })).toThrow(
      /gain for FROmed, not a control of the paper set/,
    );
    expect(() =>
      decodeStimulus(raw(payload({ ...goodHeader, profile: { version: 1, gains: 3 } }, new Array(8).fill(0))), EXPECT),
    ).toThrow(/the link's profile is not a profile/);
  });
});
