// 3 · Correspondences: every marker with its node, role and distance; *pick* then click the face sets a
// marker's node; markers are drawn over the face with error lines to their nodes.
import { S, store, type Role } from '../app/state';
import { persist } from '../app/persist';
import type { MarkerView } from '../viewer/viewer';
import type { Pair } from '../worker/protocol';
import { el, fmt, table } from './dom';
import { $, clearError, send, showError, status, viewer } from './page';
import type { PrepReport } from '../worker/protocol';
import { dropInversion } from './invert';
import { pairs } from '../app/derived';

/** The markers of `frame` for the viewer. */
export function markerViews(frame: number): MarkerView[] {
  const prep = S.prep;
  if (!prep || frame < 0 || frame >= prep.frames) return [];
  const m = prep.markers;
  return prep.names.map((_, k) => {
    const i = (frame * m + k) * 3;
    const p: [number, number, number] = [prep.targets[i], prep.targets[i + 1], prep.targets[i + 2]];
    return {
      p: p.every(Number.isFinite) ? p : null,
      node: S.nodes[k] ?? -1,
      role: S.roles[k] ?? 'unused',
      selected: k === S.selected,
    };
  });
}

/** Applies saved correspondences (a restored session). */
export function applyCorrespondences(c: { tracked: Pair[]; heldOut: Pair[] }) {
  if (!S.prep) return;
  S.roles = S.roles.map((r) => (r === 'head' ? 'head' : 'unused'));
  for (const [k, n] of c.tracked) if (k < S.roles.length) [S.roles[k], S.nodes[k]] = ['tracked', n];
  for (const [k, n] of c.heldOut) if (k < S.roles.length) [S.roles[k], S.nodes[k]] = ['held-out', n];
  send({ type: 'setCorrespondences', ...c });
  renderCorrespondences();
}

function correspondencesChanged() {
  const p = pairs();
  if (p.tracked.length === 0) return showError('correspondences', 'at least one marker must be tracked');
  clearError();
  send({ type: 'setCorrespondences', ...p });
  dropInversion();
  store.set('correspondences', p);
  renderCorrespondences();
  viewer.setMarkers(markerViews(Math.max(0, S.showFrame)));
  persist('prepared');
}

/** The table of markers, roles and nodes. */
export function renderCorrespondences() {
  const prep = S.prep;
  if (!prep) return;
  const rows = prep.names.map((name, k) => {
    const sel = el(
      'select',
      { 'aria-label': `role of ${name}` },
      ...(['tracked', 'held-out', 'head', 'unused'] as Role[]).map((r) =>
        el('option', { value: r, selected: S.roles[k] === r }, r),
      ),
    );
    sel.addEventListener('change', () => {
      S.roles[k] = sel.value as Role;
      correspondencesChanged();
    });
    const pick = el(
      'button',
      { type: 'button', class: k === S.selected ? 'small on' : 'small', title: 'then click the face' },
      k === S.selected ? 'click face…' : 'pick',
    );
    pick.addEventListener('click', () => {
      S.selected = S.selected === k ? -1 : k;
      renderCorrespondences();
      viewer.setMarkers(markerViews(Math.max(0, S.showFrame)));
    });
    const clear = el('button', { type: 'button', class: 'small', title: 'no node: not used' }, '×');
    clear.addEventListener('click', () => {
      S.nodes[k] = -1;
      S.roles[k] = S.roles[k] === 'head' ? 'head' : 'unused';
      correspondencesChanged();
    });
    const c = (prep.report as unknown as PrepReport | null)?.correspondences?.[k];
    return [
      name,
      sel,
      S.nodes[k] >= 0 ? String(S.nodes[k]) : '–',
      c && S.nodes[k] === c.node ? fmt(c.distance_mm, 1) : '',
      pick,
      clear,
    ];
  });
  const t = table(['marker', 'role', 'node', 'mm', '', ''], rows, 'data corr');
  t.querySelectorAll('tbody tr').forEach((tr, k) => tr.classList.toggle('sel', k === S.selected));
  $('corr').replaceChildren(t);
  applyFilter();
}

/** Hides the rows whose marker name and role do not contain the filter's words (all of them). */
function applyFilter() {
  const words = ($('corr-filter') as HTMLInputElement).value.toLowerCase().split(/\s+/).filter(Boolean);
  const names = S.prep?.names ?? [];
  $('corr')
    .querySelectorAll('tbody tr')
    .forEach((tr, k) => {
      const text = `${names[k] ?? ''} ${S.roles[k] ?? ''}`.toLowerCase();
      (tr as HTMLElement).hidden = !words.every((w) => text.includes(w));
    });
}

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

/** After marker `k` was set to node `v`: offers its mirror marker the mirror node. */
function offerMirror(k: number, v: number) {
  const box = $('mirror-offer');
  box.hidden = true;
  const prep = S.prep;
  const mirror = S.mirror;
  if (!prep || !mirror || v >= mirror.length) return;
  const setup = (prep.report as { setup?: { rest_frame?: number } } | null)?.setup;
  const fileRate = (S.rec?.summary.rate_hz as number | undefined) ?? 0;
  const outRate = (prep.report as { rate_hz?: number } | null)?.rate_hz ?? 0;
  const rf =
    setup?.rest_frame !== undefined && fileRate > 0 && outRate > 0
      ? Math.min(prep.frames - 1, Math.round((setup.rest_frame * outRate) / fileRate))
      : 0;
  const j = mirrorMarker(prep.targets, prep.markers, rf, k);
  const w = mirror[v];
  if (j < 0 || w === v || S.nodes[j] === w) return;
  const yes = el('button', { type: 'button', class: 'small', id: 'mirror-yes' }, 'yes');
  const no = el('button', { type: 'button', class: 'small' }, 'no');
  box.replaceChildren(`Also set ${prep.names[j]} → node ${w} (the mirror of ${prep.names[k]} → ${v})? `, yes, ' ', no);
  box.hidden = false;
  yes.addEventListener('click', () => {
    box.hidden = true;
    S.nodes[j] = w;
    if (S.roles[j] === 'unused' || S.roles[j] === 'head') S.roles[j] = 'tracked';
    status.textContent = `${prep.names[j]} → node ${w} (mirror)`;
    correspondencesChanged();
  });
  no.addEventListener('click', () => (box.hidden = true));
}

/** Wires 3 · Correspondences: the filter and the face's picks (main.ts calls it once). */
export function createCorrespondencesPanel() {
  $('corr-filter').addEventListener('input', applyFilter);
  viewer.onPick((v) => {
    if (!S.prep || S.selected < 0 || !S.info) return;
    const k = S.selected;
    S.nodes[k] = v;
    if (S.roles[k] === 'unused' || S.roles[k] === 'head') S.roles[k] = 'tracked';
    status.textContent = `${S.prep.names[k]} → node ${v}`;
    S.selected = -1;
    correspondencesChanged();
    offerMirror(k, v);
  });
  // a marker clicked in 3-D is selected as if its row's "pick" had been pressed: the next click on the
  // face sets its node
  viewer.onMarkerPick((k) => {
    if (!S.prep || k >= S.prep.names.length) return;
    S.selected = k;
    renderCorrespondences();
    viewer.setMarkers(markerViews(Math.max(0, S.showFrame)));
    status.textContent = `${S.prep.names[k]} (${S.roles[k]}${S.nodes[k] >= 0 ? `, node ${S.nodes[k]}` : ''}) selected: click the face to set its node`;
    $('corr').querySelectorAll('tbody tr')[k]?.scrollIntoView({ block: 'nearest' });
  });
}
