// Messages between the main thread and the core worker. Only the worker touches the wasm module.
//
// Array layouts (the same as core-rs/src/wasm/mod.rs):
// - positions: Float32Array, 3 floats (x y z, metres, face frame: Y up, +Z toward the viewer) per
//   epidermal vertex, in vertex-id order;
// - muscleLines: Float32Array, 6 floats (start xyz, end xyz) per muscle segment;
// - activations: Float64Array, the filtered activities M in control order (info.controls of them);
// - targets: Float32Array frames × markers × 3 (metres, model frame, NaN = missing);
// - commands: Float64Array frames × info.controls (7 on the paper's muscles); jaw: Float64Array frames (rad);
// - jawShift: Float64Array frames × 2 (the 3-DOF jaw's protrusion then lateral shift, metres), or empty
//   when the jaw only turns (the paper's hinge);
// - eyes: Float64Array, 7 per eyeball (centre xyz, radius, gaze xyz; metres), none on the paper's face.

export const PROTOCOL_VERSION = 3;

/** The model description sent once after the worker has built the engine (the Engine's `infoJson`;
 * tests/wasm/types.test.ts checks these fields and their types against it). */
export interface ModelInfo {
  nodes: number;
  nodes_per_layer: number;
  mobile_nodes: number;
  springs: number;
  /** springs per tissue layer (epidermis, dermal_fatty, fascia, muscle_layer) */
  springs_by_layer: Record<string, number>;
  prisms: number;
  triangles: number;
  muscles: number;
  controls: number;
  control_names: string[];
  /** `face` (the whole face) or `paper` (the paper's 16 muscles); null for a hand-made config */
  muscle_set: MuscleSet | null;
  muscle_list: { name: string; control: number; kind: string; rest_length_mm: number; f_max_n: number }[];
  dt_s: number;
  substeps_per_frame: number;
  frame_rate_hz: number;
  /** non-zeros of the implicit matrix's sparse factor */
  factor_nnz: number;
  jaw_range_deg: [number, number];
  version: string;
}

/** The muscle sets the core builds (`MuscleSet` in core-rs/src/config/muscles.rs). */
export const MUSCLE_SETS = ['face', 'paper', 'face-bilateral'] as const;
export type MuscleSet = (typeof MUSCLE_SETS)[number];
/** Each set's control count (the core's `MuscleSet::controls`; tests/wasm/regions.test.ts checks them
 * against the engine): a link says its set, and its series count follows. */
export const CONTROLS_OF: Record<MuscleSet, number> = { face: 20, paper: 7, 'face-bilateral': 40 };

/** A talker's face: the default face warped by a thin-plate spline that takes each landmark's
 * epidermal node to its place on the talker at rest (model frame, m) — the core's `AdaptConfig`, what
 * a stimulus link made on a talker's face carries. */
export interface Face {
  landmarks: [number, [number, number, number]][];
  smoothing_m: number;
}
/** A face's identity for comparing what an engine was built on ('' = the default face). */
export function faceKey(face: Face | null | undefined): string {
  return face ? JSON.stringify(face) : '';
}

/** A stimulus: what a link holds (the core's `link::Stimulus`: core-rs/src/link/mod.rs documents the
 * format). The core writes and reads links (`encodeLink` / `decodeLink`); the page asks its worker. */
export interface Stimulus {
  model: { id: string; version: string };
  rateHz: number;
  /** The muscle set the commands drive; a link without one is the paper's. */
  muscles: MuscleSet;
  /** The talker's face the stimulus plays on; absent: the default face. */
  face?: Face;
  /** The talker's profile it plays with (strength gains, a corrective: a calibration's); absent: the
   * default face's physics. */
  profile?: CalibrationResult['profile'];
  /** frames × the set's controls (CONTROLS_OF) */
  commands: Float64Array;
  /** frames, rad */
  jaw: Float64Array;
  /** The 3-DOF jaw's translation: 2 per frame (protrusion, lateral shift; m); absent: the jaw only turns. */
  jawShift?: Float64Array;
  /** The recording's own head motion re-applied: 7 per frame (unit quaternion x y z w, translation m,
   * model frame); absent: the face stays still. */
  head?: Float64Array;
  commandScale: number;
  /** The view; `background` (`#rrggbb`), `dotPx` (1 … 20 px) and `dots` (a region) are optional. */
  view: { mode: 'face' | 'points'; background?: string; dotPx?: number; dots?: Region };
  /** what was done to the recording before and after inversion (free-form, shown to the user) */
  manipulation: {
    amplitude: number;
    timeScale: number;
    frameRange: [number, number] | null;
    lowpassHz: number | null;
    source: string;
  };
}
/** The request that makes the worker play a stimulus (answered by 'stimulus' once it holds it). */
export function loadStimulusMsg(s: Pick<Stimulus, 'commands' | 'jaw' | 'jawShift' | 'commandScale'>): Msg {
  return { type: 'loadStimulus', commands: s.commands, jaw: s.jaw, jawShift: s.jawShift, commandScale: s.commandScale };
}
/** A link that cannot be made or read: the message (the core's) says what is wrong. */
export class LinkError extends Error {}

/** The inversion options the page sets: a subset of the core's `InversionOptions` (the rest take the
 * core's defaults; tests/wasm/types.test.ts checks the names and the unions against the core). */
export interface InvertOptions {
  solver: 'gauss-newton' | 'powell';
  constraint: 'bounds' | 'positive' | 'none';
  w_size: number;
  w_change: number;
}

export type Pair = [number, number];

/** Why the solver stopped on a frame (the core's `Termination`). */
export type Termination =
  | 'converged'
  | 'target-reached'
  | 'small-step'
  | 'max-evaluations'
  | 'max-iterations'
  | 'damping-limit'
  | 'jacobian-failed'
  | 'replayed';

/** One solved frame, as the core's `invertNextFrame` reports it (frames are 0-based). */
export interface FrameReport {
  frame: number;
  /** the solver's RMS, in the targets' space (the model's mm on the default face) */
  rms_mm: number;
  /** the frame's RMS in the talker's mm (with a profile's corrective): what the results give it */
  rms_talker_mm?: number;
  /** the first frame a rewind solved again before this one: snapshots from it on are out of date */
  rewound_from?: number;
  evals: number;
  iters: number;
  termination: Termination;
  commands: number[];
}

type V = { v: typeof PROTOCOL_VERSION };
export type Request = V &
  /** `face`: a talker's face to build beside the default one (a stimulus link's); none = the default face */
  /** `link`: a stimulus link's hash: the engine is built on the muscle set and face it needs (when it is a
   * readable link; otherwise on `muscles` and `face`) */
  (
    | { type: 'init'; muscles: MuscleSet; face?: Face | null; link?: string }
    /** a stimulus's link, and the stimulus quantised as the link holds it; answered by 'link' */
    | { type: 'encodeLink'; id: number; stimulus: Stimulus }
    /** a link's stimulus, for this engine's model version and rate; answered by 'link' */
    | { type: 'decodeLink'; id: number; hash: string }
    /** rebuilds the engine on another muscle set or face (everything of the old one is dropped); answered by 'ready' */
    | { type: 'setMuscles'; muscles: MuscleSet; face?: Face | null }
    | { type: 'setCommands'; commands: number[]; jawDeg: number }
    | { type: 'reset' }
    | { type: 'run'; running: boolean }
    | { type: 'explore' }
    | { type: 'returnBuffer'; positions: Float32Array; muscleLines: Float32Array }
    | { type: 'importFile'; bytes: ArrayBuffer; name: string; format: string; rateHz: number }
    /** `testSplit`: the share of the last frames kept out of every fit (0 or absent: none) */
    | { type: 'prepare'; optionsJson: string; testSplit?: number }
    | { type: 'loadDemo' }
    | { type: 'setCorrespondences'; tracked: Pair[]; heldOut: Pair[] }
    /** `run` names the run: its progress and end carry it, so that the page can drop a run it left */
    | {
        type: 'invert';
        options: InvertOptions;
        resume?: Float64Array;
        run: number;
        /** segments at most (default: one per core, ≤ MAX_SEGMENTS; 1: sequential) */ segments?: number;
        /** the solved face is shown at most this often (ms; default 150): a software rasteriser's draw
         * takes the inversion's cores */
        faceEveryMs?: number;
      }
    | { type: 'cancel' }
    /** fits the talker's profile to the prepared recording's training part in a worker of its own (see
     * CalibrateRequest); answered by 'calibrationProgress' events and 'calibrated' */
    /** `bytes`: the recording's file as imported (the worker keeps no copy of it) */
    | { type: 'calibrate'; options: InvertOptions; calibrateJson: string; bytes: ArrayBuffer }
    | { type: 'cancelCalibration' }
    /** back to the default face's physics */
    | { type: 'clearCalibration' }
    /** applies a profile fitted before (a restored session's `CalibrationResult.profile`) */
    | { type: 'setProfile'; json: string }
    | { type: 'play'; playing: boolean; speed: number }
    | { type: 'seek'; frame: number }
    | { type: 'loadStimulus'; commands: Float64Array; jaw: Float64Array; jawShift?: Float64Array; commandScale: number }
    | { type: 'setCommandScale'; scale: number }
    | { type: 'showGenericFace'; on: boolean }
    /** draws a talker's profile's corrective with the physics (the default) or the physics alone */
    | { type: 'showCorrection'; on: boolean }
    | { type: 'frameAt'; frame: number; id: number }
    | { type: 'nodeTrajectories'; nodes: number[]; id: number }
    /** the replayed `nodes` as a motion file (C3D or TRC, mm, the model's frame), under `names` */
    | { type: 'motionFile'; format: 'c3d' | 'trc'; nodes: number[]; names: string[]; id: number }
  );

/** A parallel inversion of a long recording (issue #14): the core worker solves the first segment and
 * hands each later one to a segment worker (`segment.worker.ts`), which builds the same model from its
 * config (`Engine.segmentSourceJson`: the talker's face when adapted), loads only its segment's targets
 * (f64, as the core worker has them) and jaw angles, and solves it. `segment` is
 * [warm_from, start, end] in the recording's frames; `targets` and `jaw` begin at warm_from. */
export type SegmentRequest =
  | {
      type: 'solve';
      configJson: string;
      namesJson: string;
      correspondencesJson: string;
      rateHz: number;
      optionsJson: string;
      segment: [number, number, number];
      targets: Float64Array;
      jaw: Float64Array;
      jawShift: Float64Array;
    }
  | { type: 'cancel' };
export type SegmentEvent =
  | { type: 'progress'; solved: number }
  /** the part as `Engine.finishSegment` gives it: JSON, commands and trail; and the segment's own
   * states every SNAP_EVERY frames (playback seeks from them until the exact replay replaces them) */
  | {
      type: 'part';
      json: string;
      commands: Float64Array;
      trail: Float64Array;
      snapshots: { frame: number; state: Uint8Array }[];
    }
  | { type: 'error'; message: string };

/** A calibration (the page's "Calibrate to this talker"): the core worker hands a worker of its own
 * what it needs to prepare the same recording the same way (the model config before any profile, the
 * file's bytes, the preparation's options and split, the correspondences set since), and the worker
 * fits the profile (`Engine.calibrate`, the CLI's `invert --calibrate`); the core worker applies it.
 * Cancel ends the worker: the user's engine is never blocked. */
export interface CalibrateRequest {
  configJson: string;
  bytes: ArrayBuffer;
  format: string;
  rateHz: number;
  prepareJson: string;
  testSplit: number;
  /** null: the preparation's own */ correspondencesJson: string | null;
  optionsJson: string;
  calibrateJson: string;
}
export type CalibrateEvent =
  | { type: 'progress'; stage: string; fraction: number }
  | { type: 'done'; json: string }
  | { type: 'error'; message: string };
/** `Engine.calibrate`'s result (the core's `Calibration`). */
export interface CalibrationResult {
  profile: {
    gains: [string, number][];
    /** the tissue's stiffness scales (muscle layer, volume modulus); absent: the default face's */
    tissue?: { muscle_layer: number; volume: number };
    corrective?: unknown;
  };
  rounds: { stage: string; train_rms_mm: number | null; kept: boolean }[];
  frames: number;
}

/** Playback keeps the state after every SNAP_EVERY-th frame (frame k with k + 1 a multiple of it). */
export const SNAP_EVERY = 120;
/** Recordings shorter than this are inverted by the core worker alone (a segment's warm-up of 60
 * frames would cost more than the parallel part gains). */
export const PARALLEL_MIN_FRAMES = 1200;
/** Warm-up frames before each segment's first kept frame (the core's DEFAULT_OVERLAP). */
export const SEGMENT_OVERLAP = 60;
/** Segments of a parallel run: one per core, at most this many (each segment worker holds a copy of
 * the recording and its targets: ~70 MB for 10 minutes). */
export const MAX_SEGMENTS = 4;

/** A marker's role in the inversion. */
export type Role = 'tracked' | 'held-out' | 'head' | 'unused';

/** `Engine.prepare()`'s report (as far as the page reads it). */
export interface PrepReport {
  steps: string[];
  warnings: string[];
  frames: number;
  rate_hz: number;
  head_residual: { min: number; median: number; p95: number; max: number };
  head_residual_mm_per_frame: (number | null)[];
  jaw_deg: { min: number; median: number; p95: number; max: number };
  /** the jaw's degrees of freedom: 3 (rotation, protrusion, lateral shift from ≥ 3 jaw markers) or 1 */
  jaw_dof?: number;
  jaw_protrusion_mm?: { min: number; median: number; p95: number; max: number };
  jaw_lateral_mm?: { min: number; median: number; p95: number; max: number };
  jaw_residual_mm?: { min: number; median: number; p95: number; max: number };
  gaps: { marker: string; first: number; length: number; filled: boolean }[];
  registration: { method: string; scale: number[]; rms_mm: number };
  correspondences: { marker: number; name: string; node: number; distance_mm: number; role: Role }[];
  /** What the core chose (`data`: found in the recording; `options`: given; `none`). */
  setup: {
    head: string[];
    head_from: string;
    head_rigidity_mm: number | null;
    /** Found in the data: `rigid body` (a headband, glasses) or `least residual motion` (skin). */
    head_rule: string | null;
    rest_frame: number;
    rest_from: string;
    jaw: string[];
    jaw_from: string;
    landmarks: [string, number][];
    landmarks_from: string;
  };
}

/** One marker's fit in an inversion report. */
export interface Fit {
  marker: string;
  node: number;
  rho: number | null;
  rms_mm: number | null;
}
/** Table III's summary of the per-frame RMS (mm) and the take's movement. */
export interface RmsSummary {
  min: number;
  q1: number;
  median: number;
  q3: number;
  max: number;
  movement: number;
}
/** A part of a split take (the core's `evaluation::Part`): its fit beside the data-only floors. */
export interface EvaluationPart {
  frames: [number, number];
  table3: RmsSummary | null;
  rms_over_movement: number | null;
  mean_rho_tracked: number | null;
  mean_rho_held_out: number | null;
  held_out_rms_mm: number | null;
  pca_k: number;
  pca_floor_mm: number | null;
  over_pca_floor: number | null;
  pca7_mm: number | null;
  commands_at_bound: number | null;
}
/** `Engine.inversionReportJson()`, the core's `Report` (docs/report.md), as far as the page reads it. */
export interface InversionReport {
  frames: number;
  stopped: string | null;
  recoveries: { frame: number; seed: string; cause: string }[];
  evaluation: {
    /** `talker mm`: every figure in the recording's millimetres after head correction */
    units: string;
    table3: RmsSummary | null;
    table3_model_mm: RmsSummary | null;
    tracked: Fit[];
    held_out: Fit[];
    mean_rho_tracked: number | null;
    mean_rho_held_out: number | null;
    /** with a test split (`testSplit`): the part the fit saw and the part it did not */
    train: EvaluationPart | null;
    test: EvaluationPart | null;
  };
  table1: [string, number | null][] | null;
  /** The jaw the commands play with over the frames inverted ([min, max]; `solved`: by the inversion). */
  jaw?: {
    solved: boolean;
    deg: [number, number] | null;
    protrusion_mm: [number, number] | null;
    lateral_mm: [number, number] | null;
  };
}

/** The head pose of frame `k` of a series of 7 per frame, or null past its end. */
export function poseAt(series: Float64Array | null | undefined, k: number): Float64Array | null {
  return series && series.length >= 7 * (k + 1) && k >= 0 ? series.subarray(7 * k, 7 * k + 7) : null;
}

/** Point-light regions (the dots shown in the point-light view). */
export const REGIONS = ['lips', 'jaw', 'cheeks', 'brows'] as const;
export type Region = (typeof REGIONS)[number];

/** A request without the protocol version, which the sender adds. */
type DistributiveOmit<T, K extends PropertyKey> = T extends unknown ? Omit<T, K> : never;
export type Msg = DistributiveOmit<Request, 'v'>;

export type Event =
  /** the worker has the page's `init` (or `setMuscles`) and builds the engine: the page may now do its own
   * start-up work without holding the message back (a busy page delays a starting worker's first messages) */
  | { type: 'building' }
  | {
      type: 'ready';
      info: ModelInfo;
      triangles: Uint32Array;
      segmentOwners: Uint32Array;
      /** each epidermal node's mirror partner */ mirror: Uint32Array;
      /** point-light regions' nodes */ regions: Record<Region, Uint32Array>;
      /** 7 per eyeball (see above) */ eyes: Float64Array;
      /** the jaw hinge: a point, the unit axis, then the unit protrusion direction (m) */ jawHinge: Float64Array;
      /** the epidermis at rest (as `positions`) */ rest: Float32Array;
      /** `faceKey` of the talker's face it was built with ('' none) */ faceKey: string;
      /** the core's inversion defaults for a recording (the demo uses 0 for both) */ recordingDefaults: {
        w_size: number;
        w_change: number;
      };
    }
  | {
      type: 'frame';
      mode: 'explore' | 'invert' | 'playback';
      /** playback / inversion: the data frame shown (0-based); explore: frames since rest */
      frame: number;
      positions: Float32Array;
      muscleLines: Float32Array;
      activations: Float64Array;
      jawDeg: number;
      /** the jaw's protrusion and lateral shift (mm) */
      jawShiftMm: [number, number];
      msPerFrame: number;
    }
  | { type: 'imported'; summaryJson: string; name: string }
  /** `headPose`: the head's own motion, 7 per frame (unit quaternion x y z w, translation m, model
   * frame), empty without head-motion correction */
  | {
      type: 'prepared';
      reportJson: string;
      targets: Float32Array;
      markers: number;
      frames: number;
      jaw: Float64Array;
      jawShift: Float64Array;
      headPose: Float64Array;
    }
  | { type: 'demo'; json: string; targets: Float32Array; markers: number; frames: number }
  /** `done`: frames solved from frame 0 on (their commands from `from` on in `newCommands`); `solved`:
   * every frame solved so far, by this worker and the segment workers of a parallel run */
  | {
      type: 'progress';
      run: number;
      done: number;
      solved: number;
      workers: number;
      total: number;
      rms: number;
      evals: number;
      elapsedMs: number;
      from: number;
      newCommands: Float64Array;
      rmsSeries: number[];
    }
  | {
      type: 'inverted';
      run: number;
      reportJson: string;
      commands: Float64Array;
      jaw: Float64Array;
      jawShift: Float64Array;
      stopped: string | null;
      elapsedMs: number;
    }
  | { type: 'stimulus'; frames: number }
  | { type: 'calibrationProgress'; stage: string; fraction: number; elapsedMs: number }
  /** `resultJson`: a `CalibrationResult`, now applied (the inversion is dropped: invert again); null
   * when it ended otherwise (`ended`: cancelled, failed — the error said why — or cleared: the
   * default face's physics) */
  | {
      type: 'calibrated';
      resultJson: string | null;
      ended: 'done' | 'cancelled' | 'failed' | 'cleared';
      elapsedMs: number;
    }
  | { type: 'positionsAt'; id: number; frame: number; positions: Float64Array }
  /** the answer to encodeLink / decodeLink: the hash (`s=1.…`) and the stimulus, or the core's message */
  | { type: 'link'; id: number; hash: string; stimulus: Stimulus | null; error: string | null }
  | { type: 'nodeTrajectories'; id: number; data: Float64Array; frames: number }
  | { type: 'motionFile'; id: number; bytes: Uint8Array<ArrayBuffer>; frames: number }
  /** `id`: the request it answers, when it failed one that expects a reply */
  | { type: 'error'; where: string; message: string; id?: number };

/** Validates the commands (one per control: `controls` of them) and the jaw angle before they reach the worker. */
export function checkCommands(
  commands: number[],
  jawDeg: number,
  jawRange: [number, number],
  controls: number,
): string | null {
  if (commands.length !== controls) return `expected ${controls} commands, got ${commands.length}`;
  for (let k = 0; k < controls; k++) {
    if (!Number.isFinite(commands[k])) return `command ${k} is not a finite number`;
  }
  if (!Number.isFinite(jawDeg)) return 'the jaw angle is not a finite number';
  if (jawDeg < jawRange[0] || jawDeg > jawRange[1])
    return `jaw angle ${jawDeg}° is outside [${jawRange[0]}, ${jawRange[1]}]°`;
  return null;
}

/** Checks inversion options from the form. */
export function checkInvertOptions(o: InvertOptions): string | null {
  if (!['gauss-newton', 'powell'].includes(o.solver)) return `unknown solver ${o.solver}`;
  if (!['bounds', 'positive', 'none'].includes(o.constraint)) return `unknown constraint ${o.constraint}`;
  // the weights' bounds are the core's (`InversionOptions::validate`): its message is shown
  for (const k of ['w_size', 'w_change'] as const) {
    if (!Number.isFinite(o[k])) return `${k} is not a number`;
  }
  return null;
}

/** True when every value of a positions buffer is finite (nothing non-finite may reach the screen). */
export function allFinite(a: ArrayLike<number>): boolean {
  for (let i = 0; i < a.length; i++) if (!Number.isFinite(a[i])) return false;
  return true;
}
