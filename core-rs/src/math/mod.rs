//! The ground math under the physics and the data: the sparse and dense solvers ([`linalg`], its
//! fill-reducing orderings in `ordering`), the
//! default face's mesh and its geometry ([`mesh`]), the thin-plate spline ([`warp`]), a prism's volume
//! ([`prism`]), two-lane f64 arithmetic that keeps each lane's bits (`lanes`), the fit metrics of the paper ([`metrics`]) and vector lengths with the hardware square root
//! ([`vector`]). Depends on nothing else of the crate.

pub(crate) mod lanes;
pub mod linalg;
pub mod mesh;
pub mod metrics;
mod ordering;
pub mod prism;
pub mod vector;
pub mod warp;
