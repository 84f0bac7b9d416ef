// The 3-D view: the epidermis as a shaded, smooth-normal mesh and the muscles as coloured lines, the
// markers over it, the eyes and teeth; the scene is made by `stage.ts`, the eyes and teeth by
// `anatomy.ts`.
import * as THREE from 'three';
import { buildEyes, buildTeeth } from './anatomy';
import { createStage, type Stage } from './stage';
import { warmUp } from './warm-up';

/** A marker shown over the face: its measured position, the node it is compared with, its role. */
export interface MarkerView {
  /** measured position (m), or null when missing in this frame */
  p: [number, number, number] | null;
  /** epidermal node it corresponds to, or −1 */
  node: number;
  role: 'tracked' | 'held-out' | 'head' | 'unused';
  selected: boolean;
}

/** The face's parts as the view holds them (live objects: an export clones what it changes). */
export interface FaceParts {
  skin: THREE.Mesh;
  eyes: THREE.Object3D;
  /** the upper teeth and the mouth's cavity */
  upper: THREE.Object3D;
  /** the lower teeth and the tongue, on a node at the hinge */
  lower: THREE.Object3D;
  /** the jaw's hinge: a point, the unit axis, the unit protrusion direction (m) */
  hinge: { point: THREE.Vector3; axis: THREE.Vector3; protrusion: THREE.Vector3 };
}

export interface Viewer {
  setMesh(triangles: Uint32Array, vertexCount: number, segmentOwners: Uint32Array, muscleControls: number[]): void;
  update(positions: Float32Array, muscleLines: Float32Array, activations: Float64Array): void;
  setMusclesVisible(v: boolean): void;
  /** Markers over the face with error lines to their nodes (drawn with the last positions). */
  setMarkers(markers: MarkerView[]): void;
  setMarkersVisible(v: boolean): void;
  /** 'face': the shaded skin; 'points': white dots on black (a point-light display). */
  setMode(m: 'face' | 'points'): void;
  /** The background colour (`#rrggbb`; null: the mode's own, dark grey or black) and the point-light
   * dots' size (pixels). */
  setLook(look: { background: string | null; dotPx: number }): void;
  /** The epidermal nodes drawn as point-light dots (null: all). */
  setDotNodes(nodes: Uint32Array | null): void;
  /** The eyeballs, 7 numbers each (centre xyz, radius, gaze xyz; metres); empty: none. */
  setEyes(eyes: Float64Array): void;
  /** The teeth behind the lips of the face at rest (`rest`: epidermal positions), the lower row turning
   * with the jaw about `hinge` (a point, the unit axis, then the unit protrusion direction). */
  setTeeth(rest: Float32Array, hinge: Float64Array): void;
  /** The jaw angle (rad) and translation (protrusion, lateral shift; m) the lower teeth follow. */
  setJaw(rad: number, shift?: [number, number]): void;
  /** The head's pose (unit quaternion x y z w, translation m) applied to the face and all that rides
   * with it; null: at rest. Drawn with the next update. */
  setHeadPose(pose: ArrayLike<number> | null): void;
  /** Renders the scene as the view shows it into an offscreen canvas of `w` × `h` pixels (a renderer of
   * its own, no multisampling: the frame-exact export encodes it) and returns that canvas. */
  renderOffscreen(w: number, h: number): OffscreenCanvas | HTMLCanvasElement;
  /** The skin textured from a photo (`image`, with `uv`: 2 per epidermal vertex, 0…1, v up), or
   * untextured (null). */
  setTexture(image: HTMLCanvasElement | null, uv: Float32Array | null): void;
  /** While paused the view is not redrawn (an export renders offscreen only). */
  pauseScreen(on: boolean): void;
  /** Called with the nearest epidermal vertex when the face is clicked (not dragged). */
  onPick(cb: (vertex: number) => void): void;
  /** Called with a marker's index when it is clicked (within 8 px on screen) while no marker is
   * selected; with one selected, clicks go to the face (to set its node). */
  onMarkerPick(cb: (marker: number) => void): void;
  /** The face's parts, for an export (`gltf.ts`). */
  parts(): FaceParts;
  canvas: HTMLCanvasElement;
  /** Compiles and draws once every material the first frame uses (`warm-up.ts`), while the engine is
   * built; later calls do nothing. */
  warmUp(): void;
  dispose(): void;
}

const ROLE_COLOR: Record<MarkerView['role'], number> = {
  tracked: 0x4fd1ff,
  'held-out': 0xffd24f,
  head: 0xb07cff,
  unused: 0x7d8790,
};

const SKIN = 0xd9a48a;
const LIP = 0xb0605c;
/** The lips' rings of MediaPipe's face mesh, outside in: the vermilion border (half tinted), then the
 * semi-outer, semi-inner and inner rings (the red of the lips). */
const LIP_BORDER = [61, 146, 91, 181, 84, 17, 314, 405, 321, 375, 291, 409, 270, 269, 267, 0, 37, 39, 40, 185];
const LIP_RED = [
  76, 77, 90, 180, 85, 16, 315, 404, 320, 307, 306, 408, 304, 303, 302, 11, 72, 73, 74, 184, 62, 96, 89, 179, 86, 15,
  316, 403, 319, 325, 292, 407, 272, 271, 268, 12, 38, 41, 42, 183, 78, 95, 88, 178, 87, 14, 317, 402, 318, 324, 308,
  415, 310, 311, 312, 13, 82, 81, 80, 191,
];

/** Per-vertex colours of the skin (linear RGB, 3 per vertex): skin, the lips tinted (on a face with
 * MediaPipe's 468 vertex ids). */
export function skinColors(vertexCount: number): Float32Array {
  const out = new Float32Array(vertexCount * 3);
  const skin = new THREE.Color(SKIN);
  const lip = new THREE.Color(LIP);
  const c = new THREE.Color();
  for (let v = 0; v < vertexCount; v++) out.set([skin.r, skin.g, skin.b], 3 * v);
  if (vertexCount >= 468) {
    for (const [ids, t] of [
      [LIP_BORDER, 0.5],
      [LIP_RED, 1],
    ] as const) {
      c.copy(skin).lerp(lip, t);
      for (const v of ids) out.set([c.r, c.g, c.b], 3 * v);
    }
  }
  return out;
}

/** Blue (inactive) → orange → red (full activity). */
export function activationColor(a: number, out: THREE.Color): THREE.Color {
  const t = Math.max(0, Math.min(1, a));
  return out.setRGB(0.25 + 0.75 * t, 0.45 + 0.1 * t - 0.35 * t * t, 0.9 - 0.8 * t);
}

/** What the view holds beside its scene. */
interface ViewState {
  markers: MarkerView[];
  markersVisible: boolean;
  pickCb: ((v: number) => void) | null;
  markerPickCb: ((k: number) => void) | null;
  vertexCount: number;
  /** each muscle-line segment's muscle, and each muscle's control */
  owners: Uint32Array;
  controlOf: number[];
  screenPaused: boolean;
  look: { background: string | null; mode: 'face' | 'points' };
  /** a colour to compute in */
  tmp: THREE.Color;
  /** the mesh has had positions since `setMesh` (until then nothing is drawn) */
  positioned: boolean;
  /** the first frame's shaders compiled and drawn (`warmUp`) */
  warmed: boolean;
  /** the export's renderer, canvas and camera, kept while its size is asked for */
  off: {
    renderer: THREE.WebGLRenderer;
    canvas: OffscreenCanvas | HTMLCanvasElement;
    camera: THREE.PerspectiveCamera;
  } | null;
}

/** Draws the scene — nothing before the mesh has its first positions (a first draw without normals would
 * make three.js compile, and keep, a flat-shading program for the skin; a draw of the mesh before them,
 * as the eyes and teeth are placed, is a face collapsed to a point that the first frame redraws) or while
 * the screen is paused. */
function render(s: Stage, st: ViewState) {
  if (!s.geometry.index || !st.positioned || st.screenPaused) return;
  s.renderer.render(s.scene, s.camera);
}

/** The markers as coloured points, and lines from the tracked and held-out ones to their nodes. */
function drawMarkers(s: Stage, st: ViewState) {
  if (!st.markersVisible) return;
  const pos = s.geometry.getAttribute('position') as THREE.BufferAttribute | undefined;
  const shown = st.markers.filter((m) => m.p !== null);
  const mp = new Float32Array(shown.length * 3);
  const mc = new Float32Array(shown.length * 3);
  const el: number[] = [];
  shown.forEach((m, i) => {
    mp.set(m.p!, 3 * i);
    const c = st.tmp.setHex(m.selected ? 0xffffff : ROLE_COLOR[m.role]);
    mc.set([c.r, c.g, c.b], 3 * i);
    if (
      pos &&
      m.node >= 0 &&
      m.node < st.vertexCount &&
      (m.role === 'tracked' || m.role === 'held-out' || m.selected)
    ) {
      el.push(...m.p!, pos.getX(m.node), pos.getY(m.node), pos.getZ(m.node));
    }
  });
  s.markerGeom.setAttribute('position', new THREE.BufferAttribute(mp, 3));
  s.markerGeom.setAttribute('color', new THREE.BufferAttribute(mc, 3));
  s.errGeom.setAttribute('position', new THREE.BufferAttribute(new Float32Array(el), 3));
}

/** The marker drawn nearest the click at (x, y) on screen, within 8 px; −1: none. */
function markerAt(s: Stage, st: ViewState, r: DOMRect, x: number, y: number): number {
  let bestK = -1;
  let bestPx = 8;
  const v = new THREE.Vector3();
  st.markers.forEach((m, k) => {
    if (!m.p) return;
    v.set(m.p[0], m.p[1], m.p[2]).applyMatrix4(s.head.matrixWorld).project(s.camera);
    const px = Math.hypot(((v.x + 1) / 2) * r.width + r.left - x, ((1 - v.y) / 2) * r.height + r.top - y);
    if (v.z < 1 && px < bestPx) [bestK, bestPx] = [k, px];
  });
  return bestK;
}

/** The skin's vertex nearest the point of the hit triangle under (x, y) on screen; −1: none. */
function vertexAt(s: Stage, r: DOMRect, x: number, y: number): number {
  const ray = new THREE.Raycaster();
  ray.setFromCamera(new THREE.Vector2(((x - r.left) / r.width) * 2 - 1, -((y - r.top) / r.height) * 2 + 1), s.camera);
  const hit = ray.intersectObject(s.mesh, false)[0];
  if (!hit || !hit.face) return -1;
  const pos = s.geometry.getAttribute('position') as THREE.BufferAttribute;
  let best = -1;
  let bd = Infinity;
  for (const v of [hit.face.a, hit.face.b, hit.face.c]) {
    const d = hit.point.distanceToSquared(new THREE.Vector3(pos.getX(v), pos.getY(v), pos.getZ(v)));
    if (d < bd) {
      bd = d;
      best = v;
    }
  }
  return best;
}

/** Picking: a click (not a drag) on a marker (while none is selected) picks it, else on the skin the
 * nearest vertex of the hit triangle. */
function bindPicking(s: Stage, st: ViewState) {
  const canvas = s.renderer.domElement;
  let down: { x: number; y: number } | null = null;
  canvas.addEventListener('pointerdown', (e) => (down = { x: e.clientX, y: e.clientY }));
  canvas.addEventListener('pointerup', (e) => {
    if (!down || Math.hypot(e.clientX - down.x, e.clientY - down.y) > 4 || !s.geometry.index) return;
    const r = canvas.getBoundingClientRect();
    if (st.markerPickCb && st.markersVisible && !st.markers.some((m) => m.selected)) {
      const k = markerAt(s, st, r, e.clientX, e.clientY);
      if (k >= 0) return st.markerPickCb(k);
    }
    if (!st.pickCb) return;
    const v = vertexAt(s, r, e.clientX, e.clientY);
    if (v >= 0) st.pickCb(v);
  });
}

/** The face's buffers for `positions` of the skin and the muscle lines coloured by their activation. */
function updateFace(
  s: Stage,
  st: ViewState,
  positions: Float32Array,
  muscleLines: Float32Array,
  activations: Float64Array,
) {
  const pos = s.geometry.getAttribute('position') as THREE.BufferAttribute;
  (pos.array as Float32Array).set(positions);
  pos.needsUpdate = true;
  st.positioned = true;
  s.geometry.computeVertexNormals();
  s.geometry.computeBoundingSphere();
  const lp = s.lineGeom.getAttribute('position') as THREE.BufferAttribute;
  (lp.array as Float32Array).set(muscleLines);
  lp.needsUpdate = true;
  const lc = s.lineGeom.getAttribute('color') as THREE.BufferAttribute;
  const col = lc.array as Float32Array;
  for (let k = 0; k < st.owners.length; k++) {
    const c = activationColor(activations[st.controlOf[st.owners[k]]] ?? 0, st.tmp);
    for (let e = 0; e < 2; e++) {
      col[6 * k + 3 * e] = c.r;
      col[6 * k + 3 * e + 1] = c.g;
      col[6 * k + 3 * e + 2] = c.b;
    }
  }
  lc.needsUpdate = true;
}

/** The scene as the view shows it, into an offscreen canvas of `w` × `h` (a renderer of its own, kept
 * while the size stays). */
function renderOffscreen(s: Stage, st: ViewState, w: number, h: number) {
  if (!st.off || st.off.canvas.width !== w || st.off.canvas.height !== h) {
    st.off?.renderer.dispose();
    // an OffscreenCanvas where there is one: it is never composited into the page
    const canvas =
      typeof OffscreenCanvas !== 'undefined'
        ? new OffscreenCanvas(w, h)
        : Object.assign(document.createElement('canvas'), { width: w, height: h });
    const r = new THREE.WebGLRenderer({ canvas, antialias: false });
    r.setPixelRatio(1);
    r.setSize(w, h, false);
    st.off = { renderer: r, canvas, camera: s.camera.clone() };
  }
  st.off.camera.copy(s.camera);
  st.off.camera.aspect = w / h;
  st.off.camera.updateProjectionMatrix();
  st.off.renderer.render(s.scene, st.off.camera);
  return st.off.canvas;
}

/** The skin textured from a photo (`image` with its `uv`), or untextured. */
function setTexture(s: Stage, st: ViewState, image: HTMLCanvasElement | null, uv: Float32Array | null) {
  s.skin.map?.dispose();
  if (image && uv && uv.length === 2 * st.vertexCount) {
    const tex = new THREE.CanvasTexture(image);
    tex.colorSpace = THREE.SRGBColorSpace;
    s.geometry.setAttribute('uv', new THREE.BufferAttribute(uv, 2));
    s.skin.map = tex;
    // the photo's own colours: no tint on top
    s.skin.vertexColors = false;
  } else {
    s.skin.map = null;
    s.skin.vertexColors = true;
    s.geometry.deleteAttribute('uv');
  }
  s.skin.needsUpdate = true;
}

/** What the face shows: its mesh and motion, the markers, the eyes, teeth, jaw and head's pose. */
function faceApi(s: Stage, st: ViewState, draw: () => void) {
  return {
    setMesh(triangles: Uint32Array, vertexCount: number, segmentOwners: Uint32Array, muscleControls: number[]) {
      st.vertexCount = vertexCount;
      st.positioned = false;
      s.geometry.setIndex(new THREE.BufferAttribute(Uint32Array.from(triangles), 1));
      s.geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(vertexCount * 3), 3));
      s.geometry.setAttribute('normal', new THREE.BufferAttribute(new Float32Array(vertexCount * 3), 3));
      s.geometry.setAttribute('color', new THREE.BufferAttribute(skinColors(vertexCount), 3));
      s.skin.needsUpdate = true;
      st.owners = Uint32Array.from(segmentOwners);
      st.controlOf = muscleControls;
      s.lineGeom.setAttribute('position', new THREE.BufferAttribute(new Float32Array(st.owners.length * 6), 3));
      s.lineGeom.setAttribute('color', new THREE.BufferAttribute(new Float32Array(st.owners.length * 6), 3));
      s.dotGeom.setAttribute('position', s.geometry.getAttribute('position'));
    },
    update(positions: Float32Array, muscleLines: Float32Array, activations: Float64Array) {
      updateFace(s, st, positions, muscleLines, activations);
      drawMarkers(s, st);
      draw();
    },
    setMarkers(m: MarkerView[]) {
      st.markers = m;
      drawMarkers(s, st);
      draw();
    },
    setEyes(e: Float64Array) {
      buildEyes(s, e);
      draw();
    },
    setTeeth(rest: Float32Array, hinge: Float64Array) {
      buildTeeth(s, rest, hinge);
      draw();
    },
    setJaw(rad: number, shift?: [number, number]) {
      s.lowerPivot.quaternion.setFromAxisAngle(s.hinge.axis, rad);
      // the mandible's translation moves the pivot (the row rides on it)
      const [p, l] = shift && Number.isFinite(shift[0]) && Number.isFinite(shift[1]) ? shift : [0, 0];
      s.lowerPivot.position.copy(s.hinge.point).addScaledVector(s.hinge.protrusion, p).addScaledVector(s.hinge.axis, l);
    },
    setHeadPose(p: ArrayLike<number> | null) {
      if (p && p.length >= 7 && Array.from(p).every(Number.isFinite)) {
        s.head.quaternion.set(p[0], p[1], p[2], p[3]).normalize();
        s.head.position.set(p[4], p[5], p[6]);
      } else {
        s.head.quaternion.identity();
        s.head.position.set(0, 0, 0);
      }
      s.head.updateMatrixWorld();
    },
    setTexture(image: HTMLCanvasElement | null, uv: Float32Array | null) {
      setTexture(s, st, image, uv);
      draw();
    },
    parts: (): FaceParts => ({
      skin: s.mesh,
      eyes: s.eyes,
      upper: s.upperTeeth,
      lower: s.lowerPivot,
      hinge: { point: s.hinge.point.clone(), axis: s.hinge.axis.clone(), protrusion: s.hinge.protrusion.clone() },
    }),
  };
}

/** How the face is shown: the mode and look, what is visible, picking, the screen and the export. */
function viewApi(s: Stage, st: ViewState, draw: () => void) {
  const background = () => new THREE.Color(st.look.background ?? (st.look.mode === 'points' ? 0x000000 : 0x101418));
  return {
    setMarkersVisible(v: boolean) {
      st.markersVisible = v;
      s.markerPts.visible = v;
      s.errLines.visible = v;
      draw();
    },
    setMusclesVisible(v: boolean) {
      s.lines.visible = v;
      draw();
    },
    setMode(m: 'face' | 'points') {
      const points = m === 'points';
      st.look.mode = m;
      s.mesh.visible = !points;
      s.eyes.visible = !points;
      s.upperTeeth.visible = s.lowerPivot.visible = !points;
      s.dots.visible = points;
      s.scene.background = background();
      if (points) s.lines.visible = false;
      draw();
    },
    setDotNodes(nodes: Uint32Array | null) {
      s.dotGeom.setIndex(nodes ? new THREE.BufferAttribute(nodes, 1) : null);
      draw();
    },
    setLook(l: { background: string | null; dotPx: number }) {
      st.look.background = l.background;
      s.dotMaterial.size = Math.max(1, Math.min(20, l.dotPx));
      s.scene.background = background();
      draw();
    },
    onPick(cb: (vertex: number) => void) {
      st.pickCb = cb;
    },
    onMarkerPick(cb: (marker: number) => void) {
      st.markerPickCb = cb;
    },
    canvas: s.renderer.domElement,
    renderOffscreen: (w: number, h: number) => renderOffscreen(s, st, w, h),
    pauseScreen(on: boolean) {
      st.screenPaused = on;
      if (!on) draw();
    },
  };
}

export function createViewer(host: HTMLElement): Viewer {
  const st: ViewState = {
    markers: [],
    markersVisible: true,
    pickCb: null,
    markerPickCb: null,
    vertexCount: 0,
    owners: new Uint32Array(0),
    controlOf: [],
    screenPaused: false,
    look: { background: null, mode: 'face' },
    tmp: new THREE.Color(),
    positioned: false,
    warmed: false,
    off: null,
  };
  const s = createStage(host, () => draw());
  const draw = () => render(s, st);
  const resize = () => {
    const w = host.clientWidth || 640;
    const h = host.clientHeight || 480;
    s.renderer.setSize(w, h, false);
    s.camera.aspect = w / h;
    s.camera.updateProjectionMatrix();
    draw();
  };
  bindPicking(s, st);
  const ro = new ResizeObserver(resize);
  ro.observe(host);
  resize();
  return {
    ...faceApi(s, st, draw),
    ...viewApi(s, st, draw),
    warmUp() {
      // once: later builds (another muscle set) reuse the programs, and the clear would blank a face shown
      if (st.warmed) return;
      st.warmed = true;
      warmUp(s);
    },
    dispose() {
      st.off?.renderer.dispose();
      ro.disconnect();
      s.controls.dispose();
      s.renderer.dispose();
    },
  };
}
