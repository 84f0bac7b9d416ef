//! Calibration: the model fitted to the talker. A few physical scalars of the face (a strength gain
//! per control) are fitted to a take's training part by alternating with the inversion, and kept as a
//! [`Profile`] that applies to every take of the same talker.

pub mod corrective;
pub mod profile;

pub use profile::Profile;
