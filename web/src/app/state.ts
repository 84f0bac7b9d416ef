// The page's state, in one typed object that the panels share (none keeps its own copy): the results
// of the steps live in the pipeline (`state/store.ts`; setting one clears the later ones), the rest here.
import type { MusclePanel } from '../ui/muscle-panel';
import type { CalibrationResult, Face, InvertOptions, ModelInfo, Pair, Region, Role } from '../worker/protocol';
import type { Stimulus } from './link';
import { createPipeline } from '../state/store';

export type { Role };

/** The imported recording (its bytes kept for persistence). */
export interface Recording {
  name: string;
  bytes: ArrayBuffer;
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

/** An inversion, running or done. */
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

/** The pipeline of results (`state/store.ts`): setting a step clears the later ones. */
export const store = createPipeline<{
  recording: Recording;
  preparation: Prepared;
  correspondences: { tracked: Pair[]; heldOut: Pair[] };
  /** the talker's profile fitted to the preparation's training part, applied in the worker */
  calibration: CalibrationResult;
  inversion: Result;
  stimulus: Stimulus;
}>();

export const S = {
  /** The recording imported (set: the preparation and everything after it cleared). */
  get rec(): Recording | null {
    return store.get('recording');
  },
  set rec(v: Recording | null) {
    store.set('recording', v);
  },
  /** The prepared targets or the demo's (set: correspondences, inversion, stimulus cleared). */
  get prep(): Prepared | null {
    return store.get('preparation');
  },
  set prep(v: Prepared | null) {
    store.set('preparation', v);
  },
  /** The inversion running or done (set: the stimulus cleared). */
  get result(): Result | null {
    return store.get('inversion');
  },
  set result(v: Result | null) {
    store.set('inversion', v);
  },
  get stimulus(): Stimulus | null {
    return store.get('stimulus');
  },
  set stimulus(v: Stimulus | null) {
    store.set('stimulus', v);
  },
  info: null as ModelInfo | null,
  /** Each epidermal node's mirror partner (from the worker's ready event). */
  mirror: null as Uint32Array | null,
  /** The core's inversion defaults for a recording (its ready event); the demo sets 0 for both. */
  recordingDefaults: null as { w_size: number; w_change: number } | null,
  /** The talker's face the engine was built with (a stimulus link's), from its ready event. */
  engineFace: null as Face | null,
  /** The talker's face the playback can run on: the preparation's adapted face (none when it did not
   * adapt), else the one the engine was built with from a link. */
  talkerFace(): Face | null {
    const p = store.get('preparation');
    if (p && !p.demo) return ((p.report as { adapt?: { config?: Face } } | null)?.adapt?.config ?? null) as Face | null;
    return this.engineFace;
  },
  /** The point-light regions' nodes (from the worker's ready event). */
  regions: null as Record<Region, Uint32Array> | null,
  panel: null as MusclePanel | null,
  tourStart: null as number | null,
  frames: 0,
  pendingFile: null as { name: string; bytes: ArrayBuffer; format: string } | null,
  lastPrepareOptions: {} as Record<string, unknown>,
  restoringOptions: null as Record<string, unknown> | null,
  roles: [] as Role[],
  nodes: [] as number[],
  selected: -1,
  savedCorrespondences: null as { tracked: Pair[]; heldOut: Pair[] } | null,
  /** a restored session's calibration, applied once its recording is prepared again */
  savedCalibration: null as CalibrationResult | null,
  inverting: false,
  /** The inversion run the page follows (its worker events carry it); 0: none. A run the page left
   * (a new recording, preparation or correspondences) keeps reporting until the worker stops it:
   * its events are dropped. */
  run: 0,
  resumedFrom: 0,
  pendingResume: null as Float64Array | null,
  mode: 'explore' as 'explore' | 'invert' | 'playback',
  showFrame: -1,
  playing: true,
  /** throttles (performance.now() of the last save, plot and progress redraw) */
  lastSave: 0,
  lastPlot: 0,
  lastProgressUi: 0,
};
