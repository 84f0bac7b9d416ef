//! The physical face: its parameters ([`config`]), the three-layer tissue, muscles and jaw built from
//! them ([`model`]), the force laws ([`hill`], [`forces`]), one data frame of simulation ([`integrator`]
//! over the explicit [`force_pass`], with the muscles' implicit damping), state snapshots, the probes
//! and convenience owner the tests and the CLI drive it with ([`probe`], [`face`]), and a forward
//! frame's per-phase profile ([`profile`]). Depends on [`crate::math`] only.

pub mod config;
pub mod face;
pub mod force_pass;
pub mod forces;
pub mod hill;
pub mod integrator;
pub mod model;
pub(crate) mod muscle_damping;
pub mod probe;
pub mod profile;
pub mod regions;
pub mod snapshot;
