// The first view's shader work done while the core worker starts: one throwaway draw of a speck with
// every material the first frame uses, cleared at once. Measured in headless Chromium (SwiftShader) before
// this: the first frame's draw linked its programs for 250 ms and its first commit took 390 ms, both after
// the engine was ready, on the critical path of the first view; the page's main thread is idle for
// ~500 ms while the worker compiles the wasm module and builds the face, which is where they now go.
import * as THREE from 'three';
import type { Stage } from './stage';

/** A triangle 0.1 mm across with the attributes the skin's geometry has (position, normal, colour). */
function speck(withColour: boolean, withNormal: boolean): THREE.BufferGeometry {
  const g = new THREE.BufferGeometry();
  g.setIndex([0, 1, 2]);
  g.setAttribute('position', new THREE.Float32BufferAttribute([0, 0, 0, 1e-4, 0, 0, 0, 1e-4, 0], 3));
  if (withNormal) g.setAttribute('normal', new THREE.Float32BufferAttribute([0, 0, 1, 0, 0, 1, 0, 0, 1], 3));
  if (withColour) g.setAttribute('color', new THREE.Float32BufferAttribute([1, 1, 1, 1, 1, 1, 1, 1, 1], 3));
  return g;
}

/** Draws every material of the stage once on specks (the same attribute layouts as the objects that will
 * use them, so that three.js keeps the programs for them), then removes them and clears the canvas: the
 * draw never reaches the screen (it is cleared in the same task). */
export function warmUp(s: Stage) {
  const objects: THREE.Object3D[] = [
    new THREE.Mesh(speck(true, true), s.skin),
    new THREE.LineSegments(speck(true, false), s.lines.material),
    new THREE.Points(speck(true, false), s.markerPts.material),
    new THREE.LineSegments(speck(false, false), s.errLines.material),
    // the eyes' and the teeth's geometries (spheres, discs, boxes) carry positions, normals and uvs
    ...Object.values(s.materials).map((m) => new THREE.Mesh(new THREE.SphereGeometry(1e-4, 4, 3), m)),
  ];
  s.head.add(...objects);
  s.renderer.render(s.scene, s.camera);
  s.head.remove(...objects);
  for (const o of objects) (o as THREE.Mesh).geometry.dispose();
  s.renderer.clear();
}
