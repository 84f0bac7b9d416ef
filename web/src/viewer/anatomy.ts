// The eyes and the teeth, built into the stage's groups from what the engine says: the eyeballs' centres,
// radii and gazes; the lips' inner lines at rest and the jaw's hinge.
import * as THREE from 'three';
import type { Stage } from './stage';

/** Empties a group, its geometries freed. */
function clear(g: THREE.Group) {
  g.children.forEach((c) => (c as THREE.Mesh).geometry?.dispose());
  g.clear();
}

/** The eyeballs, 7 numbers each (centre xyz, radius, gaze xyz; metres): a globe, an iris (a 5.8 mm
 * radius disc) and a pupil (1.8 mm) on the globe's front, facing the gaze. */
export function buildEyes(s: Stage, e: Float64Array) {
  clear(s.eyes);
  for (let k = 0; k + 7 <= e.length; k += 7) {
    const c = new THREE.Vector3(e[k], e[k + 1], e[k + 2]);
    const r = e[k + 3];
    const g = new THREE.Vector3(e[k + 4], e[k + 5], e[k + 6]).normalize();
    const ball = new THREE.Mesh(new THREE.SphereGeometry(r, 32, 24), s.materials.sclera);
    ball.position.copy(c);
    s.eyes.add(ball);
    for (const [radius, mat, lift] of [
      [0.0058, s.materials.iris, 0.00005],
      [0.0018, s.materials.pupil, 0.0001],
    ] as const) {
      const h = Math.sqrt(Math.max(0, r * r - radius * radius));
      const disc = new THREE.Mesh(new THREE.CircleGeometry(radius, 32), mat);
      disc.position.copy(c).addScaledVector(g, h + lift + (r - h));
      disc.lookAt(disc.position.clone().add(g));
      s.eyes.add(disc);
    }
  }
}

// the inner lip lines (MediaPipe), corner to corner without the corners themselves
const UPPER = [191, 80, 81, 82, 13, 312, 311, 310, 415];
const LOWER = [95, 88, 178, 87, 14, 317, 402, 318, 324];

/** One row of teeth behind a lip's inner line (`p`: a rest position by vertex id). */
function teethRow(s: Stage, p: (v: number) => THREE.Vector3, ids: number[], up: boolean): THREE.Group {
  const g = new THREE.Group();
  const edgeY = p(up ? 13 : 14).y;
  for (let k = 0; k < ids.length; k++) {
    const a = p(ids[k]);
    // one tooth per lip point, just behind the lip's inner edge: the upper row's edge 4 mm below the
    // upper lip's inner line (the incisal display of a relaxed mouth; at rest the rows meet), the
    // lower row's 1.5 mm above the lower lip's, 9 mm tall into the lip, narrower toward the back
    const w = k === 0 || k === ids.length - 1 ? 0.0045 : 0.0055;
    const tooth = new THREE.Mesh(new THREE.BoxGeometry(w * 0.92, 0.009, 0.004), s.materials.enamel);
    const y = up ? edgeY - 0.004 + 0.0045 : edgeY + 0.0015 - 0.0045;
    tooth.position.set(a.x * 0.9, y, a.z - 0.0045 - 0.002 * Math.abs(k - (ids.length - 1) / 2));
    // turned with the arch: face the outward direction in the horizontal plane
    const next = ids[Math.min(ids.length - 1, k + 1)];
    const before = ids[Math.max(0, k - 1)];
    const side = next === ids[k] ? 0 : Math.atan2(p(next).z - p(before).z, p(next).x - p(before).x);
    tooth.rotation.y = -side;
    g.add(tooth);
  }
  return g;
}

/** The teeth behind the lips of the face at rest (`rest`: epidermal positions, MediaPipe's 468 or
 * more), the mouth's cavity and the tongue; the lower row turning with the jaw about `hinge` (a point,
 * the unit axis, then the unit protrusion direction). A face of fewer vertices gets none. */
export function buildTeeth(s: Stage, rest: Float32Array, hinge: Float64Array) {
  clear(s.upperTeeth);
  clear(s.lowerTeeth);
  if (rest.length < 3 * 468) return;
  const p = (v: number) => new THREE.Vector3(rest[3 * v], rest[3 * v + 1], rest[3 * v + 2]);
  s.upperTeeth.add(teethRow(s, p, UPPER, true));
  s.lowerTeeth.add(teethRow(s, p, LOWER, false));
  // the mouth's dark cavity behind the teeth, so that the background never shows through an open
  // mouth: an ellipsoid inside the head (44 mm wide, 64 tall, 26 deep), its front 11 mm behind the
  // lips, deep enough that the jaw's skin does not pass through it
  const cavity = new THREE.Mesh(new THREE.SphereGeometry(1, 24, 16), s.materials.cavity);
  cavity.scale.set(0.022, 0.032, 0.013);
  cavity.position.set(0, (p(13).y + p(14).y) / 2 - 0.005, p(13).z - 0.024);
  s.upperTeeth.add(cavity);
  // the tongue at rest on the mouth's floor, behind the lower teeth and turning with them: a flattened
  // ellipsoid 34 mm wide, 10 mm thick, 30 mm long, its tip 8 mm behind the lower lip, its top 2 mm
  // below the lower teeth's edge, inside the cavity (hidden with the mouth closed; it shows as the jaw
  // opens)
  const tongue = new THREE.Mesh(new THREE.SphereGeometry(1, 24, 12), s.materials.tongue);
  tongue.scale.set(0.017, 0.005, 0.015);
  tongue.position.set(0, p(14).y + 0.0015 - 0.002 - 0.005, p(14).z - 0.008 - 0.015);
  s.lowerTeeth.add(tongue);
  // the lower row about the hinge: the pivot sits on the axis, the row offset back from it
  const point = new THREE.Vector3(hinge[0], hinge[1], hinge[2]);
  s.hinge.axis.set(hinge[3], hinge[4], hinge[5]).normalize();
  if (hinge.length >= 9) s.hinge.protrusion.set(hinge[6], hinge[7], hinge[8]).normalize();
  s.hinge.point.copy(point);
  s.lowerPivot.position.copy(point);
  s.lowerTeeth.position.copy(point).multiplyScalar(-1);
}
