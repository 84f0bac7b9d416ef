// Values the page derives from its model, computed where they are read and never stored: the
// correspondences as the worker takes them, the markers drawn over the face, the talker's face and the
// head's motion there are to play, the file name stem of exports. Here rather than in a panel so that
// panels and persistence read them without importing each other.
import type { MarkerView } from '../viewer/viewer';
import type { Face, Pair } from '../worker/protocol';
import type { App } from './app';

/** The tracked and held-out markers with their nodes (markers without a node, or in another role, out). */
export function pairs(app: App): { tracked: Pair[]; heldOut: Pair[] } {
  const { roles, nodes } = app.markers.get();
  const t: Pair[] = [];
  const h: Pair[] = [];
  roles.forEach((r, k) => {
    if (nodes[k] < 0) return;
    if (r === 'tracked') t.push([k, nodes[k]]);
    else if (r === 'held-out') h.push([k, nodes[k]]);
  });
  return { tracked: t, heldOut: h };
}

/** The recording's bytes, read from its file (an error that says so when the file cannot be read
 * any more, e.g. changed or removed on the disk since it was picked). */
export async function recordingBytes(rec: { name: string; bytes: Blob }): Promise<ArrayBuffer> {
  try {
    return await rec.bytes.arrayBuffer();
  } catch (e) {
    throw new Error(
      `${rec.name} cannot be read again (${e instanceof Error ? e.message : String(e)}): was it changed or removed? Load it again`,
    );
  }
}

/** The controls of the model the worker runs (the length of one frame's commands). */
export function controls(app: App): number {
  return app.engine.get()?.info.controls ?? 7;
}

/** The file name stem of exports: the recording's (or the stimulus's source's) name, made safe. */
export function baseName(app: App) {
  const rec = app.steps.get('recording');
  const stimulus = app.steps.get('stimulus');
  return (rec?.name ?? (stimulus?.manipulation.source || 'facedyn-demo'))
    .replace(/\.[^.]*$/, '')
    .replace(/[^A-Za-z0-9_-]/g, '_');
}

/** The talker's face the playback can run on: the preparation's adapted face (none when it did not
 * adapt), else the one the engine was built with from a link. */
export function talkerFace(app: App): Face | null {
  const p = app.steps.get('preparation');
  if (p && !p.demo) return ((p.report as { adapt?: { config?: Face } } | null)?.adapt?.config ?? null) as Face | null;
  return app.engine.get()?.face ?? null;
}

/** The head's motion there is to re-apply: the stimulus's (a link's), else the preparation's; null
 * when there is none. */
export function headAvailable(app: App): Float64Array | null {
  const s = app.steps.get('stimulus')?.head ?? app.steps.get('preparation')?.headPose;
  return s && s.length > 0 ? s : null;
}

/** The head's motion shown: what there is, when chosen; else null. */
export function headSeries(app: App): Float64Array | null {
  return app.head.get().on ? headAvailable(app) : null;
}

/** The markers of `frame` for the viewer, with their nodes, roles and the selection. */
export function markerViews(app: App, frame: number): MarkerView[] {
  const prep = app.steps.get('preparation');
  if (!prep || frame < 0 || frame >= prep.frames) return [];
  const { roles, nodes } = app.markers.get();
  const selected = app.selected.get();
  const m = prep.markers;
  return prep.names.map((_, k) => {
    const i = (frame * m + k) * 3;
    const p: [number, number, number] = [prep.targets[i], prep.targets[i + 1], prep.targets[i + 2]];
    return {
      p: p.every(Number.isFinite) ? p : null,
      node: nodes[k] ?? -1,
      role: roles[k] ?? 'unused',
      selected: k === selected,
    };
  });
}
