// What every panel uses: element lookup, the status line and error box, the `document.body.dataset`
// automation surface, the 3-D viewer, and the worker client (typed requests, replies by id, waits for a
// played frame). Nothing is looked up or created when it is imported: main.ts calls `createPage`
// before it creates the panels.
import { createViewer } from '../viewer/viewer';
import { el } from './dom';
import type { Msg } from '../worker/protocol';
import { CoreClient } from '../worker/client';

export const $ = <T extends HTMLElement = HTMLElement>(id: string) => document.getElementById(id) as T;
export const num = (id: string) => Number(($(id) as HTMLInputElement).value);
/** The status line and the automation surface (`document.body.dataset`), set by `createPage`. */
export let status: HTMLElement;
export let body: DOMStringMap;
let errorBox: HTMLElement;

export function showError(where: string, message: string) {
  errorBox.hidden = false;
  errorBox.textContent = `${where}: ${message}`;
  body.lastError = `${where}: ${message}`;
}
export function clearError() {
  errorBox.hidden = true;
}
export function openSection(id: string) {
  ($(id) as HTMLDetailsElement).open = true;
}
export function setReadout(rows: [string, string][]) {
  $('readout').replaceChildren(...rows.flatMap(([k, v]) => [el('dt', {}, k), el('dd', {}, v)]));
}

// ---- the viewer and the worker client, made by `createPage` too ----
export let viewer: ReturnType<typeof createViewer>;
export let worker: Worker;
export let client: CoreClient;
/** Creates the 3-D viewer and the core worker with its client: main.ts, once, before the panels. */
export function createPage() {
  status = $('status');
  body = document.body.dataset;
  errorBox = $('error');
  // the worker first: it fetches and compiles the wasm module while the page builds its view. No
  // shader warm-up: drawing specks while the worker builds the face (with every material, as the
  // embeddable player does) made the first frame's message arrive sooner but the face reach the screen
  // later in headless Chromium, 1.35 s against 1.24 s (medians of 8 fresh pages each, interleaved)
  worker = new Worker(new URL('../worker/core.worker.ts', import.meta.url), { type: 'module' });
  viewer = createViewer($('viewport'));
  client = new CoreClient(worker);
}
export type { Msg };
export const send = (r: Msg, transfer: Transferable[] = []) => client.send(r, transfer);

const frameWaiters: { frame: number; resolve: () => void }[] = [];

/** Resolves when frame `frame` has been shown in playback. */
export function waitFrame(frame: number): Promise<void> {
  return new Promise((resolve) => frameWaiters.push({ frame, resolve }));
}
/** Called with every playback frame shown. */
export function frameShown(frame: number) {
  for (let i = frameWaiters.length - 1; i >= 0; i--) {
    if (frameWaiters[i].frame === frame) {
      frameWaiters[i].resolve();
      frameWaiters.splice(i, 1);
    }
  }
}
