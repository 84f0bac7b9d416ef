//! The benchmark's calls: a random drive stepped frame by frame from JavaScript (`npm run bench` times
//! each frame there) and the forward frame's per-phase profile timed by the page's clock
//! (`physics::profile`; natively `facedyn bench-forward --json`'s `profile`).
#![allow(non_snake_case)]

use super::{js, to_json, Engine};
use crate::error::CoreError;
use wasm_bindgen::prelude::*;

#[wasm_bindgen]
extern "C" {
    /// `performance.now()`: ms, monotonic (the page's and Node's clock).
    #[wasm_bindgen(js_namespace = performance, js_name = now)]
    fn performance_now() -> f64;
}

#[wasm_bindgen]
impl Engine {
    /// Prepares the shared random drive for `stepPrepared` (benchmarks time each frame from JS).
    pub fn prepareRandomDrive(&mut self, frames: u32, seed: u32) {
        self.drive = crate::physics::probe::random_drive(
            frames as usize,
            seed as u64,
            self.study.model().jaw.range[1],
            self.study.model().nc(),
        );
    }

    /// Steps frame `k` of the prepared drive.
    pub fn stepPrepared(&mut self, k: u32) -> Result<(), JsError> {
        let k = k as usize;
        if k >= self.drive.0.len() {
            return Err(js(CoreError::arg("k", format!("the prepared drive has {} frames", self.drive.0.len()))));
        }
        let (c, j) = (self.drive.0[k].clone(), self.drive.1[k]);
        self.stepFrame(&c, j)
    }

    /// The forward frame's time by phase over `frames` frames of the benchmark's random drive (seed 7)
    /// from rest on this engine's model, as JSON (`physics::probe::ForwardProfile`: `frames`,
    /// `phases_ms`, `total_ms`); the engine's own state is not touched. Bounds: 1 … 100,000 frames.
    pub fn forwardProfileJson(&self, frames: u32) -> Result<String, JsError> {
        if !(1..=100_000).contains(&frames) {
            return Err(js(CoreError::arg("frames", format!("{frames}: expected 1 … 100000"))));
        }
        let p =
            crate::physics::probe::profile_forward(self.study.model(), frames as usize, performance_now).map_err(js)?;
        to_json(&p)
    }
}
