// Values the page derives from its state, computed where they are read and never stored: the
// correspondences as the worker takes them, the file name stem of exports. Here rather than in a panel
// so that panels and persistence read them without importing each other.
import type { Pair } from '../worker/protocol';
import { S } from './state';

/** The tracked and held-out markers with their nodes (markers without a node, or in another role, out). */
export function pairs(): { tracked: Pair[]; heldOut: Pair[] } {
  const t: Pair[] = [];
  const h: Pair[] = [];
  S.roles.forEach((r, k) => {
    if (S.nodes[k] < 0) return;
    if (r === 'tracked') t.push([k, S.nodes[k]]);
    else if (r === 'held-out') h.push([k, S.nodes[k]]);
  });
  return { tracked: t, heldOut: h };
}

/** The file name stem of exports: the recording's (or the stimulus's source's) name, made safe. */
export function baseName() {
  return (S.rec?.name ?? (S.stimulus?.manipulation.source || 'facedyn-demo'))
    .replace(/\.[^.]*$/, '')
    .replace(/[^A-Za-z0-9_-]/g, '_');
}
