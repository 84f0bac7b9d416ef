// The page's model, in the three.js editor's shape: one `App` that holds everything the page knows as
// typed signals — the pipeline of results (recording → preparation → correspondences → calibration →
// inversion → stimulus: setting one clears the later ones, `state/store.ts`), the engine the worker
// built, the correspondence table being edited, the options, the run, the playback — and the commands a
// panel offers the others. Panels (`ui/`, each `createXPanel(app)`) read and write the model and
// subscribe to it; they never import each other. main.ts creates the app, the viewer, the worker client
// and the panels and wires them. Values derived from the model are computed where they are read
// (`app/derived.ts`), never stored.
import { createPipeline, signal, type Pipeline, type Signal } from '../state/store';
import type {
  CalibrationResult,
  Face,
  InvertOptions,
  ModelInfo,
  MuscleSet,
  Pair,
  Region,
  Role,
} from '../worker/protocol';
import type { Stimulus } from './link';
import type { SetRow } from './stimulus-set';

export type { Role };

/** The imported recording (its bytes kept for persistence and a calibration). */
export interface Recording {
  name: string;
  /** the file as picked (or saved): read again when needed, not held in the page's memory (38.5 MB
   * for a 10-minute TRC) */
  bytes: Blob;
  format: string;
  summary: Record<string, unknown>;
}

/** The prepared targets (model frame, m, frames × markers × 3) or the demo's. */
export interface Prepared {
  names: string[];
  targets: Float32Array;
  markers: number;
  frames: number;
  jaw: Float64Array;
  /** The 3-DOF jaw's translation, 2 per frame (m); empty when the jaw only turns. */
  jawShift?: Float64Array;
  report: Record<string, unknown> | null;
  demo: boolean;
  /** The head's own motion, 7 per frame (see `Event` 'prepared'); empty without head correction. */
  headPose?: Float64Array;
  synthetic?: number[][];
}

/** An inversion, running or done (a stimulus link's commands are one, done, without a report). */
export interface Result {
  commands: number[];
  rms: number[];
  report: Record<string, unknown> | null;
  jaw: Float64Array | null;
  /** The 3-DOF jaw's translation, 2 per frame (m); absent or empty when the jaw only turns. */
  jawShift?: Float64Array | null;
  done: boolean;
  options: InvertOptions;
  elapsedMs: number;
}

/** The pipeline's value types, one per step. */
export type Steps = {
  recording: Recording;
  preparation: Prepared;
  correspondences: { tracked: Pair[]; heldOut: Pair[] };
  /** the talker's profile fitted to the preparation's training part, applied in the worker */
  calibration: CalibrationResult;
  inversion: Result;
  stimulus: Stimulus;
};

/** What the engine the worker built tells the page (its 'ready' event; again on another muscle set). */
export interface EngineInfo {
  info: ModelInfo;
  /** each epidermal node's mirror partner */
  mirror: Uint32Array;
  /** the core's inversion weights for a recording (m²); the demo sets 0 for both */
  recordingDefaults: { w_size: number; w_change: number } | null;
  /** the talker's face the engine was built with (a stimulus link's); null: the default face */
  face: Face | null;
  /** the point-light regions' nodes */
  regions: Record<Region, Uint32Array>;
}

/** The correspondence table being edited: each marker's role and node (−1: none), in the preparation's
 * marker order. Changed in place and announced with `touch`. */
export interface Markers {
  roles: Role[];
  nodes: number[];
}

/** The inversion run the page follows (its worker events carry `id`; 0: none). A run the page left (a
 * new recording, preparation or correspondences) keeps reporting until the worker stops it: its events
 * are dropped. */
export interface Run {
  id: number;
  inverting: boolean;
  /** the frames a resumed run was given (its progress counts from them) */
  resumedFrom: number;
}

/** What the viewer shows: the muscle explorer, an inversion as it runs, or a playback. */
export type Mode = 'explore' | 'invert' | 'playback';

/** A choice that exists only when there is something to choose (the talker's face, the head's motion). */
export interface Choice {
  available: boolean;
  on: boolean;
}

/** The photo the face is textured from, and its 468 landmarks (x, y in 0…1). */
export interface Photo {
  canvas: HTMLCanvasElement;
  points: Float32Array;
}

/** A restored session's pieces, each taken by the step it belongs to once its recording is imported
 * and prepared again (null: nothing to restore). */
export interface Restoring {
  prepareOptions: Record<string, unknown> | null;
  correspondences: { tracked: Pair[]; heldOut: Pair[] } | null;
  calibration: CalibrationResult | null;
  /** the commands of an interrupted inversion, to resume after */
  resume: Float64Array | null;
}

/** A command one panel offers the others: its owner `handle`s it once (main.ts creates the panels before
 * anything is called), any panel `call`s it. */
export interface Command<A, R = void> {
  readonly name: string;
  handle(f: (a: A) => R): void;
  call(a: A): R;
}

export function command<A, R = void>(name: string): Command<A, R> {
  let handler: ((a: A) => R) | null = null;
  return {
    name,
    handle(f) {
      if (handler) throw new Error(`the command ${name} has a handler already`);
      handler = f;
    },
    call(a) {
      if (!handler) throw new Error(`the command ${name} has no handler (its panel is not created)`);
      return handler(a);
    },
  };
}

/** The commands, each with the panel that handles it. */
export interface Commands {
  /** 1 · Recording: imports a file's bytes on a muscle set (the chosen one when absent) */
  importBytes: Command<{ name: string; bytes: Blob; format: string; muscles?: MuscleSet }>;
  /** 2 · Prepare: prepares with these options (null: the form's) */
  prepare: Command<Record<string, unknown> | null>;
  /** 4 · Invert: starts an inversion (or resumes one after the frames given) */
  invert: Command<Float64Array | null>;
  /** 4 · Calibrate: a restored session's calibration, applied to its recording prepared again */
  restoreCalibration: Command<CalibrationResult>;
  /** the explorer: the demo (Experiment 1, inverted in front of the user) */
  demo: Command<void>;
  /** the transport: pauses and shows a frame */
  seek: Command<number>;
  /** the transport: plays or pauses (at a speed; the transport's when absent) */
  play: Command<{ on: boolean; speed?: number }>;
  /** 6 · Stimulus: opens a stimulus link (`rebuild`: a bundle's); false when it cannot be read */
  openLink: Command<{ hash: string; rebuild: boolean }, Promise<boolean>>;
  /** 6 · Stimulus: the stimulus the page plays (the link's, else the inversion's), null before one */
  stimulus: Command<void, Stimulus | null>;
  /** 6 · Stimulus: the set its levels make of the current stimulus, or a message */
  setRows: Command<void, Promise<SetRow[] | string>>;
}

export interface App {
  /** the results, in their order: setting a step clears the later ones */
  readonly steps: Pipeline<Steps>;
  readonly engine: Signal<EngineInfo | null>;
  readonly markers: Signal<Markers>;
  /** the marker whose node the next click on the face sets (−1: none) */
  readonly selected: Signal<number>;
  /** the options of the last preparation asked for (the form's, or a restored session's) */
  readonly prepareOptions: Signal<Record<string, unknown>>;
  /** the inversion form's options (its fields write them; a recording's defaults and a restored
   * session's are set here and shown by the form) */
  readonly invertOptions: Signal<InvertOptions>;
  readonly run: Signal<Run>;
  readonly mode: Signal<Mode>;
  /** the frame shown in an inversion or a playback (−1: none) */
  readonly frame: Signal<number>;
  readonly playing: Signal<boolean>;
  /** plays on the default face (`on`) rather than the talker's (`available`: there is one) */
  readonly defaultFace: Signal<Choice>;
  /** re-applies the head's own motion (`available`: the preparation kept it, or the link carries it) */
  readonly head: Signal<Choice>;
  readonly photo: Signal<Photo | null>;
  readonly restoring: Signal<Restoring>;
  readonly commands: Commands;
}

/** The inversion options before the form or the core says otherwise (the demo's: the paper's cost). */
export const DEFAULT_INVERT_OPTIONS: InvertOptions = {
  solver: 'gauss-newton',
  constraint: 'bounds',
  w_size: 0,
  w_change: 0,
};

export const NOTHING_TO_RESTORE: Restoring = {
  prepareOptions: null,
  correspondences: null,
  calibration: null,
  resume: null,
};

export function createApp(): App {
  return {
    steps: createPipeline<Steps>(),
    engine: signal<EngineInfo | null>('engine', null),
    markers: signal<Markers>('markers', { roles: [], nodes: [] }),
    selected: signal('selected', -1),
    prepareOptions: signal<Record<string, unknown>>('prepareOptions', {}),
    invertOptions: signal('invertOptions', DEFAULT_INVERT_OPTIONS),
    run: signal<Run>('run', { id: 0, inverting: false, resumedFrom: 0 }),
    mode: signal<Mode>('mode', 'explore'),
    frame: signal('frame', -1),
    playing: signal('playing', true),
    defaultFace: signal<Choice>('defaultFace', { available: false, on: false }),
    head: signal<Choice>('head', { available: false, on: false }),
    photo: signal<Photo | null>('photo', null),
    restoring: signal<Restoring>('restoring', NOTHING_TO_RESTORE),
    commands: {
      importBytes: command('importBytes'),
      prepare: command('prepare'),
      invert: command('invert'),
      restoreCalibration: command('restoreCalibration'),
      demo: command('demo'),
      seek: command('seek'),
      play: command('play'),
      openLink: command('openLink'),
      stimulus: command('stimulus'),
      setRows: command('setRows'),
    },
  };
}

/** Takes one piece of a restored session (it is restored once). */
export function takeRestoring<K extends keyof Restoring>(app: App, key: K): Restoring[K] {
  const r = app.restoring.get();
  const v = r[key];
  if (v !== null) app.restoring.set({ ...r, [key]: null });
  return v;
}
