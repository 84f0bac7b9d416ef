// The core worker: owns the wasm Engine. Three modes:
// - explore: steps the simulation at the data rate with the sliders' commands;
// - invert: solves one frame per call in chunks of ~40 ms, posting progress and the solved face, and
//   reading messages (Cancel) between chunks;
// - playback: re-simulates the solved commands (× a command scale) from rest (`playback.ts`, driven by
//   `playback-messages.ts`). Only commands, jaw angles and a state snapshot every SNAP_EVERY frames
//   are kept — never every vertex of every frame — and a seek restores the nearest snapshot and steps
//   forward (the simulation is deterministic, so the result is bit-identical to stepping from rest;
//   after a parallel run, past the first segment, the segments' own states serve until the exact
//   replay, filled a little per tick, replaces them).
import init, { Engine } from '../core-pkg/facedyn_core.js';
import { linkReply, linkSetup } from './link-codec';
import { exposeWasmMemory } from './wasm-memory';
import {
  MAX_SEGMENTS,
  PARALLEL_MIN_FRAMES,
  PROTOCOL_VERSION,
  SEGMENT_OVERLAP,
  SNAP_EVERY,
  allFinite,
  faceKey,
  type Event,
  type Face,
  type FrameReport,
  type ModelInfo,
  type MuscleSet,
  type Request,
} from './protocol';
import { SegmentPool, segmentSource } from './pool';
import { Playback } from './playback';
import { addSegmentPart, demoEvent, inversionCommands, preparedEvent, readyEvent } from './readout';
import { Calibration } from './calibration';
import { playbackMessage, type PlaybackHost } from './playback-messages';
import { Stillness } from './stillness';

/** The wasm module, fetched and compiled as soon as the worker starts (before the page's `init`: the
 * page builds its view meanwhile); a failure is reported by the first message that needs it. */
const wasmReady = init();
wasmReady.catch(() => {});

let engine: Engine | null = null;
let info: ModelInfo | null = null;
let commands = new Float64Array(0);
let jawRad = 0; // the jaw target set by the UI
let jawNow = 0; // the jaw the simulation is given, slewed toward the target
/** The UI's jaw slider is slewed at 180°/s: a slider jump is not a physiological jaw movement, and the
 * model refuses rotations faster than its jaw.max_speed_deg_per_s (240°/s by default). */
const JAW_SLEW_RAD_PER_S = (180 * Math.PI) / 180;
let running = true;
const still = new Stillness();
/** The explorer from here on, its still frames counted afresh. */
function enterExplorer() {
  mode = 'explore';
  still.reset();
}
let owed: { frame: number; ms: number } | null = null;
let mode: 'explore' | 'invert' | 'playback' = 'explore';
const pool: { positions: Float32Array; muscleLines: Float32Array }[] = [];
/** The lengths of the current engine's display buffers (a returned buffer of another is dropped). */
let bufferLengths = { positions: -1, muscleLines: -1 };
let timer: ReturnType<typeof setInterval> | null = null;

// inversion state
let lastInvertFrame = 0;
let invertSnapshots = new Map<number, Uint8Array>();
/** A running inversion: `own` frames solved here; in a parallel run this worker stops at `ownEnd` (the
 * first segment's end) and the pool solves the rest. */
interface Job {
  run: number;
  total: number;
  t0: number;
  cancelled: boolean;
  /** cancelled by a move to the explorer: no switch to playback when it ends */
  toExplore?: boolean;
  evals: number;
  own: number;
  ownEnd?: number;
  pool?: SegmentPool;
  ownSnapshot?: Uint8Array;
  /** the solved face shown at most this often (ms) */
  faceEveryMs: number;
}
let invertJob: Job | null = null;
/** True while the engine's targets are a prepared recording (a parallel run needs one; the demo and a
 * stimulus are not). */
let prepared = false;

/** The playback of the last inversion or stimulus. */
const pb = new Playback(() => engine, nc);
const calibration = new Calibration(
  () => engine,
  (e) => post(e),
  () => {
    // the physics changed: the inversion and its playback are dropped
    dropJob();
    pb.clear();
    enterExplorer();
  },
);

function post(e: Event, transfer: Transferable[] = []) {
  (self as unknown as Worker).postMessage(e, transfer);
}

function fail(where: string, err: unknown, id?: number) {
  post({ type: 'error', where, message: err instanceof Error ? err.message : String(err), id });
}

/** Controls of the engine's model (the length of one frame's commands). */
function nc() {
  return info?.controls ?? 7;
}

function send(kind: 'explore' | 'invert' | 'playback', frame: number, ms: number, fromInversion = false) {
  if (!engine) return;
  const buf = pool.pop();
  if (!buf) {
    // the main thread still holds every buffer: skip a display frame, not a sim frame — but a frame
    // asked for (a seek) is owed and sent when a buffer comes back
    if (kind === 'playback' && !pb.playing) owed = { frame, ms };
    return;
  }
  if (fromInversion) engine.writeInversionPositions(buf.positions);
  else engine.writePositions(buf.positions);
  if (kind === 'explore') still.note(buf.positions);
  engine.writeMuscleLines(buf.muscleLines);
  if (!allFinite(buf.positions)) {
    pool.push(buf);
    running = false;
    fail('simulation', new Error('non-finite positions'));
    return;
  }
  post(
    {
      type: 'frame',
      mode: kind,
      frame,
      positions: buf.positions,
      muscleLines: buf.muscleLines,
      activations: new Float64Array(engine.activations()),
      jawDeg: (engine.jawAngle() * 180) / Math.PI,
      jawShiftMm: jawShiftMm(engine),
      msPerFrame: ms,
    },
    [buf.positions.buffer, buf.muscleLines.buffer],
  );
}

/** The engine's jaw translation now (mm), protrusion then lateral shift. */
function jawShiftMm(e: Engine): [number, number] {
  const s = e.jawShift();
  return [s[0] * 1000, s[1] * 1000];
}

function tick() {
  if (!engine || !info || !running) return;
  if (mode === 'playback' && pb.fill) {
    try {
      pb.fillSnapshots(pb.playing ? 10 : 14);
    } catch (err) {
      pb.fill = null;
      fail('playback', err);
    }
  }
  if (mode === 'explore') {
    if (pool.length === 0) return;
    if (still.resting && Math.abs(jawRad - jawNow) < 1e-12) return;
    const t0 = performance.now();
    try {
      const maxStep = JAW_SLEW_RAD_PER_S / info.frame_rate_hz;
      jawNow += Math.max(-maxStep, Math.min(maxStep, jawRad - jawNow));
      engine.stepFrame(commands, jawNow);
    } catch (err) {
      running = false;
      fail('simulation', err);
      return;
    }
    send('explore', engine.frame(), performance.now() - t0);
  } else if (mode === 'playback' && pb.playing && pb.frames > 0) {
    if (pool.length === 0) return;
    const t0 = performance.now();
    let steps: number | null;
    try {
      steps = pb.advance();
    } catch (err) {
      pb.playing = false;
      fail('playback', err);
      return;
    }
    if (steps !== null) send('playback', pb.frame, (performance.now() - t0) / steps);
  }
}

/** Solves the job's next chunk of frames (a chunk scheduled for a job since dropped does nothing). */
function invertChunk(job: Job) {
  if (!engine || invertJob !== job) return;
  if (job.cancelled) {
    stopPool(job);
    return finishInversion(`cancelled after ${job.own} frames`);
  }
  const t0 = performance.now();
  let last: FrameReport | null = null;
  const fresh: number[] = [];
  const rmsSeries: number[] = [];
  let from = -1;
  let finished: string | null | undefined;
  try {
    while (performance.now() - t0 < 40) {
      if (job.ownEnd !== undefined && job.own >= job.ownEnd) break;
      const r = engine.invertNextFrame();
      if (r === 'null') {
        finished = null;
        break;
      }
      last = JSON.parse(r);
      job.own = last!.frame + 1;
      dropRewound(invertSnapshots, last!.rewound_from);
      // the inversion passes through every state of the replay: keep a snapshot every SNAP_EVERY frames
      // (frames are 0-based: the snapshot after frame k, for k + 1 a multiple of SNAP_EVERY)
      if ((last!.frame + 1) % SNAP_EVERY === 0) invertSnapshots.set(last!.frame, engine.inversionSnapshot());
      if (from < 0) from = last!.frame;
      fresh.push(...last!.commands);
      rmsSeries.push(talkerRms(last!));
      job.evals += last!.evals;
    }
  } catch (err) {
    fail('inversion', err);
    finished = err instanceof Error ? err.message : String(err);
  }
  if (last) {
    const showFace = performance.now() - lastInvertFrame > job.faceEveryMs;
    if (showFace) lastInvertFrame = performance.now();
    postProgress(job, last.frame + 1, talkerRms(last), from, Float64Array.from(fresh), rmsSeries);
    // the solved face a few times a second: drawing costs the inversion time (software GL)
    if (showFace) send('invert', last.frame, 0, true);
  }
  if (finished !== undefined) {
    stopPool(job);
    return finishInversion(finished);
  }
  if (job.ownEnd !== undefined && job.own >= job.ownEnd) {
    // the first segment is done: wait for the others, then stitch
    job.ownSnapshot ??= engine.inversionSnapshot();
    const pool = job.pool!;
    if (!last) postProgress(job, job.own, NaN, job.own, new Float64Array(0), []);
    if (pool.complete) return stitch(job);
    setTimeout(() => invertChunk(job), 100);
    return;
  }
  setTimeout(() => invertChunk(job), 0);
}

/** After a rewind (the core solved frames from `from` on again): the snapshots after them are gone. */
function dropRewound(snapshots: Map<number, Uint8Array>, from: number | undefined) {
  if (from === undefined) return;
  for (const f of [...snapshots.keys()]) if (f >= from) snapshots.delete(f);
}

/** A frame's RMS as the results give it: in the talker's mm (the solver's own is in the targets'
 * space, the model's mm on the default face; a NaN — no tracked marker present — stays a gap). */
function talkerRms(r: FrameReport): number {
  return r.rms_talker_mm ?? NaN;
}

/** The job's progress: frames `done` from frame 0 on, those of `newCommands` from `from` on. */
function postProgress(
  job: Job,
  done: number,
  rms: number,
  from: number,
  newCommands: Float64Array,
  rmsSeries: number[],
) {
  const solved = job.own + (job.pool?.framesSolved ?? 0);
  const workers = job.pool ? job.pool.size + 1 : 1;
  const elapsedMs = performance.now() - job.t0;
  post({
    type: 'progress',
    run: job.run,
    done,
    solved,
    workers,
    total: job.total,
    rms,
    evals: job.evals,
    elapsedMs,
    from,
    newCommands,
    rmsSeries,
  });
}

/** Starts the segment workers of a parallel run when the recording is long enough and the machine
 * has more than one core; the core worker keeps the first segment. */
function startPool(job: Job, optionsJson: string, most = MAX_SEGMENTS) {
  const cores = Math.min(MAX_SEGMENTS, most, navigator.hardwareConcurrency || 1);
  if (!engine || !info || !prepared || cores < 2 || job.total < PARALLEL_MIN_FRAMES) return;
  const plan = JSON.parse(engine.segmentPlanJson(cores, SEGMENT_OVERLAP)) as [number, number, number][];
  if (plan.length < 2) return;
  const src = segmentSource(engine, optionsJson);
  job.pool = new SegmentPool(plan, src, (why) => poolFailed(job, why));
  job.ownEnd = plan[0][2];
}

function stopPool(job: Job) {
  job.pool?.stop();
  job.pool = undefined;
}

/** Drops the running inversion without a word (the page left it: another recording, preparation,
 * correspondences, the demo, a stimulus or another engine). */
function dropJob() {
  if (!invertJob) return;
  stopPool(invertJob);
  invertJob = null;
  if (mode === 'invert') enterExplorer();
}

/** A segment worker failed: the core worker goes on alone from where it is (nothing solved is lost). */
function poolFailed(job: Job, why: string) {
  if (invertJob !== job) return;
  job.pool = undefined;
  job.ownEnd = undefined;
  fail('parallel inversion', new Error(`${why}; continuing in this worker alone`));
}

function stitch(job: Job) {
  if (!engine) return;
  const parts = job.pool!.parts;
  const own = job.own;
  const ownSnapshot = job.ownSnapshot;
  stopPool(job);
  try {
    for (const p of parts) addSegmentPart(engine, nc(), p!);
    engine.stitchSegments();
  } catch (err) {
    // the parts do not fit: the first segment's frames stay the inversion; go on alone
    fail(
      'parallel inversion',
      new Error(`${err instanceof Error ? err.message : String(err)}; continuing in this worker alone`),
    );
    job.ownEnd = undefined;
    setTimeout(() => invertChunk(job), 0);
    return;
  }
  finishInversion(null);
  if (pb.scale !== 1) return;
  // seeks past the first segment start at once from the segments' own states (within hundredths of a
  // mm of the replay); the exact replay from the first segment's end replaces them as it goes
  for (const p of parts)
    for (const s of p!.snapshots) if (!pb.snapshots.has(s.frame)) pb.snapshots.set(s.frame, s.state);
  if (ownSnapshot && pb.frames > own) pb.fill = { frame: own - 1, state: ownSnapshot };
}

function finishInversion(stopped: string | null) {
  if (!engine || !invertJob) return;
  const elapsedMs = performance.now() - invertJob.t0;
  const run = invertJob.run;
  const toExplore = invertJob.toExplore;
  invertJob = null;
  let reportJson = '{}';
  try {
    reportJson = engine.inversionReportJson();
  } catch (err) {
    fail('report', err);
  }
  const report = JSON.parse(reportJson);
  // each array copied once out of the module for the playback here and once for the page, that copy
  // handed over (a 10-minute run's commands are 5.8 MB: every other copy was garbage at the run's peak)
  const cmds = inversionCommands(engine, nc(), report.frames);
  const jaw = engine.jawSeries().slice(0, cmds.length / nc());
  const jawShift = engine.jawShiftSeries().slice(0, 2 * jaw.length);
  const why = stopped ?? report.stopped ?? null;
  const page = { commands: cmds.slice(), jaw: jaw.slice(), jawShift: jawShift.slice() };
  post({ type: 'inverted', run, reportJson, ...page, stopped: why, elapsedMs }, [
    page.commands.buffer,
    page.jaw.buffer,
    page.jawShift.buffer,
  ]);
  const snaps = invertSnapshots;
  invertSnapshots = new Map();
  pb.start(cmds, jaw, jawShift);
  mode = 'playback';
  if (pb.scale === 1) pb.snapshots = snaps;
  // cancelled by a move to the explorer: what was solved is ready to play, the explorer stays on
  if (toExplore) {
    enterExplorer();
    pb.playing = false;
  }
}

/** The shown face's epidermis at rest. */
/** (Re)builds the engine on a muscle set and announces it ('ready'): everything of the previous engine
 * (recording, inversion, playback) is dropped with it. */
/** `faceKey` of the talker's face the engine was built with ('' = the default face alone). */
let builtFace = '';
function build(muscles: MuscleSet, face: Face | null) {
  // a talker's face (a link's) beside the default one; its landmarks go in as numbers (bit for bit)
  const next = face
    ? Engine.newAdapted(
        Engine.configJsonFor(muscles),
        Uint32Array.from(face.landmarks.map((l) => l[0])),
        Float64Array.from(face.landmarks.flatMap((l) => l[1])),
        face.smoothing_m,
      )
    : new Engine(Engine.configJsonFor(muscles));
  builtFace = faceKey(face);
  dropJob();
  calibration.reset();
  engine?.free();
  engine = next;
  prepared = false;
  info = JSON.parse(engine.infoJson()) as ModelInfo;
  commands = new Float64Array(info.controls);
  jawRad = 0;
  jawNow = 0;
  enterExplorer();
  pb.clear();
  const n = engine.vertexCount() * 3;
  const m = engine.muscleSegmentCount() * 6;
  bufferLengths = { positions: n, muscleLines: m };
  pool.length = 0;
  for (let k = 0; k < 3; k++) pool.push({ positions: new Float32Array(n), muscleLines: new Float32Array(m) });
  post(readyEvent(engine, info, builtFace));
  if (timer) clearInterval(timer);
  timer = setInterval(tick, 1000 / info.frame_rate_hz);
}

/** The explorer's messages and the display buffers' return: true when `msg` was one. */
function explorerMessage(msg: Request): boolean {
  switch (msg.type) {
    case 'setCommands':
      commands = Float64Array.from(msg.commands);
      jawRad = (msg.jawDeg * Math.PI) / 180;
      still.reset();
      return true;
    case 'explore':
      if (invertJob) {
        invertJob.cancelled = true;
        invertJob.toExplore = true;
      }
      if (mode !== 'explore') {
        engine?.reset();
        jawNow = 0;
      }
      enterExplorer();
      return true;
    case 'reset':
      still.reset();
      engine?.reset();
      commands = new Float64Array(nc());
      jawRad = 0;
      jawNow = 0;
      pb.frame = -1;
      return true;
    case 'run':
      running = msg.running;
      return true;
    case 'returnBuffer':
      // a buffer of an engine built before the last 'ready' (another muscle set) is dropped
      if (msg.muscleLines.length !== bufferLengths.muscleLines || msg.positions.length !== bufferLengths.positions)
        return true;
      pool.push({ positions: msg.positions, muscleLines: msg.muscleLines });
      if (owed && mode === 'playback' && owed.frame === pb.frame) {
        const o = owed;
        owed = null;
        send('playback', o.frame, o.ms);
      } else owed = null;
      return true;
    default:
      return false;
  }
}

/** What the playback's messages act on (`playback-messages.ts`). */
const playbackHost: PlaybackHost = {
  engine: () => engine,
  pb,
  toPlayback: () => (mode = 'playback'),
  isPlayback: () => mode === 'playback',
  show: (frame, ms) => send('playback', frame, ms),
  post,
  dropJob,
  nc,
  rateHz: () => info?.frame_rate_hz ?? 60,
};

self.onmessage = async (ev: MessageEvent<Request>) => {
  const msg = ev.data;
  if (!msg || msg.v !== PROTOCOL_VERSION) {
    fail('protocol', new Error(`unsupported message ${JSON.stringify((msg as { type?: string })?.type)}`));
    return;
  }
  try {
    if (playbackMessage(msg, playbackHost) || explorerMessage(msg)) return;
    switch (msg.type) {
      case 'init':
      case 'setMuscles': {
        post({ type: 'building' });
        exposeWasmMemory((await wasmReady).memory);
        // a link's own muscle set and face from the start (the face is built once)
        const need = msg.type === 'init' && msg.link ? linkSetup(msg.link) : null;
        build(need?.muscles ?? msg.muscles, need ? need.face : (msg.face ?? null));
        break;
      }
      case 'encodeLink':
      case 'decodeLink':
        if (!info) throw new Error('the model is not ready yet');
        post(linkReply(msg, { modelVersion: info.version, rateHz: info.frame_rate_hz }));
        break;
      case 'importFile': {
        if (!engine) throw new Error('the model is not ready yet');
        dropJob();
        const summaryJson = engine.importFile(new Uint8Array(msg.bytes), msg.format, msg.rateHz);
        calibration.imported(msg.format, msg.rateHz);
        prepared = false;
        post({ type: 'imported', summaryJson, name: msg.name });
        break;
      }
      case 'prepare': {
        if (!engine) throw new Error('the model is not ready yet');
        dropJob();
        engine.setTestSplit(msg.testSplit ?? 0);
        const { event, transfer } = preparedEvent(engine, msg.optionsJson);
        calibration.prepared(msg.optionsJson, msg.testSplit ?? 0);
        prepared = true;
        post(event, transfer);
        break;
      }
      case 'loadDemo': {
        if (!engine) throw new Error('the model is not ready yet');
        // the paper's Experiment 1 is defined on the paper's muscles
        if (info?.muscle_set !== 'paper' || builtFace) build('paper', null);
        dropJob();
        prepared = false;
        engine.setTestSplit(0);
        calibration.prepared(null, 0);
        const { event, transfer } = demoEvent(engine);
        post(event, transfer);
        break;
      }
      case 'setCorrespondences': {
        dropJob();
        const json = JSON.stringify({ tracked: msg.tracked, heldOut: msg.heldOut });
        engine?.setCorrespondences(json);
        calibration.correspondences(json);
        break;
      }
      case 'invert': {
        if (!engine) throw new Error('the model is not ready yet');
        if (invertJob) throw new Error('an inversion is already running');
        const opts = JSON.stringify(msg.options);
        if (msg.resume && msg.resume.length > 0) engine.resumeInversion(opts, msg.resume);
        else engine.startInversion(opts);
        mode = 'invert';
        invertSnapshots = new Map();
        const total = engine.jawSeries().length;
        // the chunk is scheduled with this job, not with whatever `invertJob` holds when it fires (a
        // message handled meanwhile may have dropped it: the chunk then does nothing)
        const job: Job = (invertJob = {
          run: msg.run,
          total,
          t0: performance.now(),
          cancelled: false,
          evals: 0,
          own: msg.resume ? msg.resume.length / nc() : 0,
          faceEveryMs: Number.isFinite(msg.faceEveryMs) ? Math.min(5000, Math.max(0, msg.faceEveryMs!)) : 150,
        });
        if (!msg.resume || msg.resume.length === 0) startPool(job, opts, msg.segments);
        setTimeout(() => invertChunk(job), 0);
        break;
      }
      case 'cancel':
        if (invertJob) invertJob.cancelled = true;
        break;
      case 'calibrate':
        dropJob();
        calibration.start(msg.options, msg.calibrateJson, msg.bytes);
        break;
      case 'cancelCalibration':
        calibration.cancel();
        break;
      case 'setProfile':
        dropJob();
        calibration.apply(msg.json);
        break;
      case 'clearCalibration':
        calibration.clear();
        break;
    }
  } catch (err) {
    fail(msg.type, err, 'id' in msg ? msg.id : undefined);
  }
};
