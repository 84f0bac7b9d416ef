// Composition root: the core worker (which owns the wasm core), the 3-D viewer, and the six steps of the
// job — recording, preparation, correspondences, inversion, results, stimulus — plus the muscle explorer.
import { createViewer, type MarkerView } from './viewer/viewer';
import { createMusclePanel, type MusclePanel } from './ui/muscle-panel';
import { PROTOCOL_VERSION, checkCommands, checkInvertOptions, type Event, type InvertOptions, type ModelInfo, type Pair, type Request } from './worker/protocol';
import { demoAt } from './demo';
import { el, table, fmt, download, dl } from './ui/dom';
import { createPlot, CONTROL_COLORS, type Plot } from './ui/plots';
import { decodeStimulus, encodeStimulus, quantizeCommands, quantizeJaw, LinkError, MODEL_ID, type Stimulus } from './app/link';
import { loadWork, saveWork, clearWork, type Work } from './app/store';
import { zipSync } from 'fflate';

type Role = 'tracked' | 'held-out' | 'head' | 'unused';
const MAX_FILE_BYTES = 512 * 1024 * 1024;

const $ = <T extends HTMLElement = HTMLElement>(id: string) => document.getElementById(id) as T;
const num = (id: string) => Number(($(id) as HTMLInputElement).value);
const status = $('status');
const errorBox = $('error');
const body = document.body.dataset;

const viewer = createViewer($('viewport'));
const worker = new Worker(new URL('./worker/core.worker.ts', import.meta.url), { type: 'module' });
type Msg = Request extends unknown ? (Request extends infer R ? (R extends unknown ? Omit<R, 'v'> : never) : never) : never;
const send = (r: Msg, transfer: Transferable[] = []) => worker.postMessage({ v: PROTOCOL_VERSION, ...r } as Request, transfer);

// ---- state ----
let info: ModelInfo | null = null;
let panel: MusclePanel | null = null;
let tourStart: number | null = null;
let frames = 0;
let rec: { name: string; bytes: ArrayBuffer; format: string; summary: Record<string, unknown> } | null = null;
let prep: { names: string[]; targets: Float32Array; markers: number; frames: number; jaw: Float64Array; report: Record<string, unknown> | null; demo: boolean; synthetic?: number[][] } | null = null;
let roles: Role[] = [];
let nodes: number[] = [];
let selected = -1;
let result: { commands: number[]; rms: number[]; report: Record<string, unknown> | null; jaw: Float64Array | null; done: boolean; options: InvertOptions; elapsedMs: number } | null = null;
let inverting = false;
let mode: 'explore' | 'invert' | 'playback' = 'explore';
let showFrame = -1;
let playing = true;
let stimulus: Stimulus | null = null;
let pendingResume: Float64Array | null = null;
let lastSave = 0;
let lastPlot = 0;
let lastProgressUi = 0;
let resumedFrom = 0;
const waiters = new Map<number, (e: Event) => void>();
let nextId = 1;
const frameWaiters: { frame: number; resolve: () => void }[] = [];

let actPlot: Plot | null = null;
let rmsPlot: Plot | null = null;
let headPlot: Plot | null = null;

function showError(where: string, message: string) {
  errorBox.hidden = false;
  errorBox.textContent = `${where}: ${message}`;
  body.lastError = `${where}: ${message}`;
}
function clearError() {
  errorBox.hidden = true;
}
function open(id: string) {
  ($(id) as HTMLDetailsElement).open = true;
}

// ---- plots ----
function plots() {
  if (!info || actPlot) return;
  actPlot = createPlot($('plot-act'), 'commands (inverted)', [...info.control_names, 'jaw (°/10)'], [...CONTROL_COLORS, '#ffffff'], 'M̄', (i) => seek(i));
  rmsPlot = createPlot($('plot-rms'), 'RMS error of the tracked markers', ['RMS'], ['#ff6b6b'], 'mm', (i) => seek(i));
}
function drawResultPlots() {
  if (!result || !info || !actPlot || !rmsPlot) return;
  const n = result.commands.length / 7;
  const rate = info.frame_rate_hz;
  const x = Array.from({ length: n }, (_, k) => k / rate);
  const ys = info.control_names.map((_, c) => Array.from({ length: n }, (_, k) => result!.commands[7 * k + c]));
  const jaw = prep?.jaw ?? new Float64Array(n);
  ys.push(Array.from({ length: n }, (_, k) => ((jaw[k] ?? 0) * 180) / Math.PI / 10));
  actPlot.set(x, ys);
  rmsPlot.set(x, [result.rms.slice(0, n)]);
}

// ---- markers over the face ----
function markerViews(frame: number): MarkerView[] {
  if (!prep || frame < 0 || frame >= prep.frames) return [];
  const m = prep.markers;
  return prep.names.map((_, k) => {
    const i = (frame * m + k) * 3;
    const p: [number, number, number] = [prep!.targets[i], prep!.targets[i + 1], prep!.targets[i + 2]];
    return { p: p.every(Number.isFinite) ? p : null, node: nodes[k] ?? -1, role: roles[k] ?? 'unused', selected: k === selected };
  });
}

// ---- transport ----
const scrub = $('scrub') as HTMLInputElement;
function setTransport(n: number) {
  scrub.max = String(Math.max(0, n - 1));
  ($('play') as HTMLButtonElement).textContent = playing ? '❚❚' : '▶';
}
function seek(k: number) {
  if (!result && !stimulus) return;
  playing = false;
  send({ type: 'play', playing: false, speed: Number(($('speed') as HTMLSelectElement).value) });
  send({ type: 'seek', frame: k });
  setTransport(Number(scrub.max) + 1);
}
$('play').addEventListener('click', () => {
  playing = !playing;
  send({ type: 'play', playing, speed: Number(($('speed') as HTMLSelectElement).value) });
  setTransport(Number(scrub.max) + 1);
});
scrub.addEventListener('input', () => seek(Number(scrub.value)));
$('speed').addEventListener('change', () => send({ type: 'play', playing, speed: Number(($('speed') as HTMLSelectElement).value) }));
$('view-mode').addEventListener('change', () => viewer.setMode(($('view-mode') as HTMLSelectElement).value as 'face' | 'points'));
($('show-markers') as HTMLInputElement).addEventListener('change', (ev) => viewer.setMarkersVisible((ev.target as HTMLInputElement).checked));
($('show-muscles') as HTMLInputElement).addEventListener('change', (ev) => viewer.setMusclesVisible((ev.target as HTMLInputElement).checked));
document.addEventListener('keydown', (e) => {
  if (e.code === 'Space' && !(e.target instanceof HTMLInputElement || e.target instanceof HTMLSelectElement || e.target instanceof HTMLButtonElement)) {
    e.preventDefault();
    $('play').click();
  }
});

// ---- 1 · recording ----
async function loadFile(f: File) {
  clearError();
  if (f.size === 0) return showError('recording', `${f.name} is empty (0 bytes)`);
  if (f.size > MAX_FILE_BYTES) return showError('recording', `${f.name} is ${(f.size / 2 ** 20).toFixed(0)} MB; at most ${MAX_FILE_BYTES / 2 ** 20} MB are accepted`);
  const bytes = await f.arrayBuffer();
  status.textContent = `reading ${f.name}…`;
  pendingResume = null;
  const copy = bytes.slice(0);
  send({ type: 'importFile', bytes: copy, name: f.name, format: 'auto', rateHz: 0 }, [copy]);
  pendingFile = { name: f.name, bytes, format: 'auto' };
}
let pendingFile: { name: string; bytes: ArrayBuffer; format: string } | null = null;
$('file').addEventListener('change', (ev) => {
  const f = (ev.target as HTMLInputElement).files?.[0];
  if (f) void loadFile(f);
});
const drop = $('drop');
drop.addEventListener('dragover', (e) => {
  e.preventDefault();
  drop.classList.add('over');
});
drop.addEventListener('dragleave', () => drop.classList.remove('over'));
drop.addEventListener('drop', (e) => {
  e.preventDefault();
  drop.classList.remove('over');
  const f = e.dataTransfer?.files?.[0];
  if (f) void loadFile(f);
});
$('demo').addEventListener('click', () => startDemo());
$('clear-work').addEventListener('click', async () => {
  await clearWork();
  history.replaceState(null, '', location.pathname + location.search);
  location.reload();
});

function applyPrepareOptionsToForm(o: Record<string, unknown>) {
  const setMulti = (id: string, v: unknown) => {
    const want = new Set(Array.isArray(v) ? v.map(String) : []);
    for (const opt of Array.from(($(id) as HTMLSelectElement).options)) opt.selected = want.has(opt.value);
  };
  setMulti('head', o.head);
  setMulti('jaw', o.jaw);
  setMulti('held', o.held_out);
  const fr = o.frame_range as [number, number] | undefined;
  if (fr) {
    ($('first') as HTMLInputElement).value = String(fr[0]);
    ($('last') as HTMLInputElement).value = String(fr[1]);
  }
  for (const [id, k] of [['fill', 'fill_gaps'], ['amplitude', 'amplitude'], ['time-scale', 'time_scale'], ['lowpass', 'lowpass_hz']] as const) {
    if (typeof o[k] === 'number') ($(id) as HTMLInputElement).value = String(o[k]);
  }
}

function onImported(summaryJson: string, name: string, restore: Record<string, unknown> | null) {
  const s = JSON.parse(summaryJson) as { format: string; markers: number; frames: number; rate_hz: number; units: string; missing_samples: number; names: string[]; warnings: string[]; gaps: { marker: string; first: number; length: number }[] };
  if (!pendingFile || pendingFile.name !== name) return;
  rec = { name, bytes: pendingFile.bytes, format: pendingFile.format, summary: s };
  pendingFile = null;
  $('summary').replaceChildren(
    dl([
      ['file', name],
      ['format', s.format],
      ['markers', String(s.markers)],
      ['frames', `${s.frames} (${(s.frames / s.rate_hz).toFixed(2)} s)`],
      ['rate', `${s.rate_hz} Hz`],
      ['units', s.units],
      ['missing', `${s.missing_samples} samples in ${s.gaps.length} gaps`],
    ]),
    ...s.warnings.map((w) => el('p', { class: 'warn' }, `⚠ ${w}`)),
  );
  // the prepare form: marker lists, with suggestions from the names
  const fill = (id: string, pick: (n: string) => boolean) => {
    const sel = $(id) as HTMLSelectElement;
    sel.replaceChildren(...s.names.map((n) => el('option', { value: n, selected: pick(n) }, n)));
  };
  const headish = (n: string) => /^(forehead|fore_?head|head|glabella|nasion|nosetop|nose_?bridge|ear|temple|hd)/i.test(n.replace(/[ .-]/g, '_'));
  const heads = s.names.filter(headish);
  fill('head', (n) => heads.length >= 3 && headish(n));
  fill('jaw', (n) => /^chin$|^chin_?[lr]1$|^menton$|^pogonion$/i.test(n));
  fill('held', () => false);
  ($('first') as HTMLInputElement).value = '0';
  ($('last') as HTMLInputElement).value = String(s.frames - 1);
  ($('last') as HTMLInputElement).max = String(s.frames - 1);
  open('sec-prepare');
  status.textContent = `${name}: ${s.markers} markers, ${s.frames} frames — preparing…`;
  if (restore) {
    applyPrepareOptionsToForm(restore);
    runPrepare(restore);
  } else runPrepare(null);
}

// ---- 2 · prepare ----
function prepareOptions(): Record<string, unknown> {
  const multi = (id: string) => Array.from(($(id) as HTMLSelectElement).selectedOptions).map((o) => o.value);
  const lp = ($('lowpass') as HTMLInputElement).value;
  const o: Record<string, unknown> = {
    head: multi('head'),
    jaw: multi('jaw'),
    held_out: multi('held'),
    frame_range: [num('first'), num('last')],
    fill_gaps: num('fill'),
    amplitude: num('amplitude'),
    time_scale: num('time-scale'),
  };
  if (lp !== '' && Number(lp) > 0) o.lowpass_hz = Number(lp);
  return o;
}
let lastPrepareOptions: Record<string, unknown> = {};
function runPrepare(options: Record<string, unknown> | null) {
  clearError();
  lastPrepareOptions = options ?? prepareOptions();
  for (const k of ['frame_range', 'fill_gaps', 'amplitude', 'time_scale']) {
    const v = lastPrepareOptions[k];
    if (Array.isArray(v) ? !v.every((x) => Number.isInteger(x) && x >= 0) : !Number.isFinite(v as number)) return showError('prepare', `${k.replace('_', ' ')} is not a valid number`);
  }
  send({ type: 'prepare', optionsJson: JSON.stringify(lastPrepareOptions) });
}
$('prepare').addEventListener('click', () => runPrepare(null));

interface PrepReport {
  steps: string[];
  warnings: string[];
  frames: number;
  rate_hz: number;
  head_residual: { min: number; median: number; p95: number; max: number };
  head_residual_mm_per_frame: (number | null)[];
  jaw_deg: { min: number; median: number; p95: number; max: number };
  gaps: { marker: string; first: number; length: number; filled: boolean }[];
  registration: { method: string; scale: number[]; rms_mm: number };
  correspondences: { marker: number; name: string; node: number; distance_mm: number; role: Role }[];
}

function onPrepared(reportJson: string, targets: Float32Array, markers: number, nFrames: number, jaw: Float64Array) {
  const r = JSON.parse(reportJson) as PrepReport;
  stopTour();
  prep = { names: r.correspondences.map((c) => c.name), targets, markers, frames: nFrames, jaw, report: r as unknown as Record<string, unknown>, demo: false };
  roles = r.correspondences.map((c) => c.role);
  nodes = r.correspondences.map((c) => c.node);
  selected = -1;
  result = null;
  $('prepare-report').replaceChildren(
    el('ol', { class: 'steps' }, ...r.steps.map((s) => el('li', {}, s))),
    r.head_residual_mm_per_frame.length ? el('p', {}, `head-fit residual: median ${fmt(r.head_residual.median)} mm, 95 % ${fmt(r.head_residual.p95)} mm, max ${fmt(r.head_residual.max)} mm`) : el('p', { class: 'hint' }, 'no head-motion correction (choose ≥ 3 head markers)'),
    el('p', {}, `jaw: ${fmt(r.jaw_deg.min, 1)}° … ${fmt(r.jaw_deg.max, 1)}°; gaps: ${r.gaps.length}`),
    ...r.warnings.map((w) => el('p', { class: 'warn' }, `⚠ ${w}`)),
  );
  if (r.head_residual_mm_per_frame.length && info) {
    headPlot ??= createPlot($('plot-head'), 'head-fit residual per frame', ['residual'], ['#b07cff'], 'mm');
    const rate = (rec?.summary.rate_hz as number) ?? info.frame_rate_hz;
    headPlot.set(
      r.head_residual_mm_per_frame.map((_, k) => k / rate),
      [r.head_residual_mm_per_frame],
    );
  }
  renderCorrespondences();
  open('sec-corr');
  open('sec-invert');
  setResultsEmpty();
  const nTracked = roles.filter((x) => x === 'tracked').length;
  status.textContent = `prepared: ${nFrames} frames, ${nTracked} tracked markers — press Invert`;
  body.prepared = String(nFrames);
  mode = 'explore';
  viewer.setMarkers(markerViews(0));
  showFrame = 0;
  if (savedCorrespondences) {
    applyCorrespondences(savedCorrespondences);
    savedCorrespondences = null;
  }
  persist('prepared');
  if (pendingResume) {
    const resume = pendingResume;
    pendingResume = null;
    startInversion(resume);
  }
}

// ---- 3 · correspondences ----
function pairs(): { tracked: Pair[]; heldOut: Pair[] } {
  const t: Pair[] = [];
  const h: Pair[] = [];
  roles.forEach((r, k) => {
    if (nodes[k] < 0) return;
    if (r === 'tracked') t.push([k, nodes[k]]);
    else if (r === 'held-out') h.push([k, nodes[k]]);
  });
  return { tracked: t, heldOut: h };
}
let savedCorrespondences: { tracked: Pair[]; heldOut: Pair[] } | null = null;
function applyCorrespondences(c: { tracked: Pair[]; heldOut: Pair[] }) {
  if (!prep) return;
  roles = roles.map((r) => (r === 'head' ? 'head' : 'unused'));
  for (const [k, n] of c.tracked) if (k < roles.length) [roles[k], nodes[k]] = ['tracked', n];
  for (const [k, n] of c.heldOut) if (k < roles.length) [roles[k], nodes[k]] = ['held-out', n];
  send({ type: 'setCorrespondences', ...c });
  renderCorrespondences();
}
function correspondencesChanged() {
  const p = pairs();
  if (p.tracked.length === 0) return showError('correspondences', 'at least one marker must be tracked');
  clearError();
  send({ type: 'setCorrespondences', ...p });
  result = null;
  setResultsEmpty();
  renderCorrespondences();
  viewer.setMarkers(markerViews(Math.max(0, showFrame)));
  persist('prepared');
}
function renderCorrespondences() {
  if (!prep) return;
  const rows = prep.names.map((name, k) => {
    const sel = el('select', { 'aria-label': `role of ${name}` }, ...(['tracked', 'held-out', 'head', 'unused'] as Role[]).map((r) => el('option', { value: r, selected: roles[k] === r }, r)));
    sel.addEventListener('change', () => {
      roles[k] = sel.value as Role;
      correspondencesChanged();
    });
    const pick = el('button', { type: 'button', class: k === selected ? 'small on' : 'small', title: 'then click the face' }, k === selected ? 'click face…' : 'pick');
    pick.addEventListener('click', () => {
      selected = selected === k ? -1 : k;
      renderCorrespondences();
      viewer.setMarkers(markerViews(Math.max(0, showFrame)));
    });
    const clear = el('button', { type: 'button', class: 'small', title: 'no node: not used' }, '×');
    clear.addEventListener('click', () => {
      nodes[k] = -1;
      roles[k] = roles[k] === 'head' ? 'head' : 'unused';
      correspondencesChanged();
    });
    const c = (prep!.report as unknown as PrepReport | null)?.correspondences?.[k];
    return [name, sel, nodes[k] >= 0 ? String(nodes[k]) : '–', c && nodes[k] === c.node ? fmt(c.distance_mm, 1) : '', pick, clear];
  });
  const t = table(['marker', 'role', 'node', 'mm', '', ''], rows, 'data corr');
  t.querySelectorAll('tbody tr').forEach((tr, k) => tr.classList.toggle('sel', k === selected));
  $('corr').replaceChildren(t);
}
viewer.onPick((v) => {
  if (!prep || selected < 0 || !info) return;
  nodes[selected] = v;
  if (roles[selected] === 'unused' || roles[selected] === 'head') roles[selected] = 'tracked';
  status.textContent = `${prep.names[selected]} → node ${v}`;
  selected = -1;
  correspondencesChanged();
});

// ---- 4 · invert ----
function invertOptions(): InvertOptions {
  return {
    solver: ($('solver') as HTMLSelectElement).value as InvertOptions['solver'],
    constraint: ($('constraint') as HTMLSelectElement).value as InvertOptions['constraint'],
    w_size: num('w-size'),
    w_change: num('w-change'),
  };
}
function startInversion(resume: Float64Array | null) {
  if (!prep) return showError('invert', 'load a recording (or the demo) first');
  if (inverting) return;
  const o = invertOptions();
  const problem = checkInvertOptions(o);
  if (problem) return showError('invert', problem);
  if (pairs().tracked.length === 0) return showError('invert', 'no tracked marker: set at least one correspondence');
  clearError();
  stopTour();
  stimulus = null;
  result = { commands: resume ? Array.from(resume) : [], rms: [], report: null, jaw: null, done: false, options: o, elapsedMs: 0 };
  resumedFrom = resume ? resume.length / 7 : 0;
  inverting = true;
  mode = 'invert';
  ($('cancel') as HTMLButtonElement).disabled = false;
  ($('invert') as HTMLButtonElement).disabled = true;
  send({ type: 'invert', options: o, resume: resume ?? undefined });
  status.textContent = resume ? `resuming the inversion after frame ${resume.length / 7}…` : 'inverting…';
  body.invertDone = '';
  persist('inverting');
}
$('invert').addEventListener('click', () => startInversion(null));
$('cancel').addEventListener('click', () => send({ type: 'cancel' }));

function onProgress(e: Extract<Event, { type: 'progress' }>) {
  if (!result) return;
  // replace from `from` (a resumed run starts after the frames it was given)
  result.commands.length = 7 * e.from;
  result.commands.push(...e.newCommands);
  result.rms.length = Math.min(result.rms.length, e.from);
  while (result.rms.length < e.from) result.rms.push(NaN);
  result.rms.push(...e.rmsSeries);
  const solvedHere = e.done - resumedFrom;
  const left = ((e.total - e.done) * e.elapsedMs) / Math.max(1, solvedHere);
  body.progressDone = String(e.done);
  if (performance.now() - lastSave > 150) persist('inverting');
  if (performance.now() - lastProgressUi < 200 && e.done < e.total) return;
  lastProgressUi = performance.now();
  ($('progress') as HTMLProgressElement).value = e.done / e.total;
  $('progress-text').textContent = `${e.done} / ${e.total} frames · RMS ${fmt(e.rms)} mm · ${(e.evals / Math.max(1, e.done)).toFixed(1)} evals/frame · ${(e.elapsedMs / 1000).toFixed(1)} s · ~${(left / 1000).toFixed(0)} s left`;
  status.textContent = `inverting: frame ${e.done} of ${e.total}`;
  if (performance.now() - lastPlot > 400) {
    lastPlot = performance.now();
    drawResultPlots();
  }
}

function onInverted(e: Extract<Event, { type: 'inverted' }>) {
  inverting = false;
  ($('cancel') as HTMLButtonElement).disabled = true;
  ($('invert') as HTMLButtonElement).disabled = false;
  const report = JSON.parse(e.reportJson);
  const o = result?.options ?? invertOptions();
  result = { commands: Array.from(e.commands), rms: report.rms_mm ?? [], report, jaw: e.jaw, done: true, options: o, elapsedMs: e.elapsedMs };
  mode = 'playback';
  playing = true;
  setTransport(e.jaw.length);
  drawResultPlots();
  renderResults();
  setExports(e.jaw.length > 0);
  const n = e.jaw.length;
  const fps = n / Math.max(1e-3, e.elapsedMs / 1000);
  status.textContent = e.stopped ? `stopped: ${e.stopped} — ${n} frames kept` : `inverted ${n} frames in ${(e.elapsedMs / 1000).toFixed(1)} s (${fps.toFixed(0)} frames/s) — playing`;
  if (e.stopped && !/cancelled/.test(e.stopped)) showError('inversion', e.stopped);
  body.invertDone = String(n);
  body.invertFps = fps.toFixed(1);
  open('sec-results');
  persist('done');
}

// ---- 5 · results ----
const EXPORTS = ['export-commands', 'export-nodes', 'export-report', 'copy-link', 'video', 'pngs'];
function setExports(on: boolean, ids: string[] = EXPORTS) {
  for (const id of ids) ($(id) as HTMLButtonElement).disabled = !on;
}
function setResultsEmpty() {
  $('results').replaceChildren(el('p', { class: 'hint' }, 'Invert a recording to see the fit.'));
  setExports(false);
}
interface Fit {
  marker: string;
  node: number;
  rho: number | null;
  rms_mm: number | null;
}
function renderResults() {
  if (!result?.report) return;
  const r = result.report as { table3: Record<string, number> | null; tracked: Fit[]; held_out: Fit[]; mean_rho_tracked: number | null; mean_rho_held_out: number | null; frames: number; evals: number };
  const t3 = r.table3;
  const fits = (list: Fit[]) => table(['marker', 'node', 'ρ (eq. 7)', 'RMS mm'], list.map((f) => [f.marker, String(f.node), fmt(f.rho), fmt(f.rms_mm, 2)]));
  const parts: Node[] = [
    el('h3', {}, 'RMS error per frame (Table III)'),
    t3 ? table(['min', 'Q1', 'median', 'Q3', 'max', 'movement'], [[t3.min, t3.q1, t3.median, t3.q3, t3.max, t3.movement].map((x) => fmt(x))]) : el('p', {}, '–'),
    el('h3', {}, `Tracked markers — mean ρ ${fmt(r.mean_rho_tracked)}`),
    fits(r.tracked),
    el('h3', {}, `Held-out markers — mean ρ ${fmt(r.mean_rho_held_out)}`),
    r.held_out.length ? fits(r.held_out) : el('p', { class: 'hint' }, 'none: give some markers the role held-out to test the model on markers it was not fitted to'),
  ];
  if (prep?.synthetic && info) {
    // the demo knows the true commands: Table I
    const n = result.commands.length / 7;
    const rows = info.control_names.map((name, c) => {
      const a = Array.from({ length: n }, (_, k) => prep!.synthetic![k][c]);
      const b = Array.from({ length: n }, (_, k) => result!.commands[7 * k + c]);
      return [name, fmt(pearson(a, b))];
    });
    parts.unshift(el('h3', {}, 'Commands recovered (Table I: r synthetic vs inverted)'), table(['control', 'r'], rows));
  }
  $('results').replaceChildren(...parts);
  body.meanRhoHeldOut = String(r.mean_rho_held_out ?? '');
  body.rmsMedian = String(t3?.median ?? '');
}
function pearson(a: number[], b: number[]) {
  const n = a.length;
  const ma = a.reduce((s, x) => s + x, 0) / n;
  const mb = b.reduce((s, x) => s + x, 0) / n;
  let sab = 0, saa = 0, sbb = 0;
  for (let i = 0; i < n; i++) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) ** 2;
    sbb += (b[i] - mb) ** 2;
  }
  return saa > 0 && sbb > 0 ? sab / Math.sqrt(saa * sbb) : NaN;
}
function csvName(s: string) {
  return /[",\n]/.test(s) ? `"${s.replace(/"/g, '""')}"` : s;
}
$('export-commands').addEventListener('click', () => {
  if (!result || !info) return;
  const n = result.commands.length / 7;
  const jaw = result.jaw ?? new Float64Array(n);
  const lines = [['frame', 'time_s', ...info.control_names, 'jaw_deg'].join(',')];
  for (let k = 0; k < n; k++) lines.push([k + 1, (k / info.frame_rate_hz).toString(), ...result.commands.slice(7 * k, 7 * k + 7), ((jaw[k] * 180) / Math.PI).toString()].join(','));
  download(`${baseName()}-commands.csv`, lines.join('\n') + '\n', 'text/csv');
});
$('export-nodes').addEventListener('click', async () => {
  if (!result || !prep || !info) return;
  const p = pairs();
  const list = [...p.tracked, ...p.heldOut];
  const e = (await request({ type: 'nodeTrajectories', nodes: list.map((x) => x[1]), id: 0 })) as Extract<Event, { type: 'nodeTrajectories' }>;
  const head = ['frame', 'time_s', ...list.flatMap(([k, n]) => ['x', 'y', 'z'].map((a) => csvName(`${prep!.names[k]}@${n}_${a}_mm`)))];
  const lines = [head.join(',')];
  for (let f = 0; f < e.frames; f++) {
    const row: (string | number)[] = [f + 1, f / info.frame_rate_hz];
    for (let j = 0; j < list.length; j++) for (let a = 0; a < 3; a++) row.push(e.data[(f * list.length + j) * 3 + a] * 1000);
    lines.push(row.join(','));
  }
  download(`${baseName()}-nodes.csv`, lines.join('\n') + '\n', 'text/csv');
});
$('export-report').addEventListener('click', () => {
  if (!result) return;
  const report = {
    facedyn: { model: MODEL_ID, version: info?.version },
    recording: rec ? { name: rec.name, ...rec.summary } : prep?.demo ? 'demo: Experiment 1 (synthetic)' : null,
    preparation: { options: lastPrepareOptions, report: prep?.report ?? null },
    correspondences: { ...pairs(), names: prep?.names },
    inversion: { options: result.options, seconds: result.elapsedMs / 1000, report: result.report },
    created: new Date().toISOString(),
    prep: { frames: prep?.frames },
  };
  download(`${baseName()}-report.json`, JSON.stringify(report, null, 1), 'application/json');
});
function baseName() {
  return (rec?.name ?? (stimulus?.manipulation.source || 'facedyn-demo')).replace(/\.[^.]*$/, '').replace(/[^A-Za-z0-9_-]/g, '_');
}

// ---- 6 · stimulus ----
function currentStimulus(): Stimulus | null {
  if (!info) return null;
  if (stimulus) return stimulus;
  if (!result?.done || !result.jaw) return null;
  const o = lastPrepareOptions as { amplitude?: number; time_scale?: number; frame_range?: [number, number]; lowpass_hz?: number };
  return {
    model: { id: MODEL_ID, version: info.version },
    rateHz: info.frame_rate_hz,
    commands: quantizeCommands(Float64Array.from(result.commands)),
    jaw: quantizeJaw(result.jaw),
    commandScale: num('cmd-scale'),
    view: { mode: ($('view-mode') as HTMLSelectElement).value as 'face' | 'points' },
    manipulation: { amplitude: o.amplitude ?? 1, timeScale: o.time_scale ?? 1, frameRange: o.frame_range ?? null, lowpassHz: o.lowpass_hz ?? null, source: rec?.name ?? (prep?.demo ? 'demo: Experiment 1' : '') },
  };
}
$('copy-link').addEventListener('click', async () => {
  const s = currentStimulus();
  if (!s) return showError('stimulus', 'invert a recording first');
  s.commandScale = num('cmd-scale');
  s.view.mode = ($('view-mode') as HTMLSelectElement).value as 'face' | 'points';
  const hash = encodeStimulus(s);
  // from now on the app plays exactly what the link holds (the quantised commands)
  stimulus = s;
  send({ type: 'loadStimulus', commands: s.commands, jaw: s.jaw, commandScale: s.commandScale });
  history.replaceState(null, '', `#${hash}`);
  const url = location.href;
  ($('link-out') as HTMLInputElement).value = url;
  $('stimulus-text').textContent = `link: ${url.length} characters for ${s.jaw.length} frames (${(s.jaw.length / s.rateHz).toFixed(1)} s)`;
  body.link = url;
  try {
    await navigator.clipboard.writeText(url);
    status.textContent = 'stimulus link copied';
  } catch {
    status.textContent = 'stimulus link ready (copy it from the box)';
  }
});
$('cmd-scale').addEventListener('change', () => {
  const v = num('cmd-scale');
  if (!Number.isFinite(v) || v < 0 || v > 3) return showError('stimulus', `command scale must be between 0 and 3, got ${v}`);
  clearError();
  if (stimulus) stimulus.commandScale = v;
  send({ type: 'setCommandScale', scale: v });
});

function openLink(hash: string): boolean {
  if (!info) return false;
  try {
    const s = decodeStimulus(hash, { modelVersion: info.version, rateHz: info.frame_rate_hz });
    stimulus = s;
    ($('cmd-scale') as HTMLInputElement).value = String(s.commandScale);
    ($('view-mode') as HTMLSelectElement).value = s.view.mode;
    viewer.setMode(s.view.mode);
    send({ type: 'loadStimulus', commands: s.commands, jaw: s.jaw, commandScale: s.commandScale });
    mode = 'playback';
    playing = true;
    result = { commands: Array.from(s.commands), rms: [], report: null, jaw: s.jaw, done: true, options: invertOptions(), elapsedMs: 0 };
    setTransport(s.jaw.length);
    drawResultPlots();
    setExports(true, ['export-commands', 'copy-link', 'video', 'pngs']);
    const m = s.manipulation;
    status.textContent = `stimulus: ${s.jaw.length} frames (${(s.jaw.length / s.rateHz).toFixed(1)} s)${m.source ? ` from ${m.source}` : ''}`;
    $('stimulus-text').textContent = `amplitude × ${m.amplitude}, time × ${m.timeScale}, commands × ${s.commandScale}${m.frameRange ? `, frames ${m.frameRange[0]}–${m.frameRange[1]}` : ''}${m.lowpassHz ? `, low-pass ${m.lowpassHz} Hz` : ''}`;
    open('sec-stimulus');
    body.stimulus = String(s.jaw.length);
    return true;
  } catch (e) {
    showError('stimulus link', e instanceof LinkError ? e.message : `could not read the link (${e instanceof Error ? e.message : String(e)})`);
    body.linkError = '1';
    return false;
  }
}

function request(r: Msg & { id: number }): Promise<Event> {
  const id = nextId++;
  return new Promise((resolve) => {
    waiters.set(id, resolve);
    send({ ...r, id } as Msg);
  });
}
function waitFrame(frame: number): Promise<void> {
  return new Promise((resolve) => frameWaiters.push({ frame, resolve }));
}
/** For the e2e test and for exports: positions (f64) after `frame`, re-simulated from rest. */
(window as unknown as { facedynPositionsAt: (f: number) => Promise<number[]> }).facedynPositionsAt = async (f: number) => {
  const e = (await request({ type: 'frameAt', frame: f, id: 0 })) as Extract<Event, { type: 'positionsAt' }>;
  return Array.from(e.positions);
};

$('video').addEventListener('click', async () => {
  const s = currentStimulus();
  if (!s || !info) return;
  if (typeof MediaRecorder === 'undefined') return showError('video', 'this browser has no MediaRecorder; use the PNG sequence');
  const n = s.jaw.length;
  const canvas = viewer.canvas;
  const stream = canvas.captureStream(info.frame_rate_hz);
  const audioFile = ($('audio') as HTMLInputElement).files?.[0];
  let audioCtx: AudioContext | null = null;
  let src: AudioBufferSourceNode | null = null;
  if (audioFile) {
    try {
      audioCtx = new AudioContext();
      const buf = await audioCtx.decodeAudioData(await audioFile.arrayBuffer());
      src = audioCtx.createBufferSource();
      src.buffer = buf;
      const dest = audioCtx.createMediaStreamDestination();
      src.connect(dest);
      stream.addTrack(dest.stream.getAudioTracks()[0]);
    } catch (e) {
      return showError('audio', `could not decode ${audioFile.name}: ${e instanceof Error ? e.message : String(e)}`);
    }
  }
  const mime = ['video/webm;codecs=vp9,opus', 'video/webm;codecs=vp8,opus', 'video/webm'].find((m) => MediaRecorder.isTypeSupported(m)) ?? 'video/webm';
  const recorder = new MediaRecorder(stream, { mimeType: mime });
  const chunks: Blob[] = [];
  recorder.ondataavailable = (ev) => ev.data.size && chunks.push(ev.data);
  const stopped = new Promise((r) => (recorder.onstop = r));
  seek(0);
  await waitFrame(0);
  recorder.start();
  const offset = num('audio-offset') || 0;
  if (src && audioCtx) src.start(audioCtx.currentTime + Math.max(0, offset), Math.max(0, -offset));
  playing = true;
  send({ type: 'play', playing: true, speed: 1 });
  status.textContent = `recording video: ${(n / s.rateHz).toFixed(1)} s…`;
  await new Promise((r) => setTimeout(r, (n / s.rateHz) * 1000 + 150));
  recorder.stop();
  await stopped;
  src?.stop();
  void audioCtx?.close();
  download(`${baseName()}-stimulus.webm`, new Blob(chunks, { type: mime }), mime);
  status.textContent = 'video saved';
});
$('pngs').addEventListener('click', async () => {
  const s = currentStimulus();
  if (!s) return;
  const n = Math.min(s.jaw.length, 3000);
  const files: Record<string, Uint8Array> = {};
  for (let f = 0; f < n; f++) {
    seek(f);
    await waitFrame(f);
    const blob = await new Promise<Blob | null>((r) => viewer.canvas.toBlob(r, 'image/png'));
    if (blob) files[`frame-${String(f + 1).padStart(5, '0')}.png`] = new Uint8Array(await blob.arrayBuffer());
    if (f % 30 === 0) status.textContent = `PNG ${f + 1} / ${n}`;
  }
  download(`${baseName()}-frames.zip`, zipSync(files, { level: 0 }), 'application/zip');
  status.textContent = n < s.jaw.length ? `saved the first ${n} frames as PNG (the sequence is capped at 3000)` : `saved ${n} PNG frames`;
});

// ---- persistence ----
function persist(state: Work['status']) {
  if (!rec || !prep || prep.demo) return;
  lastSave = performance.now();
  const w: Work = {
    version: 1,
    fileName: rec.name,
    bytes: rec.bytes,
    format: rec.format,
    prepareOptions: lastPrepareOptions,
    correspondences: pairs(),
    invertOptions: result?.options ?? null,
    commands: result ? Float64Array.from(result.commands) : null,
    status: state,
    savedAt: Date.now(),
  };
  saveWork(w, (n) => (body.savedFrames = String(n))).catch((e) => showError('saving the work', e instanceof Error ? e.message : String(e)));
}
async function restoreWork(): Promise<boolean> {
  const w = await loadWork();
  if (!w) return false;
  status.textContent = `restoring ${w.fileName}…`;
  pendingFile = { name: w.fileName, bytes: w.bytes, format: w.format };
  savedCorrespondences = w.correspondences;
  if (w.invertOptions) {
    ($('solver') as HTMLSelectElement).value = w.invertOptions.solver;
    ($('constraint') as HTMLSelectElement).value = w.invertOptions.constraint;
    ($('w-size') as HTMLInputElement).value = String(w.invertOptions.w_size);
    ($('w-change') as HTMLInputElement).value = String(w.invertOptions.w_change);
  }
  if (w.status !== 'prepared' && w.commands) pendingResume = w.commands;
  restoringOptions = w.prepareOptions;
  const copy = w.bytes.slice(0);
  send({ type: 'importFile', bytes: copy, name: w.fileName, format: w.format, rateHz: 0 }, [copy]);
  body.restored = w.status;
  return true;
}
let restoringOptions: Record<string, unknown> | null = null;

// ---- demo ----
function startDemo() {
  stopTour();
  rec = null;
  stimulus = null;
  send({ type: 'loadDemo' });
}
function onDemo(e: Extract<Event, { type: 'demo' }>) {
  const d = JSON.parse(e.json) as { names: string[]; tracked: Pair[]; heldOut: Pair[]; synthetic: number[][] };
  prep = { names: d.names, targets: e.targets, markers: e.markers, frames: e.frames, jaw: new Float64Array(e.frames), report: null, demo: true, synthetic: d.synthetic };
  roles = d.names.map(() => 'unused');
  nodes = d.names.map(() => -1);
  for (const [k, n] of d.tracked) [roles[k], nodes[k]] = ['tracked', n];
  for (const [k, n] of d.heldOut) [roles[k], nodes[k]] = ['held-out', n];
  $('summary').replaceChildren(
    dl([
      ['recording', 'demo: Experiment 1 (synthetic)'],
      ['what', 'all 16 muscles driven by a triangle wave (0 … 1, three times); 11 nodes tracked on the right, 8 held out on the left'],
      ['frames', `${e.frames} at 60 Hz`],
    ]),
  );
  $('prepare-report').replaceChildren(el('p', { class: 'hint' }, 'The demo is already in the model frame: nothing to prepare.'));
  renderCorrespondences();
  setResultsEmpty();
  startInversion(null);
}

// ---- explorer ----
function stopTour() {
  tourStart = null;
}
function pushCommands() {
  if (!panel || !info) return;
  const { commands, jawDeg } = panel.values();
  const problem = checkCommands(commands, jawDeg, info.jaw_range_deg);
  if (problem) return showError('controls', problem);
  clearError();
  send({ type: 'setCommands', commands, jawDeg });
}
function toExplore() {
  if (inverting) send({ type: 'cancel' });
  mode = 'explore';
  stimulus = null;
  send({ type: 'explore' });
  viewer.setMarkers([]);
}
$('reset').addEventListener('click', () => {
  toExplore();
  stopTour();
  status.textContent = 'rest';
  panel?.set([0, 0, 0, 0, 0, 0, 0], 0);
  send({ type: 'reset' });
});
$('tour').addEventListener('click', () => {
  toExplore();
  tourStart = performance.now();
});

function setReadout(rows: [string, string][]) {
  $('readout').replaceChildren(...rows.flatMap(([k, v]) => [el('dt', {}, k), el('dd', {}, v)]));
}

// ---- worker events ----
worker.onmessage = (ev: MessageEvent<Event>) => {
  const e = ev.data;
  switch (e.type) {
    case 'ready': {
      info = e.info;
      const muscleControls = info.muscle_list.map((m) => m.control);
      viewer.setMesh(e.triangles, info.nodes_per_layer, e.segmentOwners, muscleControls);
      panel = createMusclePanel($('sliders'), info.control_names, Math.min(25, info.jaw_range_deg[1]), () => {
        if (mode !== 'explore') toExplore();
        tourStart = null;
        status.textContent = 'muscle explorer: move the sliders, drag to orbit';
        pushCommands();
      });
      plots();
      status.textContent = `model ready: ${info.nodes} nodes, ${info.springs} springs, ${info.muscles} muscles`;
      body.ready = '1';
      void boot();
      break;
    }
    case 'frame': {
      frames++;
      viewer.update(e.positions, e.muscleLines, e.activations);
      panel?.showActivity(e.activations);
      if (e.mode !== 'explore') {
        showFrame = e.frame;
        viewer.setMarkers(markerViews(e.frame));
        scrub.value = String(e.frame);
        $('frame-label').textContent = info ? `${e.frame + 1} / ${Number(scrub.max) + 1} · ${(e.frame / info.frame_rate_hz).toFixed(2)} s` : '';
        actPlot?.mark(e.frame);
        rmsPlot?.mark(e.frame);
        body.playFrame = String(e.frame);
        for (let i = frameWaiters.length - 1; i >= 0; i--) {
          if (frameWaiters[i].frame === e.frame && e.mode === 'playback') {
            frameWaiters[i].resolve();
            frameWaiters.splice(i, 1);
          }
        }
      } else if (tourStart !== null && panel) {
        const pose = demoAt((performance.now() - tourStart) / 1000);
        panel.set(pose.commands, pose.jawDeg);
        pushCommands();
        status.textContent = `tour: ${pose.label}`;
      }
      body.mode = e.mode;
      if (frames % 10 === 0 && info) {
        setReadout([
          ['mode', e.mode],
          ['worker', `${e.msPerFrame.toFixed(2)} ms per ${(1000 / info.frame_rate_hz).toFixed(1)} ms frame`],
          ['jaw', `${e.jawDeg.toFixed(1)}°`],
          ['substeps', `${info.substeps_per_frame} × ${(info.dt_s * 1000).toFixed(2)} ms`],
        ]);
      }
      body.frames = String(frames);
      // read by the end-to-end test: the right lip corner's height (landmark 61), in mm
      body.cornerY = (e.positions[61 * 3 + 1] * 1000).toFixed(3);
      send({ type: 'returnBuffer', positions: e.positions, muscleLines: e.muscleLines }, [e.positions.buffer, e.muscleLines.buffer]);
      break;
    }
    case 'imported': {
      const o = restoringOptions;
      restoringOptions = null;
      onImported(e.summaryJson, e.name, o);
      break;
    }
    case 'prepared':
      onPrepared(e.reportJson, e.targets, e.markers, e.frames, e.jaw);
      break;
    case 'demo':
      onDemo(e);
      break;
    case 'progress':
      onProgress(e);
      break;
    case 'inverted':
      onInverted(e);
      break;
    case 'stimulus':
      setTransport(e.frames);
      break;
    case 'positionsAt':
    case 'nodeTrajectories': {
      const id = (e as { id: number }).id;
      const w = waiters.get(id);
      waiters.delete(id);
      w?.(e);
      break;
    }
    case 'error':
      if (e.where === 'importFile') {
        pendingFile = null;
        pendingResume = null;
        showError('recording', e.message);
        open('sec-recording');
        status.textContent = rec ? `kept ${rec.name}` : prep?.demo ? 'kept the demo' : 'no recording loaded';
      } else if (e.where === 'prepare') {
        showError('prepare', e.message);
        pendingResume = null;
      } else showError(e.where, e.message);
      break;
  }
};
worker.onerror = (ev) => showError('worker', ev.message || 'the core worker failed to start');

async function boot() {
  const hash = location.hash;
  if (hash.startsWith('#s=') || hash.length > 1) {
    if (openLink(hash)) return;
  }
  const params = new URLSearchParams(location.search);
  if (params.has('still')) return;
  if (params.has('fresh') || !(await restoreWork())) startDemo();
}

send({ type: 'init', configJson: '{"version":1}' });
