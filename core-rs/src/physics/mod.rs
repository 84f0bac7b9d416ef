//! The physical face: its parameters ([`config`]), the three-layer tissue, muscles and jaw built from
//! them ([`model`]), the force laws ([`hill`], [`forces`]), one data frame of simulation
//! ([`integrator`], with the muscles' implicit damping), state snapshots, and the probes and
//! convenience owner ([`probe`], [`face`]) the tests and the CLI drive it with. Depends on [`crate::math`]
//! only.

pub mod config;
pub mod face;
pub mod forces;
pub mod hill;
pub mod integrator;
pub mod model;
pub(crate) mod muscle_damping;
pub mod probe;
pub mod regions;
pub mod snapshot;
