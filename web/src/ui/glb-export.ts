// 5 · Results, "glTF": the replayed face as an animated .glb (viewer/gltf.ts) — what is shown: the
// talker's face or the default one, at the command scale set. The exporter is loaded when first asked
// for, so that the first view does not wait for it.
import type { App } from '../app/app';
import { body, client, showError, status, viewer, $ } from '../page/page';
import { download } from '../page/dom';
import { baseName } from '../app/derived';

async function exportGlb(app: App) {
  const result = app.steps.get('inversion');
  const info = app.engine.get()?.info;
  if (!result?.done || !result.jaw || !info) return showError('export', 'nothing to export: invert first');
  try {
    const { faceGlb, glbFramesProblem } = await import('../viewer/gltf');
    const n = result.jaw.length;
    // refused before the worker replays every vertex of every frame
    const problem = glbFramesProblem(n);
    if (problem) throw new Error(problem);
    status.textContent = `exporting ${n} frames as glTF…`;
    const nodes = Array.from({ length: info.nodes_per_layer }, (_, v) => v);
    const e = await client.request({ type: 'nodeTrajectories', nodes, id: 0 }, 'nodeTrajectories');
    const bytes = await faceGlb(viewer.parts(), {
      positions: e.data,
      jaw: result.jaw,
      jawShift: result.jawShift ?? null,
      rateHz: info.frame_rate_hz,
    });
    download(`${baseName(app)}-face.glb`, bytes, 'model/gltf-binary');
    body.glbBytes = String(bytes.byteLength);
    status.textContent = `glTF written: ${n} frames, ${(bytes.byteLength / 2 ** 20).toFixed(1)} MB`;
  } catch (err) {
    showError('export', err instanceof Error ? err.message : String(err));
  }
}

/** Wires 5 · Results' glTF export (main.ts calls it once). */
export function createGlbExport(app: App) {
  $('export-glb').addEventListener('click', () => void exportGlb(app));
}
