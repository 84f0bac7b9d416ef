//! # facedyn core
//!
//! A physical model of the face and its dynamic inversion, after Pitermann & Munhall (2001), "An
//! inverse dynamics approach to face animation", JASA 110(3):1570–1580. The layers, from the ground up:
//!
//! - [`math`]: the sparse and dense solvers, the default face's mesh, the thin-plate spline, the
//!   paper's fit metrics;
//! - [`physics`]: every parameter with its default, bounds and units ([`physics::config`]); the
//!   three-layer tissue, the muscles and the jaw ([`physics::model`]); the force laws; one data frame of
//!   simulation ([`physics::integrator`]);
//! - [`io`]: marker file formats; [`preprocess`]: from a recording to inversion targets;
//! - [`inversion`]: the solvers and the per-frame inversion; [`evaluation`]: the fit, in the talker's
//!   millimetres, with a test split and the data-only floor;
//! - [`calibrate`]: a talker's profile (strength gains, a corrective); [`emg`], [`experiment`], [`link`];
//! - [`study`]: the whole job, recording → report, behind the CLI and the `Engine` (and the
//!   calibration loop);
//! - `wasm` (feature `wasm`): the one `Engine` type exported to JavaScript.
//!
//! Units: SI and f64 inside; millimetres (the talker's) only in user-facing reports.
#![warn(missing_docs)]

// the layers, from the ground up: each depends only on those above it in this list
pub mod calibrate;
pub mod emg;
pub mod error;
pub mod evaluation;
pub mod experiment;
pub mod inversion;
pub mod io;
pub mod link;
pub mod math;
pub mod physics;
pub mod preprocess;
pub mod study;
#[cfg(feature = "wasm")]
pub mod wasm;

pub use error::{CoreError, Result};
pub use physics::config::{ModelConfig, MuscleSet, PAPER_CONTROLS};
pub use physics::face::Face;
pub use physics::integrator::{State, Workspace};
pub use physics::model::{JawPose, Model};
pub use study::Study;

/// The model version: stimulus links carry it, and a link made by another version is refused rather
/// than replayed slightly differently.
pub const MODEL_VERSION: &str = env!("CARGO_PKG_VERSION");
