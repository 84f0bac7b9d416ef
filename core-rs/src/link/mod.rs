//! Stimulus links: the one implementation of the format, used by the batch, Python and — through the
//! wasm functions `encodeLink` / `decodeLink` / `linkSetupJson` — the page, its embeddable player and
//! the jsPsych example.
//!
//! A link is the page's address with the hash `#s=1.<base64url>`: base64url (no padding) of a raw
//! DEFLATE stream of the payload
//!
//! - `"FDST"`, the format version (1),
//! - the header's length as a zigzag varint, then the header: UTF-8 JSON with `model` (`id`,
//!   `version`), `rate_hz`, `frames`, `command_scale` (0 … 3), `view` (`mode` face or points;
//!   optional `background` `#rrggbb`, `dotPx` 1 … 20, `dots` a region), `manipulation` (shown to the
//!   user: `amplitude`, `timeScale`, `frameRange`, `lowpassHz`, `source`); when not the paper's set,
//!   `muscles` and `controls`; optional `face` (the talker's: landmarks and smoothing), `jaw_shift:
//!   true` (the 3-DOF jaw translates), `head_motion: true` (the recording's head motion re-applied),
//!   `profile` (the talker's calibration the stimulus plays with: strength gains and a corrective, as
//!   `facedyn calibrate --out` writes it, its numbers exact);
//! - the series, each as zigzag varints of the differences between successive quantised values (from
//!   0): every control's commands (quantum 1e-4), the jaw's angle (1e-5 rad), with `jaw_shift` its
//!   protrusion then its lateral shift (1e-6 m), with `head_motion` the head pose's 7 components (unit
//!   quaternion x y z w, then translation in m; 1e-6).
//!
//! The jaw's series are quantised so that no frame steps further than the original did (the model
//! speed-limits the jaw: a trace turned at the limit must not round past it). Decoding is bounded: at
//! most [`MAX_LINK_CHARS`] characters, [`MAX_INFLATED`] bytes inflated (a deflate bomb stops there),
//! [`MAX_FRAMES`] frames; every field is checked, and a problem is a [`CoreError::Link`] saying what.
//! Opening a link replays the animation exactly: the forward simulation is deterministic.

mod decode;
mod encode;
#[cfg(test)]
mod tests;

pub use decode::{decode, meta_from_header, setup};
pub use encode::{encode, header_json, quantize};

use crate::error::CoreError;
use crate::physics::config::{AdaptConfig, MuscleSet};
use crate::physics::regions::REGIONS;

/// Link format version.
pub const LINK_VERSION: u8 = 1;
/// The model a link replays on.
pub const MODEL_ID: &str = "facedyn-default-face";
/// Command quantum: 1e-4 of full activation.
pub const CMD_SCALE: f64 = 10_000.0;
/// Jaw angle quantum: 1e-5 rad (0.00057°).
pub const JAW_SCALE: f64 = 100_000.0;
/// Jaw translation quantum: 1e-6 m.
pub const SHIFT_SCALE: f64 = 1_000_000.0;
/// Head pose quantum: 1e-6 of a unit quaternion's components (~0.0001°) and 1 µm of translation.
pub const POSE_SCALE: f64 = 1_000_000.0;
/// The longest link opened (characters after `#`).
pub const MAX_LINK_CHARS: usize = 400_000;
/// The most bytes a link may inflate to.
pub const MAX_INFLATED: usize = 8 * 1024 * 1024;
/// The most frames a link may hold: one hour at 60 Hz.
pub const MAX_FRAMES: usize = 216_000;
/// The largest jaw translation a link carries (m): the model's configurable bound (`jaw.*_range_mm`).
pub const MAX_SHIFT_M: f64 = 0.02;
/// A head pose's components: a unit quaternion's, and a translation within a metre.
pub const MAX_POSE: f64 = 1.0;
/// The longest header a link may have (bytes): a profile's corrective is most of it.
pub const MAX_HEADER: usize = 1024 * 1024;
/// Landmarks a face may have (the epidermis has 468 vertices), within a metre of the origin.
pub const MAX_LANDMARKS: usize = 468;
const MAX_LANDMARK_M: f64 = 1.0;

/// The model a stimulus is for.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelRef {
    /// [`MODEL_ID`].
    pub id: String,
    /// The crate's version ([`crate::MODEL_VERSION`]); a link of another version is refused.
    pub version: String,
}

/// How the stimulus is shown.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct View {
    /// `face` or `points` (the point-light display).
    pub mode: String,
    /// The background, `#rrggbb`; none: the page's default.
    pub background: Option<String>,
    /// The point-light dots' size (px, 1 … 20); none: the page's default.
    pub dot_px: Option<f64>,
    /// The point-light region (`lips`, `jaw`, `cheeks`, `brows`); none: the markers.
    pub dots: Option<String>,
}

/// What was done to the recording before the inversion (free-form, shown to the user; a link's missing
/// or malformed values read as the defaults).
#[derive(Debug, Clone, PartialEq)]
pub struct Manipulation {
    /// Movement amplitude scale (default 1).
    pub amplitude: f64,
    /// Time scale (default 1).
    pub time_scale: f64,
    /// The frames of the recording used (first, last), or none.
    pub frame_range: Option<[f64; 2]>,
    /// The low-pass filter's cut-off (Hz), or none.
    pub lowpass_hz: Option<f64>,
    /// The recording's name (at most 200 characters are read back).
    pub source: String,
}

impl Default for Manipulation {
    fn default() -> Self {
        Manipulation { amplitude: 1.0, time_scale: 1.0, frame_range: None, lowpass_hz: None, source: String::new() }
    }
}

/// Everything a link says besides its series (the page's `Stimulus` without its arrays; it crosses to
/// the page as the link's header JSON).
#[derive(Debug, Clone, PartialEq)]
pub struct StimulusMeta {
    /// The model it replays on.
    pub model: ModelRef,
    /// Frame rate (Hz): the model's.
    pub rate_hz: f64,
    /// The muscle set the commands drive (links without one are the paper's).
    pub muscles: MuscleSet,
    /// The talker's face the commands play on; none: the default face.
    pub face: Option<AdaptConfig>,
    /// The talker's profile (strength gains, a corrective) the commands play with; none: the default
    /// face's physics.
    pub profile: Option<crate::calibrate::Profile>,
    /// Command scale applied on replay (0 … 3).
    pub command_scale: f64,
    /// The view.
    pub view: View,
    /// The manipulations, shown to the user.
    pub manipulation: Manipulation,
}

/// A stimulus: what a link holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Stimulus {
    /// Model, rate, muscle set, face, scale, view, manipulations.
    pub meta: StimulusMeta,
    /// frames × the set's controls (frame-major).
    pub commands: Vec<f64>,
    /// The jaw's angle per frame (rad).
    pub jaw: Vec<f64>,
    /// The 3-DOF jaw's translation, 2 per frame (protrusion, lateral; m); none: the jaw only turns.
    pub jaw_shift: Option<Vec<f64>>,
    /// The recording's head motion re-applied, 7 per frame (quaternion x y z w, translation m); none:
    /// the face stays still.
    pub head: Option<Vec<f64>>,
}

impl Stimulus {
    /// The frame count (the jaw's series).
    pub fn frames(&self) -> usize {
        self.jaw.len()
    }
}

fn err(msg: impl Into<String>) -> CoreError {
    CoreError::Link(msg.into())
}

/// A number as JavaScript's `String` writes it (integers without `.0`), for messages and headers.
pub(crate) fn js_num(v: f64) -> String {
    js_integer(v).map_or_else(|| format!("{v}"), |i| i.to_string())
}

/// `v` as the integer JavaScript writes for it (no `.0`), when it is one within f64's exact range.
pub(crate) fn js_integer(v: f64) -> Option<i64> {
    (v.fract() == 0.0 && v.abs() < 9.0e15).then_some(v as i64)
}

/// Checks the view's fields (both directions use it: a link that encodes also decodes).
fn check_view(v: &View) -> crate::error::Result<()> {
    if v.mode != "face" && v.mode != "points" {
        return Err(err(format!("the link's view mode {} is not face or points", short(&v.mode, 40))));
    }
    if let Some(bg) = &v.background {
        let ok = bg.len() == 7 && bg.starts_with('#') && bg[1..].bytes().all(|b| b.is_ascii_hexdigit());
        if !ok {
            return Err(err(format!("the link's background {} is not a colour #rrggbb", short(bg, 20))));
        }
    }
    if let Some(px) = v.dot_px {
        if !(px.is_finite() && (1.0..=20.0).contains(&px)) {
            return Err(err(format!("the link's dot size {} is not between 1 and 20 px", js_num(px))));
        }
    }
    if let Some(d) = &v.dots {
        if !REGIONS.contains(&d.as_str()) {
            return Err(err(format!("the link's dot region {} is not lips, jaw, cheeks or brows", short(d, 20))));
        }
    }
    Ok(())
}

/// At most `n` characters of `s` (a message never repeats a long foreign string).
fn short(s: &str, n: usize) -> String {
    s.chars().take(n).collect()
}

/// Checks a face's shape and ranges (the core checks the warp itself when it builds the face).
fn check_face(f: &AdaptConfig) -> crate::error::Result<()> {
    let l = &f.landmarks;
    if l.len() < 4 || l.len() > MAX_LANDMARKS {
        return Err(err(format!("the link's face has {} landmarks; 4 to {MAX_LANDMARKS} are accepted", l.len())));
    }
    let mut seen = [false; MAX_LANDMARKS];
    for (k, (node, p)) in l.iter().enumerate() {
        if *node as usize >= MAX_LANDMARKS || !p.iter().all(|v| v.is_finite() && v.abs() <= MAX_LANDMARK_M) {
            return Err(err(format!(
                "the link's face landmark {k} is not [node 0…{}, [x, y, z] within ±{} m]",
                MAX_LANDMARKS - 1,
                js_num(MAX_LANDMARK_M)
            )));
        }
        if std::mem::replace(&mut seen[*node as usize], true) {
            return Err(err(format!("the link's face has node {node} twice")));
        }
    }
    let sm = f.smoothing_m;
    if !(sm.is_finite() && (0.0..=0.1).contains(&sm)) {
        return Err(err(format!("the link's face smoothing {} is not between 0 and 0.1 m", js_num(sm))));
    }
    Ok(())
}

/// Checks a profile against the muscle set it plays with: its gains' bounds and names, its corrective's
/// features and nodes.
fn check_profile(p: &crate::calibrate::Profile, muscles: MuscleSet) -> crate::error::Result<()> {
    let bad = |e: CoreError| err(format!("the link's profile: {e}"));
    p.validate().map_err(bad)?;
    let controls = muscles.controls();
    if let Some((name, _)) = p.gains.iter().find(|(n, _)| !controls.contains(n)) {
        return Err(err(format!(
            "the link's profile has a gain for {}, not a control of the {} set",
            short(name, 20),
            muscles.name()
        )));
    }
    if let Some(c) = &p.corrective {
        let f = crate::calibrate::corrective::feature_count(controls.len());
        let nodes_ok = c.nodes.iter().all(|&v| (v as usize) < MAX_LANDMARKS);
        if c.features != f || c.b.len() != 3 * c.nodes.len() * f || !nodes_ok || !c.b.iter().all(|v| v.is_finite()) {
            return Err(err(format!(
                "the link's profile's corrective is not one for the {} set ({f} features per node, nodes 0…{})",
                muscles.name(),
                MAX_LANDMARKS - 1
            )));
        }
    }
    Ok(())
}
