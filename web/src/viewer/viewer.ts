// The 3-D view: the epidermis as a shaded, smooth-normal mesh and the muscles as coloured lines.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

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

export function createViewer(host: HTMLElement): Viewer {
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
  host.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x101418);
  const camera = new THREE.PerspectiveCamera(30, 1, 0.005, 5);
  camera.position.set(0.09, 0.0, 0.42);
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.target.set(0, -0.01, 0.02);
  controls.enableDamping = false;
  controls.addEventListener('change', () => render());
  scene.add(new THREE.HemisphereLight(0xfff4e8, 0x202830, 1.2));
  const key = new THREE.DirectionalLight(0xffffff, 2.0);
  key.position.set(0.3, 0.4, 0.6);
  scene.add(key);
  const fill = new THREE.DirectionalLight(0xb0c8ff, 0.6);
  fill.position.set(-0.5, -0.1, 0.3);
  scene.add(fill);

  // the face and all that rides with it (eyes, teeth, muscles, markers, dots), moved by the head's own
  // motion when a stimulus re-applies it
  const head = new THREE.Group();
  scene.add(head);
  const geometry = new THREE.BufferGeometry();
  // the skin's colour per vertex (the lips tinted), times the material's white
  const skin = new THREE.MeshStandardMaterial({
    color: 0xffffff,
    vertexColors: true,
    roughness: 0.65,
    metalness: 0.0,
    side: THREE.DoubleSide,
  });
  const mesh = new THREE.Mesh(geometry, skin);
  head.add(mesh);
  const lineGeom = new THREE.BufferGeometry();
  const lines = new THREE.LineSegments(
    lineGeom,
    new THREE.LineBasicMaterial({ vertexColors: true, depthTest: false, transparent: true, opacity: 0.9 }),
  );
  lines.renderOrder = 1;
  // the lines' bounding sphere would be computed once from the zero-filled buffers: never cull them
  lines.frustumCulled = false;
  head.add(lines);
  // markers (spheres as points), error lines, and the point-light dots
  const markerGeom = new THREE.BufferGeometry();
  const markerPts = new THREE.Points(
    markerGeom,
    new THREE.PointsMaterial({ size: 7, sizeAttenuation: false, vertexColors: true, depthTest: false }),
  );
  markerPts.renderOrder = 2;
  markerPts.frustumCulled = false;
  head.add(markerPts);
  const errGeom = new THREE.BufferGeometry();
  const errLines = new THREE.LineSegments(errGeom, new THREE.LineBasicMaterial({ color: 0xff5050, depthTest: false }));
  errLines.renderOrder = 2;
  errLines.frustumCulled = false;
  head.add(errLines);
  const dotGeom = new THREE.BufferGeometry();
  const dotMaterial = new THREE.PointsMaterial({ size: 4, sizeAttenuation: false, color: 0xffffff });
  const dots = new THREE.Points(dotGeom, dotMaterial);
  const look = { background: null as string | null, mode: 'face' as 'face' | 'points' };
  const background = () => new THREE.Color(look.background ?? (look.mode === 'points' ? 0x000000 : 0x101418));
  dots.visible = false;
  dots.frustumCulled = false;
  head.add(dots);
  // the eyeballs: a white globe, an iris and a pupil facing the gaze (drawn behind the lids' skin)
  const eyes = new THREE.Group();
  head.add(eyes);
  const sclera = new THREE.MeshStandardMaterial({ color: 0xf2eee8, roughness: 0.35 });
  const iris = new THREE.MeshStandardMaterial({ color: 0x5a7a8c, roughness: 0.5, side: THREE.DoubleSide });
  const pupil = new THREE.MeshBasicMaterial({ color: 0x080808, side: THREE.DoubleSide });
  // the teeth: an upper row on the skull and a lower row on the mandible (its group turns about the hinge)
  const enamel = new THREE.MeshStandardMaterial({ color: 0xece6d6, roughness: 0.45, side: THREE.DoubleSide });
  // the cavity's inner wall only: what lies inside it (the tongue) shows in front of its far side
  const cavityMaterial = new THREE.MeshBasicMaterial({ color: 0x1c0f10, side: THREE.BackSide });
  const tongueMaterial = new THREE.MeshStandardMaterial({ color: 0xa8524f, roughness: 0.55 });
  const upperTeeth = new THREE.Group();
  const lowerPivot = new THREE.Group();
  const lowerTeeth = new THREE.Group();
  lowerPivot.add(lowerTeeth);
  head.add(upperTeeth, lowerPivot);
  const hingeAxis = new THREE.Vector3(1, 0, 0);
  const hingePoint = new THREE.Vector3();
  const protrusionDir = new THREE.Vector3(0, 0, 1);
  let markers: MarkerView[] = [];
  let markersVisible = true;
  let pickCb: ((v: number) => void) | null = null;
  let markerPickCb: ((k: number) => void) | null = null;
  let vertexCount = 0;
  let owners = new Uint32Array(0);
  let controlOf: number[] = [];
  const tmp = new THREE.Color();

  function resize() {
    const w = host.clientWidth || 640;
    const h = host.clientHeight || 480;
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    render();
  }
  let screenPaused = false;
  let off: {
    renderer: THREE.WebGLRenderer;
    canvas: OffscreenCanvas | HTMLCanvasElement;
    camera: THREE.PerspectiveCamera;
  } | null = null;
  function render() {
    // Nothing is drawn before the mesh exists: a first draw without normals would make three.js
    // compile (and keep) a flat-shading program for the skin.
    if (!geometry.index || screenPaused) return;
    renderer.render(scene, camera);
  }
  function drawMarkers() {
    if (!markersVisible) return;
    const pos = geometry.getAttribute('position') as THREE.BufferAttribute | undefined;
    const shown = markers.filter((m) => m.p !== null);
    const mp = new Float32Array(shown.length * 3);
    const mc = new Float32Array(shown.length * 3);
    const el: number[] = [];
    shown.forEach((m, i) => {
      mp.set(m.p!, 3 * i);
      tmp.setHex(m.selected ? 0xffffff : ROLE_COLOR[m.role]);
      mc.set([tmp.r, tmp.g, tmp.b], 3 * i);
      if (pos && m.node >= 0 && m.node < vertexCount && (m.role === 'tracked' || m.role === 'held-out' || m.selected)) {
        el.push(...m.p!, pos.getX(m.node), pos.getY(m.node), pos.getZ(m.node));
      }
    });
    markerGeom.setAttribute('position', new THREE.BufferAttribute(mp, 3));
    markerGeom.setAttribute('color', new THREE.BufferAttribute(mc, 3));
    errGeom.setAttribute('position', new THREE.BufferAttribute(new Float32Array(el), 3));
  }
  // Picking: a click (not a drag) on the skin → the nearest vertex of the hit triangle.
  const ray = new THREE.Raycaster();
  let down: { x: number; y: number } | null = null;
  renderer.domElement.addEventListener('pointerdown', (e) => (down = { x: e.clientX, y: e.clientY }));
  renderer.domElement.addEventListener('pointerup', (e) => {
    if (!down || Math.hypot(e.clientX - down.x, e.clientY - down.y) > 4 || !geometry.index) return;
    const r = renderer.domElement.getBoundingClientRect();
    if (markerPickCb && markersVisible && !markers.some((m) => m.selected)) {
      // the marker drawn nearest the click, if within 8 px
      let bestK = -1;
      let bestPx = 8;
      const v = new THREE.Vector3();
      markers.forEach((m, k) => {
        if (!m.p) return;
        v.set(m.p[0], m.p[1], m.p[2]).applyMatrix4(head.matrixWorld).project(camera);
        const px = Math.hypot(
          ((v.x + 1) / 2) * r.width + r.left - e.clientX,
          ((1 - v.y) / 2) * r.height + r.top - e.clientY,
        );
        if (v.z < 1 && px < bestPx) [bestK, bestPx] = [k, px];
      });
      if (bestK >= 0) return markerPickCb(bestK);
    }
    if (!pickCb) return;
    ray.setFromCamera(
      new THREE.Vector2(((e.clientX - r.left) / r.width) * 2 - 1, -((e.clientY - r.top) / r.height) * 2 + 1),
      camera,
    );
    const hit = ray.intersectObject(mesh, false)[0];
    if (!hit || !hit.face) return;
    const pos = geometry.getAttribute('position') as THREE.BufferAttribute;
    let best = -1;
    let bd = Infinity;
    for (const v of [hit.face.a, hit.face.b, hit.face.c]) {
      const d = hit.point.distanceToSquared(new THREE.Vector3(pos.getX(v), pos.getY(v), pos.getZ(v)));
      if (d < bd) {
        bd = d;
        best = v;
      }
    }
    if (best >= 0) pickCb(best);
  });
  const ro = new ResizeObserver(resize);
  ro.observe(host);
  resize();

  return {
    setMesh(triangles, vertexCount_, segmentOwners, muscleControls) {
      vertexCount = vertexCount_;
      geometry.setIndex(new THREE.BufferAttribute(Uint32Array.from(triangles), 1));
      geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(vertexCount * 3), 3));
      geometry.setAttribute('normal', new THREE.BufferAttribute(new Float32Array(vertexCount * 3), 3));
      geometry.setAttribute('color', new THREE.BufferAttribute(skinColors(vertexCount), 3));
      skin.needsUpdate = true;
      owners = Uint32Array.from(segmentOwners);
      controlOf = muscleControls;
      lineGeom.setAttribute('position', new THREE.BufferAttribute(new Float32Array(owners.length * 6), 3));
      lineGeom.setAttribute('color', new THREE.BufferAttribute(new Float32Array(owners.length * 6), 3));
      dotGeom.setAttribute('position', geometry.getAttribute('position'));
    },
    update(positions, muscleLines, activations) {
      const pos = geometry.getAttribute('position') as THREE.BufferAttribute;
      (pos.array as Float32Array).set(positions);
      pos.needsUpdate = true;
      geometry.computeVertexNormals();
      geometry.computeBoundingSphere();
      const lp = lineGeom.getAttribute('position') as THREE.BufferAttribute;
      (lp.array as Float32Array).set(muscleLines);
      lp.needsUpdate = true;
      const lc = lineGeom.getAttribute('color') as THREE.BufferAttribute;
      const col = lc.array as Float32Array;
      for (let s = 0; s < owners.length; s++) {
        activationColor(activations[controlOf[owners[s]]] ?? 0, tmp);
        for (let e = 0; e < 2; e++) {
          col[6 * s + 3 * e] = tmp.r;
          col[6 * s + 3 * e + 1] = tmp.g;
          col[6 * s + 3 * e + 2] = tmp.b;
        }
      }
      lc.needsUpdate = true;
      drawMarkers();
      render();
    },
    setMarkers(m) {
      markers = m;
      drawMarkers();
      render();
    },
    setMarkersVisible(v) {
      markersVisible = v;
      markerPts.visible = v;
      errLines.visible = v;
      render();
    },
    setMode(m) {
      const points = m === 'points';
      look.mode = m;
      mesh.visible = !points;
      eyes.visible = !points;
      upperTeeth.visible = lowerPivot.visible = !points;
      dots.visible = points;
      scene.background = background();
      if (points) lines.visible = false;
      render();
    },
    setEyes(e) {
      eyes.children.forEach((c) => (c as THREE.Mesh).geometry?.dispose());
      eyes.clear();
      for (let k = 0; k + 7 <= e.length; k += 7) {
        const c = new THREE.Vector3(e[k], e[k + 1], e[k + 2]);
        const r = e[k + 3];
        const g = new THREE.Vector3(e[k + 4], e[k + 5], e[k + 6]).normalize();
        const ball = new THREE.Mesh(new THREE.SphereGeometry(r, 32, 24), sclera);
        ball.position.copy(c);
        eyes.add(ball);
        // the iris (a 5.8 mm radius disc) and the pupil (1.8 mm) on the globe's front, facing the gaze
        for (const [radius, mat, lift] of [
          [0.0058, iris, 0.00005],
          [0.0018, pupil, 0.0001],
        ] as const) {
          const h = Math.sqrt(Math.max(0, r * r - radius * radius));
          const disc = new THREE.Mesh(new THREE.CircleGeometry(radius, 32), mat);
          disc.position.copy(c).addScaledVector(g, h + lift + (r - h));
          disc.lookAt(disc.position.clone().add(g));
          eyes.add(disc);
        }
      }
      render();
    },
    setTeeth(rest, hinge) {
      for (const g of [upperTeeth, lowerTeeth]) {
        g.children.forEach((c) => (c as THREE.Mesh).geometry?.dispose());
        g.clear();
      }
      const p = (v: number) => new THREE.Vector3(rest[3 * v], rest[3 * v + 1], rest[3 * v + 2]);
      // the inner lip lines (MediaPipe), corner to corner without the corners themselves
      const UPPER = [191, 80, 81, 82, 13, 312, 311, 310, 415];
      const LOWER = [95, 88, 178, 87, 14, 317, 402, 318, 324];
      const row = (ids: number[], up: boolean) => {
        const g = new THREE.Group();
        const edgeY = p(up ? 13 : 14).y;
        for (let k = 0; k < ids.length; k++) {
          const a = p(ids[k]);
          // one tooth per lip point, just behind the lip's inner edge: the upper row's edge 4 mm below the
          // upper lip's inner line (the incisal display of a relaxed mouth; at rest the rows meet), the
          // lower row's 1.5 mm above the lower lip's, 9 mm tall into the lip, narrower toward the back
          const w = k === 0 || k === ids.length - 1 ? 0.0045 : 0.0055;
          const geom = new THREE.BoxGeometry(w * 0.92, 0.009, 0.004);
          const tooth = new THREE.Mesh(geom, enamel);
          const y = up ? edgeY - 0.004 + 0.0045 : edgeY + 0.0015 - 0.0045;
          tooth.position.set(a.x * 0.9, y, a.z - 0.0045 - 0.002 * Math.abs(k - (ids.length - 1) / 2));
          // turned with the arch: face the outward direction in the horizontal plane
          const side =
            ids[Math.min(ids.length - 1, k + 1)] === ids[k]
              ? 0
              : Math.atan2(
                  p(ids[Math.min(ids.length - 1, k + 1)]).z - p(ids[Math.max(0, k - 1)]).z,
                  p(ids[Math.min(ids.length - 1, k + 1)]).x - p(ids[Math.max(0, k - 1)]).x,
                );
          tooth.rotation.y = -side;
          g.add(tooth);
        }
        return g;
      };
      if (rest.length < 3 * 468) return render();
      upperTeeth.add(row(UPPER, true));
      lowerTeeth.add(row(LOWER, false));
      // the mouth's dark cavity behind the teeth, so that the background never shows through an open
      // mouth: an ellipsoid inside the head (44 mm wide, 64 tall, 26 deep), its front 11 mm behind the
      // lips, deep enough that the jaw's skin does not pass through it
      const cavity = new THREE.Mesh(new THREE.SphereGeometry(1, 24, 16), cavityMaterial);
      cavity.scale.set(0.022, 0.032, 0.013);
      cavity.position.set(0, (p(13).y + p(14).y) / 2 - 0.005, p(13).z - 0.024);
      upperTeeth.add(cavity);
      // the tongue at rest on the mouth's floor, behind the lower teeth and turning with them: a flattened
      // ellipsoid 34 mm wide, 10 mm thick, 30 mm long, its tip 8 mm behind the lower lip, its top 2 mm
      // below the lower teeth's edge, inside the cavity (hidden with the mouth closed; it shows as the jaw
      // opens)
      const tongue = new THREE.Mesh(new THREE.SphereGeometry(1, 24, 12), tongueMaterial);
      tongue.scale.set(0.017, 0.005, 0.015);
      tongue.position.set(0, p(14).y + 0.0015 - 0.002 - 0.005, p(14).z - 0.008 - 0.015);
      lowerTeeth.add(tongue);
      // the lower row about the hinge: the pivot sits on the axis, the row offset back from it
      const point = new THREE.Vector3(hinge[0], hinge[1], hinge[2]);
      hingeAxis.set(hinge[3], hinge[4], hinge[5]).normalize();
      if (hinge.length >= 9) protrusionDir.set(hinge[6], hinge[7], hinge[8]).normalize();
      hingePoint.copy(point);
      lowerPivot.position.copy(point);
      lowerTeeth.position.copy(point).multiplyScalar(-1);
      render();
    },
    setJaw(rad, shift) {
      lowerPivot.quaternion.setFromAxisAngle(hingeAxis, rad);
      // the mandible's translation moves the pivot (the row rides on it)
      const [p, l] = shift && Number.isFinite(shift[0]) && Number.isFinite(shift[1]) ? shift : [0, 0];
      lowerPivot.position.copy(hingePoint).addScaledVector(protrusionDir, p).addScaledVector(hingeAxis, l);
    },
    setHeadPose(p) {
      if (p && p.length >= 7 && Array.from(p).every(Number.isFinite)) {
        head.quaternion.set(p[0], p[1], p[2], p[3]).normalize();
        head.position.set(p[4], p[5], p[6]);
      } else {
        head.quaternion.identity();
        head.position.set(0, 0, 0);
      }
      head.updateMatrixWorld();
    },
    setDotNodes(nodes) {
      dotGeom.setIndex(nodes ? new THREE.BufferAttribute(nodes, 1) : null);
      render();
    },
    setLook(l) {
      look.background = l.background;
      dotMaterial.size = Math.max(1, Math.min(20, l.dotPx));
      scene.background = background();
      render();
    },
    onPick(cb) {
      pickCb = cb;
    },
    onMarkerPick(cb) {
      markerPickCb = cb;
    },
    parts: () => ({
      skin: mesh,
      eyes,
      upper: upperTeeth,
      lower: lowerPivot,
      hinge: { point: hingePoint.clone(), axis: hingeAxis.clone(), protrusion: protrusionDir.clone() },
    }),
    canvas: renderer.domElement,
    renderOffscreen(w, h) {
      if (!off || off.canvas.width !== w || off.canvas.height !== h) {
        off?.renderer.dispose();
        // an OffscreenCanvas where there is one: it is never composited into the page
        const canvas =
          typeof OffscreenCanvas !== 'undefined'
            ? new OffscreenCanvas(w, h)
            : Object.assign(document.createElement('canvas'), { width: w, height: h });
        const r = new THREE.WebGLRenderer({ canvas, antialias: false });
        r.setPixelRatio(1);
        r.setSize(w, h, false);
        off = { renderer: r, canvas, camera: camera.clone() };
      }
      off.camera.copy(camera);
      off.camera.aspect = w / h;
      off.camera.updateProjectionMatrix();
      off.renderer.render(scene, off.camera);
      return off.canvas;
    },
    setTexture(image, uv) {
      skin.map?.dispose();
      if (image && uv && uv.length === 2 * vertexCount) {
        const tex = new THREE.CanvasTexture(image);
        tex.colorSpace = THREE.SRGBColorSpace;
        geometry.setAttribute('uv', new THREE.BufferAttribute(uv, 2));
        skin.map = tex;
        // the photo's own colours: no tint on top
        skin.vertexColors = false;
      } else {
        skin.map = null;
        skin.vertexColors = true;
        geometry.deleteAttribute('uv');
      }
      skin.needsUpdate = true;
      render();
    },
    pauseScreen(on) {
      screenPaused = on;
      if (!on) render();
    },
    setMusclesVisible(v) {
      lines.visible = v;
      render();
    },
    dispose() {
      off?.renderer.dispose();
      ro.disconnect();
      controls.dispose();
      renderer.dispose();
    },
  };
}
