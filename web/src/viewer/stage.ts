// The 3-D view's scene, made once: the renderer, camera, orbit controls and lights, and the face with
// all that rides with it (the skin, the muscle lines, the markers and their error lines, the point-light
// dots, the eyes, the teeth) in one group the head's own motion moves.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

/** The scene's objects (live: the viewer changes them in place). */
export interface Stage {
  renderer: THREE.WebGLRenderer;
  scene: THREE.Scene;
  camera: THREE.PerspectiveCamera;
  controls: OrbitControls;
  /** the face and all that rides with it, moved by the head's own motion */
  head: THREE.Group;
  geometry: THREE.BufferGeometry;
  skin: THREE.MeshLambertMaterial;
  mesh: THREE.Mesh;
  lineGeom: THREE.BufferGeometry;
  lines: THREE.LineSegments;
  markerGeom: THREE.BufferGeometry;
  markerPts: THREE.Points;
  errGeom: THREE.BufferGeometry;
  errLines: THREE.LineSegments;
  dotGeom: THREE.BufferGeometry;
  dotMaterial: THREE.PointsMaterial;
  dots: THREE.Points;
  eyes: THREE.Group;
  materials: {
    sclera: THREE.Material;
    iris: THREE.Material;
    pupil: THREE.Material;
    enamel: THREE.Material;
    cavity: THREE.Material;
    tongue: THREE.Material;
  };
  upperTeeth: THREE.Group;
  /** the lower row's node at the hinge (it turns about the axis and rides on the jaw's translation) */
  lowerPivot: THREE.Group;
  lowerTeeth: THREE.Group;
  hinge: { point: THREE.Vector3; axis: THREE.Vector3; protrusion: THREE.Vector3 };
}

/** The view's WebGL 2 context: multisampled where a GPU draws it; on a software rasteriser (what the
 * browser reports with `failIfMajorPerformanceCaveat`: no GPU, a blocklisted driver, a remote desktop)
 * at one pixel per CSS pixel and without multisampling, which there costs as much as the rest of the
 * frame (SwiftShader, the 1280 × 800 page: 135 ms per frame with it, 70 without). The drawing buffer is
 * kept for the screenshots and the checks that read it. */
function glContext(): { context: WebGL2RenderingContext; software: boolean } {
  const canvas = document.createElement('canvas');
  const fast = canvas.getContext('webgl2', {
    antialias: true,
    preserveDrawingBuffer: true,
    failIfMajorPerformanceCaveat: true,
  });
  if (fast) return { context: fast, software: false };
  const slow = canvas.getContext('webgl2', { antialias: false, preserveDrawingBuffer: true });
  if (!slow) throw new Error('this browser cannot draw WebGL 2 (turn hardware acceleration on, or update it)');
  return { context: slow, software: true };
}

/** The renderer in `host`, the camera and its orbit controls (`onChange`: redraw), the lights. */
function view(host: HTMLElement, onChange: () => void) {
  const { context, software } = glContext();
  const renderer = new THREE.WebGLRenderer({ canvas: context.canvas as HTMLCanvasElement, context });
  renderer.setPixelRatio(Math.min(window.devicePixelRatio, software ? 1 : 2));
  renderer.domElement.dataset.gl = software ? 'software' : 'hardware';
  host.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x101418);
  const camera = new THREE.PerspectiveCamera(30, 1, 0.005, 5);
  camera.position.set(0.09, 0.0, 0.42);
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.target.set(0, -0.01, 0.02);
  controls.enableDamping = false;
  controls.addEventListener('change', onChange);
  scene.add(new THREE.HemisphereLight(0xfff4e8, 0x202830, 1.2));
  const key = new THREE.DirectionalLight(0xffffff, 2.0);
  key.position.set(0.3, 0.4, 0.6);
  scene.add(key);
  const fill = new THREE.DirectionalLight(0xb0c8ff, 0.6);
  fill.position.set(-0.5, -0.1, 0.3);
  scene.add(fill);
  return { renderer, scene, camera, controls };
}

/** Drawn over the face, never culled (their buffers change every frame): at `order`. */
function overlay<T extends THREE.Object3D>(o: T, order: number): T {
  o.renderOrder = order;
  o.frustumCulled = false;
  return o;
}

/** The skin, the muscle lines, the markers, their error lines and the point-light dots. */
function face(head: THREE.Group) {
  const geometry = new THREE.BufferGeometry();
  // the skin's colour per vertex (the lips tinted), times the material's white. Lambert's diffuse
  // shading: the physically based material it replaced (roughness 0.65, no metal) gave the skin almost
  // no highlight and looked the same, but on a software rasteriser it cost as much again per pixel
  // (SwiftShader, the 300-frame export at 640 × 480: the GPU process's CPU 14.0 → 8.2 s, the export
  // 12.2 → 8.4 s)
  const skin = new THREE.MeshLambertMaterial({
    color: 0xffffff,
    vertexColors: true,
    side: THREE.DoubleSide,
  });
  const mesh = new THREE.Mesh(geometry, skin);
  const lineGeom = new THREE.BufferGeometry();
  const lineMaterial = new THREE.LineBasicMaterial({
    vertexColors: true,
    depthTest: false,
    transparent: true,
    opacity: 0.9,
  });
  // (the lines' bounding sphere would be computed once from the zero-filled buffers)
  const lines = overlay(new THREE.LineSegments(lineGeom, lineMaterial), 1);
  const markerGeom = new THREE.BufferGeometry();
  const markerMaterial = new THREE.PointsMaterial({
    size: 7,
    sizeAttenuation: false,
    vertexColors: true,
    depthTest: false,
  });
  const markerPts = overlay(new THREE.Points(markerGeom, markerMaterial), 2);
  const errGeom = new THREE.BufferGeometry();
  const errMaterial = new THREE.LineBasicMaterial({ color: 0xff5050, depthTest: false });
  const errLines = overlay(new THREE.LineSegments(errGeom, errMaterial), 2);
  const dotGeom = new THREE.BufferGeometry();
  const dotMaterial = new THREE.PointsMaterial({ size: 4, sizeAttenuation: false, color: 0xffffff });
  const dots = new THREE.Points(dotGeom, dotMaterial);
  dots.visible = false;
  dots.frustumCulled = false;
  head.add(mesh, lines, markerPts, errLines, dots);
  return {
    geometry,
    skin,
    mesh,
    lineGeom,
    lines,
    markerGeom,
    markerPts,
    errGeom,
    errLines,
    dotGeom,
    dotMaterial,
    dots,
  };
}

/** The eyes' group and the teeth's (an upper row on the skull, a lower row on the mandible's pivot),
 * with their materials; filled by `anatomy.ts` once the engine gives their places. */
function anatomy(head: THREE.Group) {
  const eyes = new THREE.Group();
  const materials = {
    // the eyeballs: a white globe, an iris and a pupil facing the gaze (drawn behind the lids' skin).
    // Front faces only (the discs face the gaze, the teeth are closed boxes): one program serves the
    // globe, the iris, the teeth and the tongue — each program costs the first view ~50-100 ms to link
    // under software GL. Lambert, as the skin: matte, and cheaper to compile and to draw than the
    // physically based material (the first view of a fresh page in headless Chromium, median of 12
    // interleaved: 1.58 -> 1.51 s)
    sclera: new THREE.MeshLambertMaterial({ color: 0xf2eee8 }),
    iris: new THREE.MeshLambertMaterial({ color: 0x5a7a8c }),
    pupil: new THREE.MeshBasicMaterial({ color: 0x080808 }),
    enamel: new THREE.MeshLambertMaterial({ color: 0xece6d6 }),
    // the cavity's inner wall only: what lies inside it (the tongue) shows in front of its far side
    cavity: new THREE.MeshBasicMaterial({ color: 0x1c0f10, side: THREE.BackSide }),
    tongue: new THREE.MeshLambertMaterial({ color: 0xa8524f }),
  };
  const upperTeeth = new THREE.Group();
  const lowerPivot = new THREE.Group();
  const lowerTeeth = new THREE.Group();
  lowerPivot.add(lowerTeeth);
  head.add(eyes, upperTeeth, lowerPivot);
  const hinge = {
    point: new THREE.Vector3(),
    axis: new THREE.Vector3(1, 0, 0),
    protrusion: new THREE.Vector3(0, 0, 1),
  };
  return { eyes, materials, upperTeeth, lowerPivot, lowerTeeth, hinge };
}

/** The scene in `host`; `onChange` is called when the user orbits the camera. */
export function createStage(host: HTMLElement, onChange: () => void): Stage {
  const v = view(host, onChange);
  const head = new THREE.Group();
  v.scene.add(head);
  return { ...v, head, ...face(head), ...anatomy(head) };
}
