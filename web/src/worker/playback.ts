// The core worker's playback: a command series (and its jaw poses) replayed on the engine, frame by
// frame, with the state after every SNAP_EVERY-th frame kept so that a seek re-simulates at most
// SNAP_EVERY − 1 frames; after a parallel inversion, the snapshots past the first segment are filled a
// little per tick by the exact replay (`fill`). Split out of `core.worker.ts`, which keeps the
// messages, the explorer and the inversion.
import type { Engine } from '../core-pkg/facedyn_core.js';
import { SNAP_EVERY } from './protocol';

export class Playback {
  /** frames × controls, unscaled */
  commands: Float64Array<ArrayBufferLike> = new Float64Array(0);
  jaw: Float64Array<ArrayBufferLike> = new Float64Array(0);
  /** the 3-DOF jaw's protrusion and lateral shift (m), 2 per frame; empty: the jaw only turns */
  jawShift: Float64Array<ArrayBufferLike> = new Float64Array(0);
  /** the command scale the stimulus is played at (snapshots are of this scale) */
  scale = 1;
  /** the frame the engine state is at (−1 = rest) */
  frame = -1;
  playing = false;
  speed = 1;
  /** frames owed to the playback clock (speed × ticks, stepped in whole frames) */
  carry = 0;
  /** frame index → state after that frame */
  snapshots = new Map<number, Uint8Array>();
  /** after a parallel run, where the replay that fills the snapshots past the first segment is */
  fill: { frame: number; state: Uint8Array } | null = null;

  /** `engine`: the worker's engine now; `controls`: its model's control count. */
  constructor(
    private engine: () => Engine | null,
    private controls: () => number,
  ) {}

  get frames() {
    return this.jaw.length;
  }

  /** Frame `k`'s commands at the playback's scale. */
  scaled(k: number): Float64Array {
    const n = this.controls();
    const c = this.commands.subarray(n * k, n * k + n);
    return this.scale === 1 ? c : c.map((v) => v * this.scale);
  }

  /** Simulates frame `f` on the engine (its commands at the playback's scale, its jaw pose). */
  step(engine: Engine, f: number) {
    if (this.jawShift.length === 0) engine.stepFrame(this.scaled(f), this.jaw[f]);
    else engine.stepFramePose(this.scaled(f), this.jaw[f], this.jawShift[2 * f], this.jawShift[2 * f + 1]);
  }

  /** Brings the engine to the state after frame `k` (−1 = rest) from the nearest snapshot. */
  goTo(k: number) {
    const engine = this.engine();
    if (!engine || k === this.frame) return;
    let from = -1;
    if (k > this.frame && this.frame >= 0 && k - this.frame < SNAP_EVERY) from = this.frame;
    else {
      for (let s = Math.floor(k / SNAP_EVERY) * SNAP_EVERY + SNAP_EVERY - 1; s >= 0; s -= SNAP_EVERY) {
        if (s <= k && this.snapshots.has(s)) {
          from = s;
          break;
        }
      }
      if (from >= 0) engine.restore(this.snapshots.get(from)!);
      else engine.reset();
    }
    for (let f = from + 1; f <= k; f++) {
      this.step(engine, f);
      if ((f + 1) % SNAP_EVERY === 0 && !this.snapshots.has(f)) this.snapshots.set(f, engine.snapshot());
    }
    // a frame restored from its snapshot, not stepped: a profile's corrective follows its commands
    if (from === k && k >= 0) {
      const [p, l] = this.jawShift.length ? [this.jawShift[2 * k], this.jawShift[2 * k + 1]] : [0, 0];
      engine.correctFor(this.scaled(k), this.jaw[k], p, l);
    }
    this.frame = k;
  }

  /** Plays `cmds` / `jaw` (/ `jawShift`) from rest (playing when there is a frame). */
  start(cmds: Float64Array, jaw: Float64Array, jawShift: Float64Array = new Float64Array(0)) {
    if (jawShift.length !== 0 && jawShift.length !== 2 * jaw.length)
      throw new Error(`${jawShift.length / 2} jaw shifts for ${jaw.length} jaw angles`);
    this.commands = cmds;
    this.jaw = jaw;
    this.jawShift = jawShift;
    this.snapshots = new Map();
    this.frame = -1;
    this.fill = null;
    this.engine()?.reset();
    this.playing = jaw.length > 0;
    this.carry = 0;
  }

  /** Nothing to play (a new engine). */
  clear() {
    this.start(new Float64Array(0), new Float64Array(0));
  }

  /** The frames' states changed (another scale, another face): the frame shown re-simulated. */
  resimulate() {
    this.snapshots = new Map();
    this.fill = null;
    if (this.frames === 0) return;
    const k = Math.max(0, this.frame);
    this.frame = -1;
    this.goTo(k);
  }

  /** The next frame the clock asks for at `speed` (looping), stepped to; null when none is due. */
  advance(): number | null {
    this.carry += this.speed;
    const steps = Math.min(4, Math.floor(this.carry));
    if (steps < 1) return null;
    this.carry -= steps;
    let k = this.frame + steps;
    if (k >= this.frames) k = 0; // loop
    this.goTo(k);
    return steps;
  }

  /** Re-simulates from rest to frame `k` (the exact replay the link test compares). */
  replayTo(k: number) {
    const engine = this.engine();
    if (!engine) return;
    engine.reset();
    this.frame = -1;
    for (let f = 0; f <= k; f++) this.step(engine, f);
    this.frame = k;
  }

  /** The positions (f64, metres) after frame `k`, re-simulated from rest: the stimulus-link test compares
   * these bit for bit. */
  positionsAt(engine: Engine, k: number): Float64Array {
    this.replayTo(k);
    const out = new Float64Array(engine.vertexCount() * 3);
    engine.writePositionsF64(out);
    return out;
  }

  /** The replayed positions (m) of `nodes` for every frame, frames × nodes × 3, from rest (the engine left
   * at rest). */
  nodeTrajectories(engine: Engine, nodes: number[]): Float64Array {
    const out = new Float64Array(this.frames * nodes.length * 3);
    const all = new Float64Array(engine.vertexCount() * 3);
    engine.reset();
    for (let f = 0; f < this.frames; f++) {
      this.step(engine, f);
      engine.writePositionsF64(all);
      nodes.forEach((v, j) => out.set(all.subarray(3 * v, 3 * v + 3), (f * nodes.length + j) * 3));
    }
    engine.reset();
    this.frame = -1;
    return out;
  }

  /** Replays up to `budgetMs` of the frames past the snapshots a parallel run left, keeping a snapshot
   * every SNAP_EVERY frames (the playback's own state is put back as it was). */
  fillSnapshots(budgetMs: number) {
    const engine = this.engine();
    if (!engine || !this.fill) return;
    if (this.scale !== 1) {
      this.fill = null;
      return;
    }
    const keep = engine.snapshot();
    engine.restore(this.fill.state);
    const t0 = performance.now();
    let f = this.fill.frame;
    while (f + 1 < this.frames && performance.now() - t0 < budgetMs) {
      f++;
      this.step(engine, f);
      if ((f + 1) % SNAP_EVERY === 0) this.snapshots.set(f, engine.snapshot());
    }
    this.fill = f + 1 < this.frames ? { frame: f, state: engine.snapshot() } : null;
    engine.restore(keep);
  }
}
