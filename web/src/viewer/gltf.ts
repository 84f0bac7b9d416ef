// The face as an animated glTF 2.0 binary (.glb) that Blender, Unity and three.js open: the skin as one
// mesh whose shape at each frame is a morph target (a shape key in Blender) with a weights animation
// stepping through them at the data rate, the eyes, the upper teeth with the mouth's cavity, and the
// lower teeth (with the tongue) on a node turning and moving with the jaw; the photo texture and the
// lips' vertex colours when present. Written by three.js's GLTFExporter (the well-kept writer of the
// format; nothing here encodes glTF by hand).
import * as THREE from 'three';
import { GLTFExporter } from 'three/examples/jsm/exporters/GLTFExporter.js';
import type { FaceParts } from './viewer';

/** The replayed motion: every epidermal vertex per frame (m, the face's frame) and the jaw. */
export interface FaceMotion {
  /** frames × vertices × 3 */
  positions: Float64Array;
  /** per frame (rad) */
  jaw: Float64Array;
  /** protrusion then lateral shift per frame (m); null or empty when the jaw only turns */
  jawShift: Float64Array | null;
  rateHz: number;
}

/** A glTF carries one morph target per frame: at most this many (30 s at 60 Hz, ~25 MB). */
export const MAX_GLB_FRAMES = 1800;

/** Why `n` frames cannot go into one glTF, or null when they can. */
export function glbFramesProblem(n: number): string | null {
  if (n < 1) return 'nothing to export: invert first';
  if (n > MAX_GLB_FRAMES)
    return `${n} frames: a glTF export holds at most ${MAX_GLB_FRAMES} (one morph target each); set a shorter frame range`;
  return null;
}

/** The .glb's bytes. Throws (saying why) on a motion that does not fit the face or is too long. */
export async function faceGlb(parts: FaceParts, m: FaceMotion): Promise<ArrayBuffer> {
  const n = m.jaw.length;
  const vertices = parts.skin.geometry.getAttribute('position').count;
  const problem = glbFramesProblem(n);
  if (problem) throw new Error(problem);
  if (m.positions.length !== n * vertices * 3)
    throw new Error(`${m.positions.length / 3} positions for ${n} frames of ${vertices} vertices`);
  if (!(m.rateHz > 0)) throw new Error(`frame rate ${m.rateHz} Hz`);
  const root = new THREE.Group();
  root.name = 'facedyn';
  const skin = skinMesh(parts.skin, m.positions, n, vertices);
  const lower = parts.lower.clone();
  lower.name = 'lowerJaw';
  root.add(skin, parts.eyes.clone(), parts.upper.clone(), lower);
  const clip = new THREE.AnimationClip('speech', -1, [morphTrack(n, m.rateHz), ...jawTracks(parts, m)]);
  const out = await new GLTFExporter().parseAsync(root, { binary: true, animations: [clip] });
  if (!(out instanceof ArrayBuffer)) throw new Error('the glTF exporter gave no binary');
  return out;
}

/** The skin at frame 0, each frame its morph target (relative to frame 0). */
function skinMesh(live: THREE.Mesh, positions: Float64Array, n: number, vertices: number): THREE.Mesh {
  const g = new THREE.BufferGeometry();
  const index = live.geometry.getIndex();
  if (index) g.setIndex(index.clone());
  const base = Float32Array.from(positions.subarray(0, 3 * vertices));
  g.setAttribute('position', new THREE.BufferAttribute(base, 3));
  for (const name of ['color', 'uv']) {
    const a = live.geometry.getAttribute(name);
    if (a) g.setAttribute(name, (a as THREE.BufferAttribute).clone());
  }
  g.computeVertexNormals();
  const targets: THREE.BufferAttribute[] = [];
  for (let k = 0; k < n; k++) {
    const d = new Float32Array(3 * vertices);
    const o = 3 * vertices * k;
    for (let i = 0; i < 3 * vertices; i++) d[i] = positions[o + i] - base[i];
    targets.push(new THREE.BufferAttribute(d, 3));
  }
  g.morphAttributes.position = targets;
  g.morphTargetsRelative = true;
  const mesh = new THREE.Mesh(g, live.material);
  mesh.name = 'skin';
  mesh.updateMorphTargets();
  return mesh;
}

/** Frame k's target at weight 1 at time k / rate (linear between frames: the positions interpolated). */
function morphTrack(n: number, rateHz: number): THREE.KeyframeTrack {
  const times = Float32Array.from({ length: n }, (_, k) => k / rateHz);
  const w = new Float32Array(n * n);
  for (let k = 0; k < n; k++) w[k * n + k] = 1;
  return new THREE.NumberKeyframeTrack('skin.morphTargetInfluences', times, w);
}

/** The lower teeth's node: turned about the hinge by the jaw's angle and moved by its translation. */
function jawTracks(parts: FaceParts, m: FaceMotion): THREE.KeyframeTrack[] {
  const n = m.jaw.length;
  const times = Float32Array.from({ length: n }, (_, k) => k / m.rateHz);
  const q = new Float32Array(4 * n);
  const p = new Float32Array(3 * n);
  const quat = new THREE.Quaternion();
  const at = new THREE.Vector3();
  const { point, axis, protrusion } = parts.hinge;
  const shift = m.jawShift && m.jawShift.length === 2 * n ? m.jawShift : null;
  for (let k = 0; k < n; k++) {
    quat.setFromAxisAngle(axis, m.jaw[k]).toArray(q, 4 * k);
    at.copy(point);
    if (shift) at.addScaledVector(protrusion, shift[2 * k]).addScaledVector(axis, shift[2 * k + 1]);
    at.toArray(p, 3 * k);
  }
  return [
    new THREE.QuaternionKeyframeTrack('lowerJaw.quaternion', times, q),
    new THREE.VectorKeyframeTrack('lowerJaw.position', times, p),
  ];
}
