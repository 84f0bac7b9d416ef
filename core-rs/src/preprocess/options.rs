//! What `prepare` does: [`PrepareOptions`], every field with its default and bounds; `validate` names
//! the field at fault.

use super::{bad, Registration};
use crate::error::Result;
use crate::io::Units;
use serde::{Deserialize, Serialize};

/// What `prepare` does. All fields optional in JSON (`{}` = defaults).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PrepareOptions {
    /// Head markers (≥ 3) for head-motion correction; `[]` = no correction. Default (absent or null):
    /// found in the data (a rigid body of the upper face — a headband, glasses —, else the rigid set of
    /// skin relative to which the rest of the face moves least, [`super::head::head_set_upper`]).
    pub head: Option<Vec<String>>,
    /// The rest frame, 0-based: the pose the model's rest stands for (targets are displacements from
    /// it), and the head pose everything is referred to. Default (absent or null): the most neutral
    /// frame, found in the data ([`super::auto::rest_frame`]).
    pub reference_frame: Option<usize>,
    /// Anatomical frame `[origin, protrusion point, lateral point]` (e.g. the bite plane); empty = the
    /// recording's own axes (which must be Y up, X lateral, +Z toward the viewer).
    pub anatomical: Vec<String>,
    /// First and last frame kept (0-based, inclusive, in the file's frames). Default: all.
    pub frame_range: Option<[usize; 2]>,
    /// Fill gaps up to this many frames by cubic interpolation (0 = never). Default 0. Bounds 0 … 1000.
    pub fill_gaps: usize,
    /// Scale of marker motion about the rest frame (1 = as recorded). Default 1. Bounds 0 … 5.
    pub amplitude: f64,
    /// Playback time scale (2 = twice as slow, 0.5 = twice as fast). Default 1. Bounds 0.1 … 10.
    pub time_scale: f64,
    /// Zero-phase Butterworth low-pass cutoff (Hz), applied at the file's rate; None = none. Bounds:
    /// 0 < cutoff < rate / 2.
    pub lowpass_hz: Option<f64>,
    /// Rate to resample to (Hz); None = the model's frame rate.
    pub rate_hz: Option<f64>,
    /// Registration method. Default least squares.
    pub registration: Registration,
    /// Corresponded markers: name → epidermal node. Empty = suggested (nearest node, mobile region).
    pub correspondences: Vec<(String, u32)>,
    /// Markers kept out of the fit and reported apart. Default none.
    pub held_out: Vec<String>,
    /// Jaw markers whose rotation about the hinge gives the jaw angle; `[]` = the jaw kept at rest.
    /// Default (absent or null): found in the data ([`super::auto::jaw_set`]).
    pub jaw: Option<Vec<String>>,
    /// The jaw's degrees of freedom from its markers: 3 (rotation, protrusion, lateral shift — fitted
    /// when three or more jaw markers spread over ≥ 10 mm, else rotation only) or 1 (rotation only, the
    /// paper's hinge). Default 3.
    pub jaw_dof: u8,
    /// Units to assume when the file's are wrong. Default: the file's.
    pub units: Option<Units>,
    /// Adapt the model to the talker: warp the default face (every layer, the muscles, the jaw hinge) by
    /// a thin-plate spline from the tracked markers' nodes to the markers at rest, registered rigidly (no
    /// scale), and use the markers' motion unscaled. Default false.
    pub adapt: bool,
    /// The warp's smoothing λ (m). Default 0.0005. Bounds: 0 … 0.1.
    pub adapt_smoothing_m: f64,
    /// When the data show fewer than 4 landmarks ([`super::auto::landmarks`]), anchor the least-squares
    /// registration on markers whose names say what they are (see [`LANDMARK_HINTS`](super::LANDMARK_HINTS)) if at least 4
    /// are found and no correspondences are given. Default true.
    pub name_hints: bool,
    /// The data-driven setup (head set, rest frame, face axes, landmarks, jaw set, hence the
    /// registration, the correspondences and the warp) looks only at the recording's first
    /// `fit_until_s` seconds (file time, after `frame_range`'s crop); the frames after it are prepared the
    /// same way but choose nothing. What a test split sets to its training part. Default (absent or
    /// null): the whole recording. Bounds: ≥ 0 s.
    pub fit_until_s: Option<f64>,
}

impl Default for PrepareOptions {
    fn default() -> Self {
        PrepareOptions {
            head: None,
            reference_frame: None,
            anatomical: Vec::new(),
            frame_range: None,
            fill_gaps: 0,
            fit_until_s: None,
            amplitude: 1.0,
            time_scale: 1.0,
            lowpass_hz: None,
            rate_hz: None,
            registration: Registration::LeastSquares,
            correspondences: Vec::new(),
            held_out: Vec::new(),
            jaw: None,
            jaw_dof: 3,
            units: None,
            adapt: false,
            adapt_smoothing_m: 0.0005,
            name_hints: true,
        }
    }
}

impl PrepareOptions {
    /// From JSON (`{}` = defaults); an unknown or malformed field is refused with its path, then
    /// [`Self::validate`].
    pub fn from_json(text: &str) -> Result<Self> {
        let o: PrepareOptions = crate::error::from_json_fields(text, "options")?;
        o.validate()?;
        Ok(o)
    }

    /// Checks the options' own bounds (those that do not depend on the recording); the error names the
    /// field.
    pub fn validate(&self) -> Result<()> {
        if !(self.amplitude.is_finite() && (0.0..=5.0).contains(&self.amplitude)) {
            return Err(bad("amplitude", format!("{}: must be between 0 and 5", self.amplitude)));
        }
        if !(self.time_scale.is_finite() && (0.1..=10.0).contains(&self.time_scale)) {
            return Err(bad("time_scale", format!("{}: must be between 0.1 and 10", self.time_scale)));
        }
        if !matches!(self.jaw_dof, 1 | 3) {
            return Err(bad(
                "jaw_dof",
                format!(
                    "{} degrees of freedom: the jaw has 1 (rotation) or 3 (rotation, protrusion, lateral shift)",
                    self.jaw_dof
                ),
            ));
        }
        if let Some(t) = self.fit_until_s.filter(|t| !(t.is_finite() && *t >= 0.0)) {
            return Err(bad("fit_until_s", format!("{t} s: must be a time ≥ 0 s into the recording")));
        }
        if self.fill_gaps > 1000 {
            return Err(bad("fill_gaps", format!("{} frames: at most 1000", self.fill_gaps)));
        }
        if let Some(r) = self.rate_hz.filter(|r| !(r.is_finite() && *r > 0.0 && *r <= 2000.0)) {
            return Err(bad("rate_hz", format!("{r}: must be a positive rate up to 2000 Hz")));
        }
        if !(self.adapt_smoothing_m.is_finite() && (0.0..=0.1).contains(&self.adapt_smoothing_m)) {
            return Err(bad("adapt_smoothing_m", format!("{} m: must be between 0 and 0.1", self.adapt_smoothing_m)));
        }
        if let Some(f) = self.lowpass_hz.filter(|f| !(f.is_finite() && *f > 0.0)) {
            return Err(bad("lowpass_hz", format!("{f} Hz: the cutoff must be above 0")));
        }
        Ok(())
    }
}
