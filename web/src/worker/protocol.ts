// Messages between the main thread and the core worker. Only the worker touches the wasm module.
//
// Array layouts (the same as core-rs/src/wasm.rs):
// - positions: Float32Array, 3 floats (x y z, metres, face frame: Y up, +Z toward the viewer) per
//   epidermal vertex, in vertex-id order;
// - muscleLines: Float32Array, 6 floats (start xyz, end xyz) per muscle segment;
// - activations: Float64Array, the 7 filtered activities M in control order.

export const PROTOCOL_VERSION = 1;

/** The model description sent once after the worker has built the engine. */
export interface ModelInfo {
  nodes: number;
  nodes_per_layer: number;
  mobile_nodes: number;
  springs: number;
  prisms: number;
  triangles: number;
  muscles: number;
  controls: number;
  control_names: string[];
  muscle_list: { name: string; control: number; kind: string; rest_length_mm: number; f_max_n: number }[];
  dt_s: number;
  substeps_per_frame: number;
  frame_rate_hz: number;
  jaw_range_deg: [number, number];
  version: string;
}

export type Request =
  | { v: typeof PROTOCOL_VERSION; type: 'init'; configJson: string }
  | { v: typeof PROTOCOL_VERSION; type: 'setCommands'; commands: number[]; jawDeg: number }
  | { v: typeof PROTOCOL_VERSION; type: 'reset' }
  | { v: typeof PROTOCOL_VERSION; type: 'run'; running: boolean }
  | { v: typeof PROTOCOL_VERSION; type: 'returnBuffer'; positions: Float32Array; muscleLines: Float32Array };

export type Event =
  | { type: 'ready'; info: ModelInfo; triangles: Uint32Array; segmentOwners: Uint32Array }
  | {
      type: 'frame';
      frame: number;
      positions: Float32Array;
      muscleLines: Float32Array;
      activations: Float64Array;
      jawDeg: number;
      msPerFrame: number;
    }
  | { type: 'error'; where: string; message: string };

/** Validates the 7 commands and the jaw angle before they reach the worker. */
export function checkCommands(commands: number[], jawDeg: number, jawRange: [number, number]): string | null {
  if (commands.length !== 7) return `expected 7 commands, got ${commands.length}`;
  for (let k = 0; k < 7; k++) {
    if (!Number.isFinite(commands[k])) return `command ${k} is not a finite number`;
  }
  if (!Number.isFinite(jawDeg)) return 'the jaw angle is not a finite number';
  if (jawDeg < jawRange[0] || jawDeg > jawRange[1]) return `jaw angle ${jawDeg}° is outside [${jawRange[0]}, ${jawRange[1]}]°`;
  return null;
}

/** True when every value of a positions buffer is finite (nothing non-finite may reach the screen). */
export function allFinite(a: ArrayLike<number>): boolean {
  for (let i = 0; i < a.length; i++) if (!Number.isFinite(a[i])) return false;
  return true;
}
