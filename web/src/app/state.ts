// The page's state, in one typed object that the panels share (none keeps its own copy). A step's
// result is replaced when the step is redone; the panels clear what follows it.
import type { MusclePanel } from '../ui/muscle-panel';
import type { InvertOptions, ModelInfo, Pair, Region } from '../worker/protocol';
import type { Stimulus } from './link';

export type Role = 'tracked' | 'held-out' | 'head' | 'unused';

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
  report: Record<string, unknown> | null;
  demo: boolean;
  synthetic?: number[][];
}

/** An inversion, running or done. */
export interface Result {
  commands: number[];
  rms: number[];
  report: Record<string, unknown> | null;
  jaw: Float64Array | null;
  done: boolean;
  options: InvertOptions;
  elapsedMs: number;
}

export const S = {
  info: null as ModelInfo | null,
  /** Each epidermal node's mirror partner (from the worker's ready event). */
  mirror: null as Uint32Array | null,
  /** The point-light regions' nodes (from the worker's ready event). */
  regions: null as Record<Region, Uint32Array> | null,
  panel: null as MusclePanel | null,
  tourStart: null as number | null,
  frames: 0,
  rec: null as Recording | null,
  pendingFile: null as { name: string; bytes: ArrayBuffer; format: string } | null,
  prep: null as Prepared | null,
  lastPrepareOptions: {} as Record<string, unknown>,
  restoringOptions: null as Record<string, unknown> | null,
  roles: [] as Role[],
  nodes: [] as number[],
  selected: -1,
  savedCorrespondences: null as { tracked: Pair[]; heldOut: Pair[] } | null,
  result: null as Result | null,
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
  stimulus: null as Stimulus | null,
  /** throttles (performance.now() of the last save, plot and progress redraw) */
  lastSave: 0,
  lastPlot: 0,
  lastProgressUi: 0,
};
