// Extracts the MediaPipe canonical face (468 vertices with UVs) and the open-mouth, open-eye
// 852-triangle tessellation from the npm package @mediapipe/face_mesh@0.4.1657299874 and writes
// the default model asset core-rs/assets/canonical_face.json (metres, Y up, face toward +Z).
//
// Where the data lives in the package:
// - face_mesh_solution_packed_assets.data holds geometry_pipeline_metadata_landmarks.binarypb; the
//   loader script beside it lists each packed file's start and end byte.
// - That protobuf (GeometryPipelineMetadata) has field 1 = canonical_mesh (Mesh3d), whose field 3 is
//   the float vertex buffer (stored unpacked: one fixed32 record per float), 5 floats (x y z u v)
//   per vertex, in centimetres.
// - face_mesh.js defines FACEMESH_TESSELATION: 2556 edges, three consecutive edges per triangle.
// The protobuf is decoded by hand (a dozen lines for the two fields needed) rather than pulling in a
// protobuf library and a .proto schema for a one-off build step.
import { readFileSync, writeFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const root = join(dirname(fileURLToPath(import.meta.url)), '..');
const pkg = join(root, 'node_modules', '@mediapipe', 'face_mesh');
const PKG_VERSION = JSON.parse(readFileSync(join(pkg, 'package.json'), 'utf8')).version;
if (PKG_VERSION !== '0.4.1657299874')
  throw new Error(`expected @mediapipe/face_mesh 0.4.1657299874, found ${PKG_VERSION}`);

const loader = readFileSync(join(pkg, 'face_mesh_solution_packed_assets_loader.js'), 'utf8');
const m = loader.match(
  /"filename":\s*"[^"]*geometry_pipeline_metadata_landmarks\.binarypb",\s*"start":\s*(\d+),\s*"end":\s*(\d+)/,
);
if (!m) throw new Error('geometry_pipeline_metadata_landmarks.binarypb not listed in the packed-assets loader');
const data = readFileSync(join(pkg, 'face_mesh_solution_packed_assets.data'));
const pb = data.subarray(Number(m[1]), Number(m[2]));

function varint(buf, pos) {
  let v = 0,
    shift = 0,
    b;
  do {
    b = buf[pos++];
    v += (b & 0x7f) * 2 ** shift;
    shift += 7;
  } while (b & 0x80);
  return [v, pos];
}
/** Calls visit(fieldNumber, wireType, pos, len) for every record of a protobuf message. */
function walk(buf, visit) {
  let pos = 0;
  while (pos < buf.length) {
    let key;
    [key, pos] = varint(buf, pos);
    const f = Math.floor(key / 8),
      wt = key & 7;
    if (wt === 0) {
      [, pos] = varint(buf, pos);
    } else if (wt === 1) pos += 8;
    else if (wt === 5) {
      visit(f, wt, pos, 4);
      pos += 4;
    } else if (wt === 2) {
      let len;
      [len, pos] = varint(buf, pos);
      visit(f, wt, pos, len);
      pos += len;
    } else throw new Error(`unsupported wire type ${wt}`);
  }
}
/** The first length-delimited field `num` of a message. */
function field(buf, num) {
  let out = null;
  walk(buf, (f, wt, pos, len) => {
    if (!out && f === num && wt === 2) out = buf.subarray(pos, pos + len);
  });
  if (!out) throw new Error(`field ${num} not found`);
  return out;
}
/** Every float of field `num`, stored unpacked (one fixed32 record each) or packed. */
function floatsOf(buf, num) {
  const dv = new DataView(buf.buffer, buf.byteOffset, buf.length);
  const out = [];
  walk(buf, (f, wt, pos, len) => {
    if (f === num) for (let q = 0; q < len; q += 4) out.push(dv.getFloat32(pos + q, true));
  });
  return out;
}
const mesh = field(pb, 1);
const floats = floatsOf(mesh, 3);
if (floats.length !== 468 * 5) throw new Error(`expected 468*5 floats, got ${floats.length}`);

const js = readFileSync(join(pkg, 'face_mesh.js'), 'utf8');
const t = js.match(/"FACEMESH_TESSELATION",(\[\[[\d,\[\]\s]*\]\])/); // the literal spans lines
if (!t) throw new Error('FACEMESH_TESSELATION not found in face_mesh.js');
const edges = JSON.parse(t[1]);
if (edges.length !== 2556) throw new Error(`expected 2556 edges, got ${edges.length}`);
const triangles = [];
for (let k = 0; k < edges.length; k += 3) {
  const [a, b] = edges[k],
    [b2, c] = edges[k + 1],
    [c2, a2] = edges[k + 2];
  if (b !== b2 || c !== c2 || a !== a2) throw new Error(`edges ${k}..${k + 2} do not close a triangle`);
  triangles.push([a, b, c]);
}

const round = (x, d) => Number(x.toFixed(d));
const vertices = [],
  uv = [];
for (let i = 0; i < 468; i++) {
  // cm -> m; the float32 values are kept to their full printed precision (1e-8 m = 1e-6 cm).
  vertices.push([0, 1, 2].map((c) => round(floats[i * 5 + c] / 100, 9)));
  uv.push([round(floats[i * 5 + 3], 7), round(floats[i * 5 + 4], 7)]);
}
const asset = {
  name: 'mediapipe-canonical-face',
  source: `npm @mediapipe/face_mesh@${PKG_VERSION}: geometry_pipeline_metadata_landmarks.binarypb (vertices, UVs) and FACEMESH_TESSELATION (triangles)`,
  license:
    'Apache-2.0. Copyright Google LLC (MediaPipe). Licensed under the Apache License, Version 2.0; see core-rs/assets/LICENSE-mediapipe-Apache-2.0.txt.',
  units: 'm',
  axes: "Y up, X toward the face's left, +Z toward the viewer",
  vertices,
  uv,
  triangles,
};
writeFileSync(join(root, 'core-rs', 'assets', 'canonical_face.json'), JSON.stringify(asset) + '\n');
console.log(`wrote core-rs/assets/canonical_face.json: ${vertices.length} vertices, ${triangles.length} triangles`);
