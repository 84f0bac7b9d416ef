// The 3-D view: the epidermis as a shaded, smooth-normal mesh and the muscles as coloured lines.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

export interface Viewer {
  setMesh(triangles: Uint32Array, vertexCount: number, segmentOwners: Uint32Array, muscleControls: number[]): void;
  update(positions: Float32Array, muscleLines: Float32Array, activations: Float64Array): void;
  setMusclesVisible(v: boolean): void;
  dispose(): void;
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

  const geometry = new THREE.BufferGeometry();
  const skin = new THREE.MeshStandardMaterial({ color: 0xd9a48a, roughness: 0.65, metalness: 0.0, side: THREE.DoubleSide });
  const mesh = new THREE.Mesh(geometry, skin);
  scene.add(mesh);
  const lineGeom = new THREE.BufferGeometry();
  const lines = new THREE.LineSegments(lineGeom, new THREE.LineBasicMaterial({ vertexColors: true, depthTest: false, transparent: true, opacity: 0.9 }));
  lines.renderOrder = 1;
  // the lines' bounding sphere would be computed once from the zero-filled buffers: never cull them
  lines.frustumCulled = false;
  scene.add(lines);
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
  function render() {
    // Nothing is drawn before the mesh exists: a first draw without normals would make three.js
    // compile (and keep) a flat-shading program for the skin.
    if (!geometry.index) return;
    renderer.render(scene, camera);
  }
  const ro = new ResizeObserver(resize);
  ro.observe(host);
  resize();

  return {
    setMesh(triangles, vertexCount, segmentOwners, muscleControls) {
      geometry.setIndex(new THREE.BufferAttribute(Uint32Array.from(triangles), 1));
      geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(vertexCount * 3), 3));
      geometry.setAttribute('normal', new THREE.BufferAttribute(new Float32Array(vertexCount * 3), 3));
      skin.needsUpdate = true;
      owners = Uint32Array.from(segmentOwners);
      controlOf = muscleControls;
      lineGeom.setAttribute('position', new THREE.BufferAttribute(new Float32Array(owners.length * 6), 3));
      lineGeom.setAttribute('color', new THREE.BufferAttribute(new Float32Array(owners.length * 6), 3));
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
      render();
    },
    setMusclesVisible(v) {
      lines.visible = v;
      render();
    },
    dispose() {
      ro.disconnect();
      controls.dispose();
      renderer.dispose();
    },
  };
}
