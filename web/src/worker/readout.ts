// What the core worker reads out of the engine once built (the face's geometry), after a preparation or the demo's loading (the report, the
// targets as f32 for the markers drawn on the page, and the jaw and head series) and the playback's nodes
// as a motion file — one event each, with the buffers it transfers. Split out of `core.worker.ts`, which keeps the messages and the modes.
import { Engine } from '../core-pkg/facedyn_core.js';
import type { Playback } from './playback';
import { REGIONS, type Event, type ModelInfo, type Region, type Request } from './protocol';

/** One event for the page and the buffers it hands over. */
export interface Readout {
  event: Event;
  transfer: Transferable[];
}

/** Frames read out of the engine at a time: a block's copy in the module's memory stays small. */
const BLOCK_FRAMES = 1024;

/** The targets of the engine's recording, frames × markers × 3 as f32 (m). */
function targetsF32(engine: Engine, frames: number, markers: number): Float32Array {
  const t = new Float32Array(frames * markers * 3);
  for (let f = 0; f < frames; f += BLOCK_FRAMES)
    engine.writeTargetsF32(f, t.subarray(3 * markers * f, 3 * markers * Math.min(frames, f + BLOCK_FRAMES)));
  return t;
}

/** A segment worker's part handed to the engine a block of frames at a time (see `targetsF32`: the
 * second half of a 10-minute run is 13 MB, which one call would have added to the module's memory). */
export function addSegmentPart(
  engine: Engine,
  controls: number,
  part: { json: string; commands: Float64Array; trail: Float64Array },
) {
  const { json, commands, trail } = part;
  const frames = commands.length / controls;
  const per = frames > 0 ? trail.length / frames : 0;
  let f = 0;
  // a part that is not whole frames goes in one call, for the engine to say what is wrong with it
  if (Number.isInteger(frames) && Number.isInteger(per))
    for (; f + BLOCK_FRAMES < frames; f += BLOCK_FRAMES) {
      const to = f + BLOCK_FRAMES;
      engine.addSegmentPartFrames(commands.subarray(controls * f, controls * to), trail.subarray(per * f, per * to));
    }
  engine.addSegmentPart(json, commands.subarray(controls * f), trail.subarray(per * f));
}

/** The inversion's commands, frames × controls, read in blocks (see `targetsF32`); `frames` solved,
 * as its report says (not a whole number: all at once). */
export function inversionCommands(engine: Engine, controls: number, frames: unknown): Float64Array {
  if (typeof frames !== 'number' || !Number.isInteger(frames) || frames < 0) return engine.inversionCommands();
  const out = new Float64Array(frames * controls);
  for (let f = 0; f < frames; f += BLOCK_FRAMES)
    out.set(engine.inversionCommandsRange(f, Math.min(frames, f + BLOCK_FRAMES)), f * controls);
  return out;
}

/** The targets of frames from … to (f64, frames × markers × 3), read in blocks (see `targetsF32`). */
export function targetsF64(engine: Engine, from: number, to: number): Float64Array {
  if (from >= to) return new Float64Array(engine.targetsRange(from, to)); // the engine's error
  const per = 3 * engine.markerCount();
  const t = new Float64Array((to - from) * per);
  for (let f = from; f < to; f += BLOCK_FRAMES)
    t.set(engine.targetsRange(f, Math.min(to, f + BLOCK_FRAMES)), (f - from) * per);
  return t;
}

/** Prepares the engine's recording with `optionsJson`; the `prepared` event. */
export function preparedEvent(engine: Engine, optionsJson: string): Readout {
  const reportJson = engine.prepare(optionsJson);
  const jaw = new Float64Array(engine.jawSeries());
  const markers = engine.markerCount();
  const targets = targetsF32(engine, jaw.length, markers);
  const headPose = new Float64Array(engine.headPose());
  const jawShift = new Float64Array(engine.jawShiftSeries());
  return {
    event: { type: 'prepared', reportJson, targets, markers, frames: jaw.length, jaw, jawShift, headPose },
    transfer: [targets.buffer, headPose.buffer],
  };
}

/** Loads the paper's Experiment 1 as the engine's recording; the `demo` event. */
export function demoEvent(engine: Engine): Readout {
  const json = engine.loadExperiment1();
  const frames = JSON.parse(json).frames as number;
  const markers = engine.markerCount();
  const targets = targetsF32(engine, frames, markers);
  return { event: { type: 'demo', json, targets, markers, frames }, transfer: [targets.buffer] };
}

/** The playback's `nodes` replayed from rest as a motion file (C3D or TRC, mm, the model's frame) at `rateHz`. */
export function motionFileEvent(
  engine: Engine,
  pb: Playback,
  msg: Extract<Request, { type: 'motionFile' }>,
  rateHz: number,
): Readout {
  const mm = pb.nodeTrajectories(engine, msg.nodes).map((v) => v * 1000);
  const bytes = new Uint8Array(Engine.motionFile(msg.format, JSON.stringify(msg.names), rateHz, mm));
  return { event: { type: 'motionFile', id: msg.id, bytes, frames: pb.frames }, transfer: [bytes.buffer] };
}

/** The engine just built, for the page: its description, the face's geometry at rest and the core's
 * inversion defaults for a recording (the form takes them from here). */
export function readyEvent(engine: Engine, info: ModelInfo, faceKey: string): Event {
  const rest = new Float32Array(engine.vertexCount() * 3);
  engine.writePositions(rest);
  const o = JSON.parse(Engine.recordingInversionOptionsJson()) as { w_size: number; w_change: number };
  return {
    type: 'ready',
    info,
    triangles: new Uint32Array(engine.triangleIndices()),
    segmentOwners: new Uint32Array(engine.muscleSegmentOwners()),
    mirror: new Uint32Array(engine.mirrorNodes()),
    regions: Object.fromEntries(REGIONS.map((r) => [r, new Uint32Array(engine.regionNodes(r))])) as Record<
      Region,
      Uint32Array
    >,
    eyes: new Float64Array(engine.eyes()),
    jawHinge: new Float64Array(engine.jawHinge()),
    rest,
    faceKey,
    recordingDefaults: { w_size: o.w_size, w_change: o.w_change },
  };
}
