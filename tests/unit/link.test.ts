// Stimulus links: encode → decode round trip (exact after quantisation), size, and malformed links
// rejected with a clear message.
import { describe, expect, it } from 'vitest';
import { deflateSync } from 'fflate';
import { decodeStimulus, encodeStimulus, quantizeCommands, quantizeJaw, LinkError, MODEL_ID, MAX_LINK_CHARS, type Stimulus } from '../../web/src/app/link';

const EXPECT = { modelVersion: '0.1.0', rateHz: 60 };

function stimulus(frames: number): Stimulus {
  const c = new Float64Array(7 * frames);
  const j = new Float64Array(frames);
  for (let f = 0; f < frames; f++) {
    for (let k = 0; k < 7; k++) c[7 * f + k] = Math.max(0, Math.sin(0.05 * f * (k + 1)) * 0.9 + 0.01 * k);
    j[f] = 0.1 * Math.sin(0.03 * f);
  }
  return {
    model: { id: MODEL_ID, version: '0.1.0' },
    rateHz: 60,
    commands: quantizeCommands(c),
    jaw: quantizeJaw(j),
    commandScale: 0.8,
    view: { mode: 'points' },
    manipulation: { amplitude: 1.5, timeScale: 2, frameRange: [10, 189], lowpassHz: 12, source: 'JawMoCap.trc' },
  };
}

const b64 = (bytes: Uint8Array) => Buffer.from(bytes).toString('base64').replace(/\+/g, '-').replace(/\//g, '_').replace(/=+$/, '');
/** A link whose payload is `bytes` deflated. */
const raw = (bytes: number[] | Uint8Array) => `#s=1.${b64(deflateSync(Uint8Array.from(bytes)))}`;
function payload(header: object, values: number[]): number[] {
  const h = [...new TextEncoder().encode(JSON.stringify(header))];
  const v = (x: number) => {
    const out: number[] = [];
    let z = x >= 0 ? x * 2 : -x * 2 - 1;
    while (z >= 0x80) {
      out.push((z % 0x80) | 0x80);
      z = Math.floor(z / 0x80);
    }
    out.push(z);
    return out;
  };
  return [0x46, 0x44, 0x53, 0x54, 1, ...v(h.length), ...h, ...values.flatMap(v)];
}
const goodHeader = { model: { id: MODEL_ID, version: '0.1.0' }, rate_hz: 60, frames: 1, command_scale: 1, view: { mode: 'face' }, manipulation: {} };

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

  it('quantisation is what the link keeps: decode(encode(x)) = quantize(x) bit for bit', () => {
    const c = Float64Array.from({ length: 70 }, (_, i) => ((i * 0.6180339887498949) % 1) * 1.2 - 0.1);
    const j = Float64Array.from({ length: 10 }, (_, i) => ((i * 0.7548776662466927) % 1) * 0.5);
    const s = { ...stimulus(10), commands: quantizeCommands(c), jaw: quantizeJaw(j) };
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
    ['flipped characters', `#s=1.${data.slice(0, 20)}${data[20] === 'A' ? 'B' : 'A'}${data.slice(21)}`, /corrupt|truncated|magic|header|range|ends early|unexpected|long|frames|link/],
    ['random junk', `#s=1.${b64(Uint8Array.from({ length: 300 }, (_, i) => (i * 2654435761) >>> 24))}`, /corrupt|truncated/],
    ['too long', `#s=1.${'A'.repeat(MAX_LINK_CHARS + 1)}`, /at most/],
    ['bad magic', raw([1, 2, 3, 4, 1, 0]), /bad magic/],
    ['bad inner version', raw([0x46, 0x44, 0x53, 0x54, 9]), /data version 9/],
    ['header not JSON', raw([0x46, 0x44, 0x53, 0x54, 1, 6, 0x7b, 0x7b, 0x7b]), /not valid JSON/],
    ['header length absurd', raw([0x46, 0x44, 0x53, 0x54, 1, 0xff, 0xff, 0x7f]), /header length/],
    ['foreign model', raw(payload({ ...goodHeader, model: { id: 'other-face', version: '1' } }, [])), /another model/],
    ['other model version', raw(payload({ ...goodHeader, model: { id: MODEL_ID, version: '9.9' } }, [])), /model version 9.9/],
    ['wrong rate', raw(payload({ ...goodHeader, rate_hz: 100 }, [])), /frame rate 100/],
    ['zero frames', raw(payload({ ...goodHeader, frames: 0 }, [])), /frame count 0/],
    ['a billion frames', raw(payload({ ...goodHeader, frames: 1e9 }, [])), /frame count/],
    ['fractional frames', raw(payload({ ...goodHeader, frames: 1.5 }, [])), /frame count/],
    ['negative command scale', raw(payload({ ...goodHeader, command_scale: -1 }, [])), /command scale/],
    ['unknown view', raw(payload({ ...goodHeader, view: { mode: '<img src=x onerror=alert(1)>' } }, [])), /view mode/],
    ['values missing', raw(payload(goodHeader, [1, 2, 3])), /truncated/],
    ['extra bytes', raw(payload(goodHeader, [0, 0, 0, 0, 0, 0, 0, 0, 5])), /unexpected bytes/],
    ['command out of range', raw(payload(goodHeader, [2_000_000, 0, 0, 0, 0, 0, 0, 0])), /out of range/],
    ['jaw out of range', raw(payload(goodHeader, [0, 0, 0, 0, 0, 0, 0, 10_000_000])), /jaw angle/],
    ['varint too long', raw(payload(goodHeader, []).concat([0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 1])), /too long/],
    ['deflate bomb', `#s=1.${b64(deflateSync(new Uint8Array(20 * 1024 * 1024)))}`, /inflates to more than/],
  ];
  it(`rejects ${bad.length} malformed links with a clear message`, () => {
    expect(bad.length).toBeGreaterThanOrEqual(20);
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
