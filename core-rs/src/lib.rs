//! # facedyn core
//!
//! A physical model of the lower face and its dynamic inversion, after Pitermann & Munhall (2001),
//! "An inverse dynamics approach to face animation", JASA 110(3):1570–1580:
//!
//! - [`mesh`]: the default face (MediaPipe canonical face, 468 vertices) and its geometry;
//! - [`config`]: every parameter with its default, bounds and units;
//! - [`model`]: the three-layer mass-spring tissue, prisms, 16 Hill muscles on 7 controls, the jaw;
//! - [`hill`]: Hill curves and the activation filter of eq. (1); [`forces`]: springs, prisms, muscles;
//! - [`integrator`]: the state, one data frame of simulation, snapshots, energy;
//! - [`linalg`]: the sparse Cholesky factor behind the implicit step;
//! - [`face`]: a convenience owner of model, workspace and state;
//! - [`io`]: marker file formats; [`preprocess`]: from a recording to inversion targets;
//! - [`inversion`]: the solvers and the per-frame inversion; [`evaluation`] and [`metrics`]: the fit;
//! - [`calibrate`]: the model fitted to a talker (a profile of strength gains);
//! - [`study`]: the whole job, recording → report, behind the CLI and the `Engine`;
//! - `wasm` (feature `wasm`): the one `Engine` type exported to JavaScript.
//!
//! Units: SI and f64 inside; millimetres only in user-facing reports.
#![warn(missing_docs)]

pub mod calibrate;
pub mod config;
pub mod emg;
pub mod error;
pub mod evaluation;
pub mod experiment;
pub mod face;
pub mod forces;
pub mod hill;
pub mod integrator;
pub mod inversion;
pub mod io;
pub mod linalg;
pub mod link;
pub mod mesh;
pub mod metrics;
pub mod model;
mod muscle_damping;
pub mod preprocess;
pub mod probe;
pub mod snapshot;
pub mod study;
pub mod warp;
#[cfg(feature = "wasm")]
pub mod wasm;

pub use config::{ModelConfig, MuscleSet, PAPER_CONTROLS};
pub use error::{CoreError, Result};
pub use face::Face;
pub use integrator::{State, Workspace};
pub use model::{JawPose, Model};
pub use study::Study;
