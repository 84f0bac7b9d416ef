// 3 · Correspondences: every marker with its node, role and distance; *pick* then click the face sets a
// marker's node; markers are drawn over the face with error lines to their nodes. The table is the
// model's `markers` and `selected`, redrawn whenever they change.
import type { App, Role } from '../app/app';
import { dropInversion } from '../app/actions';
import { markerViews, pairs } from '../app/derived';
import { el, fmt, table } from '../page/dom';
import { $, clearError, send, showError, status, viewer } from '../page/page';
import type { PrepReport } from '../worker/protocol';

/** The marker on the other side of the face from marker `k` at the rest frame: the one nearest to
 * its position mirrored about the model's midline (x → −x), within 12 mm; −1 when none. */
export function mirrorMarker(targets: Float32Array, markers: number, frame: number, k: number): number {
  const at = (j: number) => [
    targets[(frame * markers + j) * 3],
    targets[(frame * markers + j) * 3 + 1],
    targets[(frame * markers + j) * 3 + 2],
  ];
  const p = at(k);
  if (!p.every(Number.isFinite) || Math.abs(p[0]) < 0.004) return -1; // on the midline: its own mirror
  let best = -1;
  let bd = 0.012;
  for (let j = 0; j < markers; j++) {
    if (j === k) continue;
    const q = at(j);
    if (!q.every(Number.isFinite)) continue;
    const d = Math.hypot(q[0] + p[0], q[1] - p[1], q[2] - p[2]);
    if (d < bd) [best, bd] = [j, d];
  }
  return best;
}

/** Hides the rows whose marker name and role do not contain the filter's words (all of them). */
function applyFilter(app: App) {
  const words = ($('corr-filter') as HTMLInputElement).value.toLowerCase().split(/\s+/).filter(Boolean);
  const names = app.steps.get('preparation')?.names ?? [];
  const { roles } = app.markers.get();
  $('corr')
    .querySelectorAll('tbody tr')
    .forEach((tr, k) => {
      const text = `${names[k] ?? ''} ${roles[k] ?? ''}`.toLowerCase();
      (tr as HTMLElement).hidden = !words.every((w) => text.includes(w));
    });
}

/** The markers' roles or nodes were changed in place: the worker, the pipeline and the table hear it. */
function changed(app: App) {
  const p = pairs(app);
  app.markers.touch();
  if (p.tracked.length === 0) return showError('correspondences', 'at least one marker must be tracked');
  clearError();
  send({ type: 'setCorrespondences', ...p });
  dropInversion(app, send);
  app.steps.set('correspondences', p);
}

/** One marker's row: its name, role, node, distance, pick and clear. */
function row(app: App, name: string, k: number, report: PrepReport | null) {
  const { roles, nodes } = app.markers.get();
  const selected = app.selected.get();
  const sel = el(
    'select',
    { 'aria-label': `role of ${name}` },
    ...(['tracked', 'held-out', 'head', 'unused'] as Role[]).map((r) =>
      el('option', { value: r, selected: roles[k] === r }, r),
    ),
  );
  sel.addEventListener('change', () => {
    app.markers.get().roles[k] = sel.value as Role;
    changed(app);
  });
  const pick = el(
    'button',
    { type: 'button', class: k === selected ? 'small on' : 'small', title: 'then click the face' },
    k === selected ? 'click face…' : 'pick',
  );
  pick.addEventListener('click', () => app.selected.set(app.selected.get() === k ? -1 : k));
  const clear = el('button', { type: 'button', class: 'small', title: 'no node: not used' }, '×');
  clear.addEventListener('click', () => {
    const m = app.markers.get();
    m.nodes[k] = -1;
    m.roles[k] = m.roles[k] === 'head' ? 'head' : 'unused';
    changed(app);
  });
  const c = report?.correspondences?.[k];
  return [
    name,
    sel,
    nodes[k] >= 0 ? String(nodes[k]) : '–',
    c && nodes[k] === c.node ? fmt(c.distance_mm, 1) : '',
    pick,
    clear,
  ];
}

/** The table of markers, roles and nodes, and the markers over the face. */
function render(app: App) {
  const prep = app.steps.get('preparation');
  viewer.setMarkers(markerViews(app, Math.max(0, app.frame.get())));
  if (!prep) {
    $('corr').replaceChildren(el('p', { class: 'hint' }, 'The correspondences appear once the recording is prepared.'));
    return;
  }
  const report = prep.report as unknown as PrepReport | null;
  const t = table(
    ['marker', 'role', 'node', 'mm', '', ''],
    prep.names.map((name, k) => row(app, name, k, report)),
    'data corr',
  );
  t.querySelectorAll('tbody tr').forEach((tr, k) => tr.classList.toggle('sel', k === app.selected.get()));
  $('corr').replaceChildren(t);
  applyFilter(app);
}

/** After marker `k` was set to node `v`: offers its mirror marker the mirror node. */
function offerMirror(app: App, k: number, v: number) {
  const box = $('mirror-offer');
  box.hidden = true;
  const prep = app.steps.get('preparation');
  const mirror = app.engine.get()?.mirror;
  if (!prep || !mirror || v >= mirror.length) return;
  const setup = (prep.report as { setup?: { rest_frame?: number } } | null)?.setup;
  const fileRate = (app.steps.get('recording')?.summary.rate_hz as number | undefined) ?? 0;
  const outRate = (prep.report as { rate_hz?: number } | null)?.rate_hz ?? 0;
  const rf =
    setup?.rest_frame !== undefined && fileRate > 0 && outRate > 0
      ? Math.min(prep.frames - 1, Math.round((setup.rest_frame * outRate) / fileRate))
      : 0;
  const j = mirrorMarker(prep.targets, prep.markers, rf, k);
  const w = mirror[v];
  if (j < 0 || w === v || app.markers.get().nodes[j] === w) return;
  const yes = el('button', { type: 'button', class: 'small', id: 'mirror-yes' }, 'yes');
  const no = el('button', { type: 'button', class: 'small' }, 'no');
  box.replaceChildren(`Also set ${prep.names[j]} → node ${w} (the mirror of ${prep.names[k]} → ${v})? `, yes, ' ', no);
  box.hidden = false;
  yes.addEventListener('click', () => {
    box.hidden = true;
    const m = app.markers.get();
    m.nodes[j] = w;
    if (m.roles[j] === 'unused' || m.roles[j] === 'head') m.roles[j] = 'tracked';
    status.textContent = `${prep.names[j]} → node ${w} (mirror)`;
    changed(app);
  });
  no.addEventListener('click', () => (box.hidden = true));
}

/** Wires 3 · Correspondences: the table, the filter, the face's picks, the mirror offer (main.ts calls
 * it once). */
export function createCorrespondencesPanel(app: App) {
  const redraw = () => render(app);
  app.markers.subscribe(redraw);
  app.selected.subscribe(redraw);
  app.steps.subscribe('preparation', redraw);
  $('corr-filter').addEventListener('input', () => applyFilter(app));
  viewer.onPick((v) => {
    const prep = app.steps.get('preparation');
    const k = app.selected.get();
    if (!prep || k < 0 || !app.engine.get()) return;
    const m = app.markers.get();
    m.nodes[k] = v;
    if (m.roles[k] === 'unused' || m.roles[k] === 'head') m.roles[k] = 'tracked';
    status.textContent = `${prep.names[k]} → node ${v}`;
    app.selected.set(-1);
    changed(app);
    offerMirror(app, k, v);
  });
  // a marker clicked in 3-D is selected as if its row's "pick" had been pressed: the next click on the
  // face sets its node
  viewer.onMarkerPick((k) => {
    const prep = app.steps.get('preparation');
    if (!prep || k >= prep.names.length) return;
    app.selected.set(k);
    const { roles, nodes } = app.markers.get();
    status.textContent = `${prep.names[k]} (${roles[k]}${nodes[k] >= 0 ? `, node ${nodes[k]}` : ''}) selected: click the face to set its node`;
    $('corr').querySelectorAll('tbody tr')[k]?.scrollIntoView({ block: 'nearest' });
  });
}
