// What several panels do to the model the same way, written once: leave the inversion, clear what a new
// recording replaces, put saved correspondences back. Each sets signals (the panels redraw from their
// subscriptions) and tells the worker what it must know.
import type { Msg, Pair } from '../worker/protocol';
import type { App, Role } from './app';

type Send = (m: Msg) => void;

/** Leaves the inversion running or shown (its later events are dropped): a step before it changed. */
export function dropInversion(app: App, send: Send) {
  if (app.run.get().inverting) send({ type: 'cancel' });
  app.run.set({ id: 0, inverting: false, resumedFrom: 0 });
  app.steps.set('inversion', null);
}

/** A new recording: nothing prepared, inverted or played of the one before (or of the demo) stays. */
export function clearAfterRecording(app: App, send: Send) {
  app.steps.set('preparation', null);
  app.markers.set({ roles: [], nodes: [] });
  app.selected.set(-1);
  dropInversion(app, send);
  app.steps.set('stimulus', null);
  app.mode.set('explore');
  send({ type: 'explore' });
}

/** Applies saved correspondences (a restored session) to the prepared markers. */
export function applyCorrespondences(app: App, send: Send, c: { tracked: Pair[]; heldOut: Pair[] }) {
  if (!app.steps.get('preparation')) return;
  const { nodes } = app.markers.get();
  const roles = app.markers.get().roles.map((r): Role => (r === 'head' ? 'head' : 'unused'));
  for (const [k, n] of c.tracked) if (k < roles.length) [roles[k], nodes[k]] = ['tracked', n];
  for (const [k, n] of c.heldOut) if (k < roles.length) [roles[k], nodes[k]] = ['held-out', n];
  send({ type: 'setCorrespondences', ...c });
  app.markers.set({ roles, nodes });
}

/** Sets the inversion's two weights (m²): the demo's 0, a recording's core defaults, a restored
 * session's own (the form shows them). */
export function setWeights(app: App, w_size: number, w_change: number) {
  app.invertOptions.set({ ...app.invertOptions.get(), w_size, w_change });
}
