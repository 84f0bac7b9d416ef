//! The epidermal surface: the default face asset, its adjacency, normals and an optional refinement.
//!
//! The default face is the MediaPipe canonical face (468 vertices, 852 triangles with the mouth and the
//! eyes left open; Apache-2.0, extracted by `scripts/extract-face.mjs`), in metres, Y up, X toward the
//! face's left, +Z toward the viewer. Landmark ids are MediaPipe's (lip corners 61 / 291, upper-lip
//! outer centre 0, lower-lip outer centre 17, chin 152, nose tip 1).

use crate::error::{CoreError, Result};
use glam::DVec3;
use serde::Deserialize;
use std::collections::BTreeMap;

/// The default face asset (`assets/canonical_face.json`), embedded at compile time as raw DEFLATE
/// (`build.rs`: a tenth of the wasm module's data section as text).
const CANONICAL_FACE_DEFLATE: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/canonical_face.json.deflate"));

/// The default face asset's JSON text, inflated once on first use.
pub fn canonical_face_json() -> &'static str {
    static TEXT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    TEXT.get_or_init(|| {
        // our own build's bytes (build.rs): failing here is a build defect
        let bytes =
            miniz_oxide::inflate::decompress_to_vec(CANONICAL_FACE_DEFLATE).expect("the embedded face asset inflates");
        String::from_utf8(bytes).expect("the embedded face asset is UTF-8")
    })
}

/// A triangle surface with its unique edges.
#[derive(Debug, Clone)]
pub struct SurfaceMesh {
    /// Vertex positions (m).
    pub vertices: Vec<DVec3>,
    /// Texture coordinates per vertex.
    pub uv: Vec<[f64; 2]>,
    /// Triangles as vertex ids, counter-clockwise seen from outside (+Z side of the face).
    pub triangles: Vec<[u32; 3]>,
    /// Unique undirected edges (a < b), sorted.
    pub edges: Vec<[u32; 2]>,
}

#[derive(Deserialize)]
struct Asset {
    vertices: Vec<[f64; 3]>,
    uv: Vec<[f64; 2]>,
    triangles: Vec<[u32; 3]>,
}

impl SurfaceMesh {
    /// The embedded MediaPipe canonical face.
    pub fn canonical_face() -> Self {
        // The asset is produced by our own script and checked by tests; failing here is a build defect.
        Self::from_json(canonical_face_json()).expect("embedded canonical face asset is valid").symmetrized()
    }

    /// Parses a face asset (`{"vertices": [[x,y,z]...], "uv": [[u,v]...], "triangles": [[a,b,c]...]}`, metres).
    pub fn from_json(text: &str) -> Result<Self> {
        let a: Asset = serde_json::from_str(text)
            .map_err(|e| CoreError::Decode { what: "face asset".into(), reason: e.to_string() })?;
        let n = a.vertices.len() as u32;
        if a.uv.len() != a.vertices.len() {
            return Err(CoreError::Decode {
                what: "face asset".into(),
                reason: "uv count differs from vertex count".into(),
            });
        }
        for (k, t) in a.triangles.iter().enumerate() {
            if t.iter().any(|&i| i >= n) || t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                return Err(CoreError::Decode {
                    what: "face asset".into(),
                    reason: format!("triangle {k} has a bad vertex id"),
                });
            }
        }
        let vertices = a.vertices.iter().map(|p| DVec3::from_array(*p)).collect();
        Ok(Self::new(vertices, a.uv, a.triangles))
    }

    /// Builds a mesh and its edge list.
    pub fn new(vertices: Vec<DVec3>, uv: Vec<[f64; 2]>, triangles: Vec<[u32; 3]>) -> Self {
        let mut set = std::collections::BTreeSet::new();
        for t in &triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                set.insert([a.min(b), a.max(b)]);
            }
        }
        let edges = set.into_iter().collect();
        SurfaceMesh { vertices, uv, triangles, edges }
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    /// True when the mesh has no vertex.
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    /// Area-weighted vertex normals (unit, outward), then `iterations` passes of neighbour averaging
    /// (each pass replaces a normal by the normalised mean of itself and its edge neighbours), which
    /// keeps inward offsets from crossing in concave places. A smoothed normal is only accepted while it
    /// stays within about 78° of every incident face's normal, so that the inner lips (which fold under
    /// the outer lips in the canonical face) keep offsets that do not turn their prisms inside out.
    pub fn smoothed_normals(&self, iterations: usize) -> Vec<DVec3> {
        let mut n = vec![DVec3::ZERO; self.len()];
        let mut faces: Vec<Vec<DVec3>> = vec![Vec::new(); self.len()];
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.vertices[i as usize]);
            let w = (b - a).cross(c - a); // length = 2 area
            for &i in t {
                n[i as usize] += w;
                faces[i as usize].push(w.normalize_or_zero());
            }
        }
        for v in n.iter_mut() {
            *v = v.normalize_or_zero();
        }
        // Where the incident faces disagree strongly (the lip commissures, where the upper inner lip
        // faces down and the lower one up), move the normal toward the worst-served face until every
        // incident face sees it at a positive angle: the most "interior" direction of the vertex.
        for (i, d) in n.iter_mut().enumerate() {
            for _ in 0..200 {
                let worst = faces[i].iter().copied().min_by(|a, b| a.dot(*d).total_cmp(&b.dot(*d)));
                match worst {
                    Some(f) if f.dot(*d) < 0.3 => *d = (*d + f * 0.05).normalize_or_zero(),
                    _ => break,
                }
            }
        }
        let nbrs = self.neighbours();
        const MIN_COS: f64 = 0.2;
        for _ in 0..iterations {
            let prev = n.clone();
            for i in 0..n.len() {
                let mut s = prev[i];
                for &j in &nbrs[i] {
                    s += prev[j as usize];
                }
                let cand = s.normalize_or_zero();
                if faces[i].iter().all(|f| f.dot(cand) > MIN_COS) {
                    n[i] = cand;
                }
            }
        }
        n
    }

    /// Edge neighbours of every vertex, sorted.
    pub fn neighbours(&self) -> Vec<Vec<u32>> {
        let mut nb = vec![Vec::new(); self.len()];
        for &[a, b] in &self.edges {
            nb[a as usize].push(b);
            nb[b as usize].push(a);
        }
        for v in nb.iter_mut() {
            v.sort_unstable();
        }
        nb
    }

    /// For every vertex the id of its mirror image through the plane x = 0 (the nearest vertex to
    /// (−x, y, z)). The canonical face is symmetric, so this is an exact pairing there.
    pub fn mirror_map(&self) -> Vec<u32> {
        (0..self.len())
            .map(|i| {
                let p = self.vertices[i] * DVec3::new(-1.0, 1.0, 1.0);
                self.nearest(p)
            })
            .collect()
    }

    /// The same mesh with a mirror-symmetric tessellation: the canonical face's vertices are exactly
    /// symmetric but 3 quads per side are split along different diagonals (12 triangles near the nose
    /// and the eyes); those on the left (x > 0) are replaced by mirror images of the right-side ones, so
    /// that the tissue (and every left/right comparison) is symmetric.
    pub fn symmetrized(&self) -> SurfaceMesh {
        let mirror = self.mirror_map();
        let key = |t: &[u32; 3]| {
            let mut k = *t;
            k.sort_unstable();
            k
        };
        let set: std::collections::BTreeSet<[u32; 3]> = self.triangles.iter().map(key).collect();
        let mut tris = Vec::with_capacity(self.triangles.len());
        for t in &self.triangles {
            let m = [mirror[t[0] as usize], mirror[t[1] as usize], mirror[t[2] as usize]];
            if set.contains(&key(&m)) {
                tris.push(*t);
                continue;
            }
            let cx: f64 = t.iter().map(|&i| self.vertices[i as usize].x).sum();
            if cx < 0.0 {
                tris.push(*t);
                // mirroring reverses the winding
                tris.push([m[0], m[2], m[1]]);
            }
        }
        SurfaceMesh::new(self.vertices.clone(), self.uv.clone(), tris)
    }

    /// The vertex nearest to `p` (lowest id on ties).
    pub fn nearest(&self, p: DVec3) -> u32 {
        let mut best = (f64::INFINITY, 0u32);
        for (j, q) in self.vertices.iter().enumerate() {
            let d = q.distance_squared(p);
            if d < best.0 {
                best = (d, j as u32);
            }
        }
        best.1
    }

    /// Red-green refinement of the triangles whose centroid lies below `y_max` (m): every edge of a
    /// selected triangle gets a midpoint; a triangle with 3 split edges becomes 4, with 2 becomes 3,
    /// with 1 becomes 2, so the result has no T-junctions. Used for a denser lower face and for the
    /// benchmark's "about twice the nodes" mesh. Vertex ids of the original mesh are kept.
    pub fn refine_below(&self, y_max: f64) -> SurfaceMesh {
        let mut mid: BTreeMap<[u32; 2], u32> = BTreeMap::new();
        let mut vertices = self.vertices.clone();
        let mut uv = self.uv.clone();
        for t in &self.triangles {
            let c = (self.vertices[t[0] as usize] + self.vertices[t[1] as usize] + self.vertices[t[2] as usize]) / 3.0;
            if c.y < y_max {
                for k in 0..3 {
                    let (a, b) = (t[k], t[(k + 1) % 3]);
                    let key = [a.min(b), a.max(b)];
                    mid.entry(key).or_insert_with(|| {
                        vertices.push((self.vertices[a as usize] + self.vertices[b as usize]) * 0.5);
                        let (ua, ub) = (self.uv[a as usize], self.uv[b as usize]);
                        uv.push([(ua[0] + ub[0]) * 0.5, (ua[1] + ub[1]) * 0.5]);
                        (vertices.len() - 1) as u32
                    });
                }
            }
        }
        let m = |a: u32, b: u32| mid.get(&[a.min(b), a.max(b)]).copied();
        let mut tris = Vec::new();
        for &[a, b, c] in &self.triangles {
            match (m(a, b), m(b, c), m(c, a)) {
                (Some(ab), Some(bc), Some(ca)) => {
                    tris.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
                }
                (None, None, None) => tris.push([a, b, c]),
                (Some(ab), None, None) => tris.extend([[a, ab, c], [ab, b, c]]),
                (None, Some(bc), None) => tris.extend([[a, b, bc], [a, bc, c]]),
                (None, None, Some(ca)) => tris.extend([[a, b, ca], [ca, b, c]]),
                (Some(ab), Some(bc), None) => tris.extend([[a, ab, c], [ab, bc, c], [ab, b, bc]]),
                (None, Some(bc), Some(ca)) => tris.extend([[a, b, ca], [ca, b, bc], [ca, bc, c]]),
                (Some(ab), None, Some(ca)) => tris.extend([[a, ab, ca], [ab, b, c], [ab, c, ca]]),
            }
        }
        SurfaceMesh::new(vertices, uv, tris)
    }
}
