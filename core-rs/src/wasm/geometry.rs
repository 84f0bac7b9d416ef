//! The face's geometry for the page: vertices, triangles, texture coordinates, eyes, the jaw hinge, the
//! muscles' lines, mirror partners and the point-light regions (the same `Engine` type; wasm-bindgen
//! joins its impl blocks). Split out of `wasm/mod.rs`, which keeps the engine's life, the recording and the
//! inversion.
#![allow(non_snake_case)]

use super::{js, Engine};
use crate::error::CoreError;
use wasm_bindgen::prelude::*;

#[wasm_bindgen]
impl Engine {
    /// Epidermal vertex count (length of `writePositions`'s array is 3 × this).
    pub fn vertexCount(&self) -> u32 {
        self.study.model().ns as u32
    }

    /// Each epidermal node's mirror partner: the node nearest to its rest position mirrored about the
    /// midline (x → −x); a node on the midline is its own.
    pub fn mirrorNodes(&self) -> Vec<u32> {
        let m = self.study.model();
        (0..m.ns)
            .map(|v| crate::preprocess::correspond::nearest_node(m, m.rest[v] * glam::DVec3::new(-1.0, 1.0, 1.0)).0)
            .collect()
    }

    /// The epidermal nodes of a point-light region (`lips`, `jaw`, `cheeks`, `brows`; anything else:
    /// every node), on the default face's landmarks (MediaPipe ids, both sides): the lips — within 5 mm
    /// of the orbicularis chains' landmarks; the jaw — the mandible (jaw weight ≥ 0.5) below the lips;
    /// the cheeks — within 14 mm of 50/280, 205/425, 187/411; the brows — within 7 mm of 70/300, 63/293,
    /// 105/334, 66/296, 107/336.
    pub fn regionNodes(&self, region: &str) -> Vec<u32> {
        let m = self.study.model();
        crate::physics::regions::region_nodes(m, region).unwrap_or_else(|| (0..m.ns as u32).collect())
    }

    /// Triangle indices of the epidermis, 3 per triangle.
    pub fn triangleIndices(&self) -> Vec<u32> {
        self.study.model().surface.triangles.iter().flatten().copied().collect()
    }

    /// The eyeballs of the shown face, 7 numbers each (centre x y z, radius, gaze x y z; metres), right
    /// then left; empty for a face without eyes (the paper's).
    pub fn eyes(&self) -> Vec<f64> {
        self.shown()
            .eyes
            .iter()
            .flat_map(|e| [e.center.x, e.center.y, e.center.z, e.radius, e.gaze.x, e.gaze.y, e.gaze.z])
            .collect()
    }

    /// The shown face's jaw hinge: a point on the axis then the unit axis (metres; a positive angle
    /// about it opens the mouth), then the unit protrusion direction (the lateral shift runs along the
    /// axis).
    pub fn jawHinge(&self) -> Vec<f64> {
        let j = &self.shown().jaw;
        vec![j.point.x, j.point.y, j.point.z, j.axis.x, j.axis.y, j.axis.z, j.forward.x, j.forward.y, j.forward.z]
    }

    /// Texture coordinates, 2 per epidermal vertex.
    pub fn uvs(&self) -> Vec<f32> {
        self.study.model().surface.uv.iter().flat_map(|u| [u[0] as f32, u[1] as f32]).collect()
    }

    /// Number of muscle line segments (origin→insertion, or one per chain link).
    pub fn muscleSegmentCount(&self) -> u32 {
        self.shown().muscle_segments(&self.state.x).len() as u32
    }

    /// Muscle index of each segment.
    pub fn muscleSegmentOwners(&self) -> Vec<u32> {
        self.shown().muscle_segments(&self.state.x).iter().map(|s| s.0 as u32).collect()
    }

    /// Fills `out` (6 floats per segment) with the segments' end points; returns the segment count.
    pub fn writeMuscleLines(&self, out: &mut [f32]) -> Result<u32, JsError> {
        let segs = self.shown().muscle_segments(&self.state.x);
        if out.len() != 6 * segs.len() {
            return Err(js(CoreError::arg("out", format!("expected {} values, got {}", 6 * segs.len(), out.len()))));
        }
        for (k, (_, a, b)) in segs.iter().enumerate() {
            for (c, v) in a.to_array().iter().chain(b.to_array().iter()).enumerate() {
                out[6 * k + c] = *v as f32;
            }
        }
        Ok(segs.len() as u32)
    }
}
