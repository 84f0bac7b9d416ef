// Stimulus links: the solved command series, jaw angles, rate, model id and version, manipulations and
// view settings — not the marker data — quantised, delta + varint coded, deflated (fflate) and put in
// the URL hash as `#s=1.<base64url>`. Opening the link replays the animation exactly: the forward
// simulation is deterministic, and the app itself plays the quantised commands once a stimulus is made.
//
// Decoding is bounded: at most MAX_LINK_CHARS characters, MAX_INFLATED bytes after inflation (counted
// while streaming, so a deflate bomb stops early), MAX_FRAMES frames; every field is checked, and any
// problem is a LinkError saying what is wrong.
import { Inflate, deflateSync } from 'fflate';
import { CONTROLS_OF, MUSCLE_SETS, type Face, type MuscleSet } from '../worker/protocol';

export const LINK_VERSION = 1;
export const MODEL_ID = 'facedyn-default-face';
export const MAX_LINK_CHARS = 400_000;
export const MAX_INFLATED = 8 * 1024 * 1024;
export const MAX_FRAMES = 216_000; // one hour at 60 Hz
/** Command quantum (1e-4 of full activation) and jaw quantum (1e-5 rad = 0.00057°). */
export const CMD_SCALE = 10_000;
export const JAW_SCALE = 100_000;
/** Head pose quantum: 1e-6 of a unit quaternion's components (~0.0001°) and 1 µm of translation. */
export const POSE_SCALE = 1_000_000;
/** The 3-DOF jaw's translation quantum: 1 µm. */
export const SHIFT_SCALE = 1_000_000;
/** The largest jaw translation a link may carry (m): the model's configurable bound (jaw.*_range_mm). */
const MAX_SHIFT = 0.02;
const MAGIC = [0x46, 0x44, 0x53, 0x54]; // "FDST"

export interface Stimulus {
  model: { id: string; version: string };
  rateHz: number;
  /** The muscle set the commands drive; a link without one is the paper's (all links before the whole
   * face). */
  muscles: MuscleSet;
  /** The talker's face the stimulus plays on (the default face warped onto the talker at rest); absent:
   * the default face (links made before faces travelled, and stimuli replayed on the default face). */
  face?: Face;
  /** frames × the set's controls (CONTROLS_OF), quantised */
  commands: Float64Array;
  /** frames, rad, quantised */
  jaw: Float64Array;
  /** The 3-DOF jaw's translation: 2 per frame (protrusion, lateral shift; m), quantised; absent: the jaw
   * only turns (the paper's hinge, and links made before the 3-DOF jaw). */
  jawShift?: Float64Array;
  /** The recording's own head motion re-applied to the face: 7 per frame (unit quaternion x y z w,
   * translation m, model frame), quantised; absent: the face stays still (head motion removed). */
  head?: Float64Array;
  commandScale: number;
  /** The view; `background` (`#rrggbb`) and `dotPx` (point-light dot size, 1 … 20 px) are optional
   * (links made before them have neither: the defaults). */
  view: { mode: 'face' | 'points'; background?: string; dotPx?: number; dots?: 'lips' | 'jaw' | 'cheeks' | 'brows' };
  /** what was done to the recording before and after inversion (free-form, shown to the user) */
  manipulation: {
    amplitude: number;
    timeScale: number;
    frameRange: [number, number] | null;
    lowpassHz: number | null;
    source: string;
  };
}

export class LinkError extends Error {}

export function quantizeCommands(c: Float64Array): Float64Array {
  return c.map((v) => Math.round(v * CMD_SCALE) / CMD_SCALE);
}
/** The jaw angles quantised, each frame's step no larger than the original's (from rest, 0, before the
 * first): a trace turned at the model's speed limit (a take that starts with the mouth open is opened
 * from rest at that limit) must not round past it. (core-rs/src/link.rs quantises alike.) */
export function quantizeJaw(j: Float64Array): Float64Array {
  return quantizeLimited(j, JAW_SCALE, 1, 0);
}
/** The 3-DOF jaw's translation (2 per frame) quantised to 1 µm, each component's step no larger than
 * the original's (the model speed-limits it too). */
export function quantizeJawShift(s: Float64Array): Float64Array {
  // the lateral components quantised on the protrusion's pass's copy: both strides in one array
  return quantizeLimited(quantizeLimited(s, SHIFT_SCALE, 2, 0), SHIFT_SCALE, 2, 1);
}
/** `v`'s components `offset`, `offset + stride`, … quantised to 1/`scale`, each step no larger than the
 * original's (from rest, 0, before the first); the others are copied. */
function quantizeLimited(v: Float64Array, scale: number, stride: number, offset: number): Float64Array {
  const out = Float64Array.from(v);
  let [pq, pj] = [0, 0];
  for (let f = offset; f < v.length; f += stride) {
    let q = Math.round(v[f] * scale);
    // (+1e-6 quantum: an already quantised trace comes back unchanged despite rounding in the product)
    const lim = Math.abs(v[f] - pj) * scale + 1e-6;
    while (Math.abs(q - pq) > lim) q += q > pq ? -1 : 1;
    out[f] = q / scale + 0; // (+ 0: no −0, which the decoder never gives back)
    [pq, pj] = [q, v[f]];
  }
  return out;
}
export function quantizePose(p: Float64Array): Float64Array {
  return p.map((v) => Math.round(v * POSE_SCALE) / POSE_SCALE);
}

function pushVarint(out: number[], v: number) {
  // zigzag for signed integers up to ±2^31
  let z = v >= 0 ? v * 2 : -v * 2 - 1;
  while (z >= 0x80) {
    out.push((z % 0x80) | 0x80);
    z = Math.floor(z / 0x80);
  }
  out.push(z);
}

/** `count` interleaved series of `frames` values, each as its own run of differences (quantum
 * 1/`scale`): what `readSeries` reads. */
function pushSeries(out: number[], v: Float64Array, frames: number, count: number, scale: number) {
  for (let c = 0; c < count; c++) {
    let p = 0;
    for (let f = 0; f < frames; f++) {
      const q = Math.round(v[count * f + c] * scale);
      pushVarint(out, q - p);
      p = q;
    }
  }
}

function b64url(bytes: Uint8Array): string {
  let s = '';
  for (let i = 0; i < bytes.length; i += 0x8000) s += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
  return btoa(s).replace(/\+/g, '-').replace(/\//g, '_').replace(/=+$/, '');
}

function unb64url(s: string): Uint8Array {
  if (!/^[A-Za-z0-9_-]*$/.test(s)) throw new LinkError('the link contains characters that are not base64url');
  const pad = s.length % 4 === 0 ? '' : '='.repeat(4 - (s.length % 4));
  let bin: string;
  try {
    bin = atob(s.replace(/-/g, '+').replace(/_/g, '/') + pad);
  } catch {
    throw new LinkError('the link is not valid base64url (truncated?)');
  }
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out;
}

export function encodeStimulus(s: Stimulus): string {
  const frames = s.jaw.length;
  const nc = CONTROLS_OF[s.muscles];
  if (!nc) throw new LinkError(`unknown muscle set ${String(s.muscles)}`);
  if (s.commands.length !== nc * frames)
    throw new LinkError(`${s.commands.length / nc} command frames of ${nc} controls for ${frames} jaw angles`);
  // the paper's set is written as before the whole face existed (older apps read it unchanged)
  const set = s.muscles === 'paper' ? {} : { muscles: s.muscles, controls: nc };
  if (s.face) checkFace(s.face);
  if (
    s.jawShift &&
    (s.jawShift.length !== 2 * frames || !s.jawShift.every((v) => Number.isFinite(v) && Math.abs(v) <= MAX_SHIFT))
  )
    throw new LinkError(
      `the jaw's translation has ${s.jawShift.length / 2} values for ${frames} frames (or one beyond ±${MAX_SHIFT * 1000} mm)`,
    );
  if (s.head && (s.head.length !== 7 * frames || !s.head.every((v) => Number.isFinite(v) && Math.abs(v) <= MAX_POSE)))
    throw new LinkError(
      `the head motion has ${s.head.length / 7} poses for ${frames} frames (or a value beyond ±${MAX_POSE})`,
    );
  const header = JSON.stringify({
    model: s.model,
    rate_hz: s.rateHz,
    frames,
    command_scale: s.commandScale,
    view: s.view,
    manipulation: s.manipulation,
    ...set,
    ...(s.face ? { face: s.face } : {}),
    ...(s.jawShift ? { jaw_shift: true } : {}),
    ...(s.head ? { head_motion: true } : {}),
  });
  const hb = new TextEncoder().encode(header);
  const out: number[] = [...MAGIC, LINK_VERSION];
  pushVarint(out, hb.length);
  out.push(...hb);
  for (let c = 0; c < nc; c++) {
    let prev = 0;
    for (let f = 0; f < frames; f++) {
      const q = Math.round(s.commands[nc * f + c] * CMD_SCALE);
      pushVarint(out, q - prev);
      prev = q;
    }
  }
  let prev = 0;
  for (let f = 0; f < frames; f++) {
    // already quantised (quantizeJaw): exact multiples of the quantum
    const q = Math.round(s.jaw[f] * JAW_SCALE);
    pushVarint(out, q - prev);
    prev = q;
  }
  // the 3-DOF jaw's translation: protrusion then lateral shift, after the angle (core-rs/src/link.rs
  // writes them alike); then the head's motion, when re-applied: 7 series
  if (s.jawShift) pushSeries(out, s.jawShift, frames, 2, SHIFT_SCALE);
  if (s.head) pushSeries(out, s.head, frames, 7, POSE_SCALE);
  const hash = `s=${LINK_VERSION}.${b64url(deflateSync(Uint8Array.from(out), { level: 9 }))}`;
  // a link no app would open is refused here, where the user can still shorten the stimulus
  if (hash.length > MAX_LINK_CHARS)
    throw new LinkError(
      `the stimulus makes a link of ${hash.length} characters; links of at most ${MAX_LINK_CHARS} are opened: shorten it (the frame range)${s.head ? ' or leave the head motion out' : ''}`,
    );
  return hash;
}

function inflateBounded(data: Uint8Array): Uint8Array {
  const chunks: Uint8Array[] = [];
  let total = 0;
  let done = false;
  const inf = new Inflate((chunk, final) => {
    total += chunk.length;
    if (total > MAX_INFLATED) throw new LinkError(`the link inflates to more than ${MAX_INFLATED >> 20} MB`);
    chunks.push(chunk);
    if (final) done = true;
  });
  try {
    // feed in pieces so that an oversized stream stops early
    for (let i = 0; i < data.length; i += 4096) inf.push(data.subarray(i, i + 4096), i + 4096 >= data.length);
    if (data.length === 0) inf.push(new Uint8Array(0), true);
  } catch (e) {
    if (e instanceof LinkError) throw e;
    throw new LinkError('the link data is corrupt (it does not inflate)');
  }
  if (!done) throw new LinkError('the link data is truncated (the compressed stream does not end)');
  const out = new Uint8Array(total);
  let o = 0;
  for (const c of chunks) {
    out.set(c, o);
    o += c.length;
  }
  return out;
}

class Reader {
  i = 0;
  constructor(private b: Uint8Array) {}
  byte(): number {
    if (this.i >= this.b.length) throw new LinkError(`the link data ends early (byte ${this.i})`);
    return this.b[this.i++];
  }
  varint(): number {
    let v = 0;
    let mul = 1;
    for (let k = 0; k < 6; k++) {
      const b = this.byte();
      v += (b & 0x7f) * mul;
      if (b < 0x80) return v % 2 === 0 ? v / 2 : -(v + 1) / 2;
      mul *= 0x80;
    }
    throw new LinkError(`a number in the link is too long (byte ${this.i})`);
  }
  bytes(n: number): Uint8Array {
    if (this.i + n > this.b.length)
      throw new LinkError(`the link data ends early (needs ${n} bytes at byte ${this.i})`);
    const s = this.b.subarray(this.i, this.i + n);
    this.i += n;
    return s;
  }
  get left() {
    return this.b.length - this.i;
  }
}

const isNum = (x: unknown): x is number => typeof x === 'number' && Number.isFinite(x);

/** The link's header, checked as far as the format goes, and a reader at its series. */
function readHeader(hash: string): { head: Record<string, unknown>; r: Reader } {
  const h = hash.startsWith('#') ? hash.slice(1) : hash;
  if (h.length > MAX_LINK_CHARS)
    throw new LinkError(`the link is ${h.length} characters long; at most ${MAX_LINK_CHARS} are accepted`);
  const m = /^s=(\d+)\.(.*)$/.exec(h);
  if (!m) throw new LinkError('this is not a facedyn stimulus link (it must start with #s=1.)');
  if (Number(m[1]) !== LINK_VERSION)
    throw new LinkError(`stimulus link version ${m[1]} is not supported (this app reads version ${LINK_VERSION})`);
  if (m[2].length === 0) throw new LinkError('the link has no data (truncated?)');
  const r = new Reader(inflateBounded(unb64url(m[2])));
  for (const x of MAGIC) if (r.byte() !== x) throw new LinkError('the link data is not a facedyn stimulus (bad magic)');
  const ver = r.byte();
  if (ver !== LINK_VERSION) throw new LinkError(`stimulus data version ${ver} is not supported`);
  const hl = r.varint();
  if (hl < 2 || hl > 64 * 1024) throw new LinkError(`the link header length ${hl} is out of range`);
  let head: Record<string, unknown>;
  try {
    head = JSON.parse(new TextDecoder('utf-8', { fatal: true }).decode(r.bytes(hl)));
  } catch (e) {
    if (e instanceof LinkError) throw e;
    throw new LinkError('the link header is not valid JSON');
  }
  if (typeof head !== 'object' || head === null) throw new LinkError('the link header is not an object');
  return { head, r };
}

/** Landmarks a face may have (the epidermis has 468 vertices) and how far from the origin they may
 * lie (m; the core's bound on `adapt.landmarks`). */
const MAX_LANDMARKS = 468;
/** A head pose's components are a unit quaternion's and a translation within a metre. */
const MAX_POSE = 1;
const MAX_LANDMARK_M = 1;

/** Checks a face's shape and ranges (the core checks the warp itself when it builds the face); throws
 * LinkError naming the landmark. */
function checkFace(f: unknown): Face {
  const face = f as { landmarks?: unknown; smoothing_m?: unknown };
  if (typeof face !== 'object' || face === null || !Array.isArray(face.landmarks))
    throw new LinkError("the link's face has no landmark list");
  const l = face.landmarks as unknown[];
  if (l.length < 4 || l.length > MAX_LANDMARKS)
    throw new LinkError(`the link's face has ${l.length} landmarks; 4 to ${MAX_LANDMARKS} are accepted`);
  const seen = new Set<number>();
  l.forEach((x, k) => {
    const ok =
      Array.isArray(x) &&
      x.length === 2 &&
      Number.isInteger(x[0]) &&
      x[0] >= 0 &&
      x[0] < MAX_LANDMARKS &&
      Array.isArray(x[1]) &&
      x[1].length === 3 &&
      x[1].every((v: unknown) => isNum(v) && Math.abs(v) <= MAX_LANDMARK_M);
    if (!ok)
      throw new LinkError(
        `the link's face landmark ${k} is not [node 0…${MAX_LANDMARKS - 1}, [x, y, z] within ±${MAX_LANDMARK_M} m]`,
      );
    if (seen.has(x[0])) throw new LinkError(`the link's face has node ${x[0]} twice`);
    seen.add(x[0]);
  });
  const sm = face.smoothing_m;
  if (!isNum(sm) || sm < 0 || sm > 0.1)
    throw new LinkError(`the link's face smoothing ${String(sm).slice(0, 20)} is not between 0 and 0.1 m`);
  return { landmarks: l as Face['landmarks'], smoothing_m: sm };
}

/** The talker's face a link's header carries (null: the default face, or not a readable link), read
 * before the engine is built like `linkMuscles`. */
export function linkFace(hash: string): Face | null {
  try {
    const f = readHeader(hash).head.face;
    return f === undefined ? null : checkFace(f);
  } catch {
    return null;
  }
}

/** A muscle set's name as the core writes it, or null. */
function asMuscleSet(v: unknown): MuscleSet | null {
  return typeof v === 'string' && (MUSCLE_SETS as readonly string[]).includes(v) ? (v as MuscleSet) : null;
}

/** The muscle set a link's header names (the paper's when it names none), read before the engine is
 * built so that the page builds the face the link needs once; null when the hash is not a readable
 * link (decodeStimulus then says why). */
export function linkMuscles(hash: string): MuscleSet | null {
  try {
    return asMuscleSet(readHeader(hash).head.muscles ?? 'paper');
  } catch {
    return null;
  }
}

/** `count` interleaved series of `frames` values (each sent as its own run of differences, quantum
 * 1/`scale`), every value within ±`max`; `what(c)` names series c in the error. */
function readSeries(
  r: Reader,
  frames: number,
  count: number,
  scale: number,
  max: number,
  what: (c: number) => string,
): Float64Array {
  const out = new Float64Array(count * frames);
  for (let c = 0; c < count; c++) {
    let q = 0;
    for (let f = 0; f < frames; f++) {
      q += r.varint();
      if (Math.abs(q) > max * scale) throw new LinkError(`${what(c)} at frame ${f} is out of range`);
      out[count * f + c] = q / scale;
    }
  }
  return out;
}

/** Decodes a hash (with or without the leading `#`). Throws LinkError with a clear message. */
export function decodeStimulus(hash: string, expected: { modelVersion: string; rateHz: number }): Stimulus {
  const { head, r } = readHeader(hash);
  const model = head.model as { id?: unknown; version?: unknown } | undefined;
  if (!model || typeof model.id !== 'string' || typeof model.version !== 'string')
    throw new LinkError('the link does not say which model it is for');
  if (model.id !== MODEL_ID)
    throw new LinkError(`the link is for another model (“${model.id.slice(0, 60)}”), not ${MODEL_ID}`);
  if (model.version !== expected.modelVersion)
    throw new LinkError(
      `the link was made with model version ${model.version.slice(0, 30)}; this app has ${expected.modelVersion}, so it would not replay exactly`,
    );
  const rate = head.rate_hz;
  if (!isNum(rate) || rate !== expected.rateHz)
    throw new LinkError(`the link's frame rate ${String(rate)} Hz is not the model's ${expected.rateHz} Hz`);
  const frames = head.frames;
  if (!isNum(frames) || !Number.isInteger(frames) || frames < 1 || frames > MAX_FRAMES)
    throw new LinkError(`the link's frame count ${String(frames)} is not between 1 and ${MAX_FRAMES}`);
  const cs = head.command_scale;
  if (!isNum(cs) || cs < 0 || cs > 3)
    throw new LinkError(`the link's command scale ${String(cs)} is not between 0 and 3`);
  const view = head.view as { mode?: unknown; background?: unknown; dotPx?: unknown; dots?: unknown } | undefined;
  const mode = view?.mode;
  if (mode !== 'face' && mode !== 'points')
    throw new LinkError(`the link's view mode ${String(mode)} is not face or points`);
  const bg = view?.background;
  if (bg !== undefined && !(typeof bg === 'string' && /^#[0-9a-fA-F]{6}$/.test(bg)))
    throw new LinkError(`the link's background ${String(bg).slice(0, 20)} is not a colour #rrggbb`);
  const dotPx = view?.dotPx;
  if (dotPx !== undefined && !(isNum(dotPx) && dotPx >= 1 && dotPx <= 20))
    throw new LinkError(`the link's dot size ${String(dotPx)} is not between 1 and 20 px`);
  const dots = view?.dots;
  if (dots !== undefined && !(dots === 'lips' || dots === 'jaw' || dots === 'cheeks' || dots === 'brows'))
    throw new LinkError(`the link's dot region ${String(dots).slice(0, 20)} is not lips, jaw, cheeks or brows`);
  const muscles = asMuscleSet(head.muscles ?? 'paper');
  if (!muscles)
    throw new LinkError(`the link's muscle set ${String(head.muscles).slice(0, 20)} is not ${MUSCLE_SETS.join(', ')}`);
  const nc = CONTROLS_OF[muscles];
  if (head.controls !== undefined && head.controls !== nc)
    throw new LinkError(
      `the link has ${String(head.controls).slice(0, 10)} controls; the ${muscles} muscle set has ${nc}`,
    );
  const face = head.face === undefined ? undefined : checkFace(head.face);
  const man = (head.manipulation ?? {}) as Record<string, unknown>;
  const amplitude = isNum(man.amplitude) ? man.amplitude : 1;
  const timeScale = isNum(man.timeScale) ? man.timeScale : 1;
  const fr =
    Array.isArray(man.frameRange) && man.frameRange.length === 2 && man.frameRange.every(isNum)
      ? (man.frameRange as [number, number])
      : null;
  const lowpassHz = isNum(man.lowpassHz) ? man.lowpassHz : null;
  const source = typeof man.source === 'string' ? man.source.slice(0, 200) : '';
  // at least one byte per value must remain: refuse before allocating
  if (r.left < (nc + 1) * frames)
    throw new LinkError(
      `the link data is truncated: ${frames} frames need at least ${(nc + 1) * frames} bytes, ${r.left} remain`,
    );
  const commands = new Float64Array(nc * frames);
  for (let c = 0; c < nc; c++) {
    let q = 0;
    for (let f = 0; f < frames; f++) {
      q += r.varint();
      if (Math.abs(q) > 3 * CMD_SCALE * 10) throw new LinkError(`command ${c} at frame ${f} is out of range`);
      commands[nc * f + c] = q / CMD_SCALE;
    }
  }
  const jaw = new Float64Array(frames);
  let q = 0;
  for (let f = 0; f < frames; f++) {
    q += r.varint();
    if (Math.abs(q) > Math.PI * JAW_SCALE) throw new LinkError(`the jaw angle at frame ${f} is out of range`);
    jaw[f] = q / JAW_SCALE;
  }
  let jawShift: Float64Array | undefined;
  if (head.jaw_shift !== undefined && head.jaw_shift !== true)
    throw new LinkError(`the link's jaw_shift ${String(head.jaw_shift).slice(0, 10)} is not true`);
  if (head.jaw_shift === true) {
    if (r.left < 2 * frames)
      throw new LinkError(
        `the link's jaw translation is truncated: ${frames} frames need at least ${2 * frames} bytes, ${r.left} remain`,
      );
    jawShift = readSeries(
      r,
      frames,
      2,
      SHIFT_SCALE,
      MAX_SHIFT,
      (c) => `the jaw's ${c === 0 ? 'protrusion' : 'lateral shift'}`,
    );
  }
  let headPose: Float64Array | undefined;
  if (head.head_motion !== undefined && head.head_motion !== true)
    throw new LinkError(`the link's head_motion ${String(head.head_motion).slice(0, 10)} is not true`);
  if (head.head_motion === true) {
    if (r.left < 7 * frames)
      throw new LinkError(
        `the link's head motion is truncated: ${frames} frames need at least ${7 * frames} bytes, ${r.left} remain`,
      );
    headPose = readSeries(r, frames, 7, POSE_SCALE, MAX_POSE, (c) => `the head pose's value ${c}`);
    for (let f = 0; f < frames; f++) {
      const n = Math.hypot(headPose[7 * f], headPose[7 * f + 1], headPose[7 * f + 2], headPose[7 * f + 3]);
      if (Math.abs(n - 1) > 1e-4)
        throw new LinkError(`the head pose at frame ${f} is not a rotation (|q| = ${n.toFixed(6)})`);
    }
  }
  if (r.left !== 0) throw new LinkError(`the link has ${r.left} unexpected bytes after the data`);
  return {
    model: { id: model.id, version: model.version },
    rateHz: rate,
    muscles,
    ...(face ? { face } : {}),
    ...(headPose ? { head: headPose } : {}),
    commands,
    jaw,
    ...(jawShift ? { jawShift } : {}),
    commandScale: cs,
    view: {
      mode,
      ...(bg !== undefined ? { background: bg as string } : {}),
      ...(dotPx !== undefined ? { dotPx: dotPx as number } : {}),
      ...(dots !== undefined ? { dots: dots as 'lips' | 'jaw' | 'cheeks' | 'brows' } : {}),
    },
    manipulation: { amplitude, timeScale, frameRange: fr, lowpassHz, source },
  };
}
