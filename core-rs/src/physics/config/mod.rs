//! The model configuration: every physical parameter with its default, bounds and units.
//!
//! A config is JSON. Only `version` is required; every other field has a default (the calibrated
//! default face), and unknown fields are rejected so that a typo is an error rather than a silent
//! default. [`ModelConfig::from_json`] reports the JSON path of the first bad field.
//!
//! Provenance tags in the docs (`docs/model-notes.md`): [S] from the paper (Pitermann &
//! Munhall 2001, "PM") or a named source, [E] an engineering value calibrated here (see the
//! calibration notes on each field and the tests in `tests/anatomy.rs`).

use serde::{Deserialize, Serialize};

mod muscles;
mod read;
pub use muscles::{
    bilateral, default_muscles, face_muscles, MuscleDef, MuscleKind, MuscleSet, Side, FACE_EXTRA_CONTROLS,
    PAPER_CONTROLS,
};

/// Most controls a config may have (the link and the snapshots store the count in a byte).
pub const MAX_CONTROLS: usize = 64;

/// The config format version this build reads.
pub const CONFIG_VERSION: u32 = 1;

/// The whole model configuration.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Config format version; must be 1. Required.
    pub version: u32,
    /// Surface mesh options.
    #[serde(default)]
    pub mesh: MeshConfig,
    /// Tissue (mass-spring) parameters.
    #[serde(default)]
    pub tissue: TissueConfig,
    /// Hill-curve constants shared by all muscles, and the activation filter.
    #[serde(default)]
    pub hill: HillConfig,
    /// Control names, in the order of the command vector (each muscle names its control by index).
    /// Default: the whole face's 20 (the paper's 7 [`PAPER_CONTROLS`] first, then [`FACE_EXTRA_CONTROLS`]).
    #[serde(default = "default_controls")]
    pub controls: Vec<String>,
    /// Muscle definitions (right-side muscle of each pair; the left one is its mirror image).
    /// Default: the whole face ([`face_muscles`]: PM's 8 pairs and 18 more); `MuscleSet::Paper` gives
    /// PM's 8 pairs alone (LLS, LAO, ZYG, DAO, DLI, MENT, OOS, OOI).
    #[serde(default = "face_muscles")]
    pub muscles: Vec<MuscleDef>,
    /// Jaw hinge.
    #[serde(default)]
    pub jaw: JawConfig,
    /// Time stepping.
    #[serde(default)]
    pub integrator: IntegratorConfig,
    /// Eyeballs and eyelids. Default: the eyes of [`EyeConfig::default`]; `null` = none (the paper's
    /// face, whose eyes are holes).
    #[serde(default = "default_eyes")]
    pub eyes: Option<EyeConfig>,
    /// The default face adapted to a talker (a thin-plate-spline warp of every layer, the muscles and the
    /// jaw hinge); absent = the default face.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adapt: Option<AdaptConfig>,
}

/// The warp of the default face to a talker: epidermal nodes and where they are on the talker at rest.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AdaptConfig {
    /// (epidermal node id, its place on the talker at rest in the model's frame, m). At least 4, not in
    /// one plane. Required.
    pub landmarks: Vec<(u32, [f64; 3])>,
    /// Smoothing λ of the thin-plate spline (m): 0 interpolates the landmarks; more lets a noisy one
    /// off. Default 0.0005. Bounds: 0 … 0.1.
    #[serde(default = "default_adapt_smoothing")]
    pub smoothing_m: f64,
}

fn default_adapt_smoothing() -> f64 {
    0.0005
}

impl ModelConfig {
    /// The default face with the muscle set `set`: its controls and muscles, and for the whole face
    /// the eyes ([`EyeConfig`]).
    pub fn with_muscles(set: MuscleSet) -> Self {
        let mut c = ModelConfig::default();
        c.set_muscles(set);
        c
    }
    /// Replaces the controls and muscles by the set's, the eyes by the set's (none for the paper's) and
    /// the integrator's implicit share and sphincter damping by those its forces need
    /// ([`MuscleSet::implicit_factor`], [`MuscleSet::implicit_sphincter_damping`]).
    pub fn set_muscles(&mut self, set: MuscleSet) {
        self.controls = set.controls();
        self.muscles = set.muscles();
        self.eyes = set.has_eyes().then(EyeConfig::default);
        self.integrator.implicit_factor = set.implicit_factor();
        self.integrator.implicit_sphincter_damping = set.implicit_sphincter_damping();
    }
    /// The muscle set this config's controls, muscles and eyes are, if they are exactly one of the sets
    /// (a hand-made config is `None`).
    pub fn muscle_set(&self) -> Option<MuscleSet> {
        [MuscleSet::Paper, MuscleSet::Face, MuscleSet::FaceBilateral].into_iter().find(|s| {
            self.controls == s.controls() && self.muscles == s.muscles() && self.eyes.is_some() == s.has_eyes()
        })
    }
}

fn default_controls() -> Vec<String> {
    MuscleSet::Face.controls()
}

fn default_eyes() -> Option<EyeConfig> {
    Some(EyeConfig::default())
}

impl Default for ModelConfig {
    fn default() -> Self {
        ModelConfig {
            version: CONFIG_VERSION,
            mesh: MeshConfig::default(),
            tissue: TissueConfig::default(),
            hill: HillConfig::default(),
            controls: default_controls(),
            muscles: face_muscles(),
            jaw: JawConfig::default(),
            integrator: IntegratorConfig::default(),
            eyes: default_eyes(),
            adapt: None,
        }
    }
}

/// Surface mesh options.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct MeshConfig {
    /// Refine (red-green midpoint split) the triangles whose centroid lies below this height (m, in
    /// the face's frame; the nose tip is at y ≈ −0.011 m, the lip corners at −0.043 m). `null` = no
    /// refinement (default). Bounds: −0.1 … 0.1 m.
    pub refine_below_y_m: Option<f64>,
}

impl Default for MeshConfig {
    fn default() -> Self {
        MeshConfig { refine_below_y_m: None }
    }
}

/// Tissue parameters (eq. 2 of PM and the terms it names).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TissueConfig {
    /// Mass of every mobile node, kg. Default 0.00023 [S:PM]. Bounds: 1e-6 … 0.1.
    pub node_mass_kg: f64,
    /// Relative-velocity damping per link, kg/s. Default 0.050 [S:PM]. Bounds: 0 … 10.
    pub link_damping_kg_per_s: f64,
    /// Epidermal (skin surface) spring constant, N/m, linear. Default 30 [E, calibrated]. Bounds: 0 < c ≤ 1e5.
    pub epidermis_n_per_m: f64,
    /// Dermal-fatty spring constant below the strain threshold (α), N/m. Default 15 [E]. Bounds: 0 < α ≤ 1e5.
    pub dermal_alpha_n_per_m: f64,
    /// Dermal-fatty spring constant above the strain threshold (β), N/m. Default 75 [E]. Bounds: α ≤ β ≤ 1e5.
    pub dermal_beta_n_per_m: f64,
    /// Strain at which dermal-fatty springs stiffen (biphasic law), dimensionless. Default 0.12 [E]. Bounds: 0.001 … 2.
    pub dermal_strain_threshold: f64,
    /// Fascia-layer surface spring constant, N/m, linear. Default 15 [E]. Bounds: 0 < c ≤ 1e5.
    pub fascia_n_per_m: f64,
    /// Muscle-layer (fascia to skull) spring constant, N/m, linear. Default 8 [E]. Bounds: 0 < c ≤ 1e5.
    pub muscle_layer_n_per_m: f64,
    /// Volume stiffness of each prism (a bulk modulus: energy ½ k (V − V₀)² / V₀), Pa. Default 10000 [E].
    /// Bounds: 0 … 1e8.
    pub volume_modulus_pa: f64,
    /// Nodal restoration spring from each fascia node to its rest place on the skull frame, N/m.
    /// Default 3 [E: docs/model-notes.md §2.5]. Bounds: 0 … 1e5.
    pub restoration_n_per_m: f64,
    /// Scale on the regional soft-tissue thickness map (5 mm forehead … 16 mm cheeks), dimensionless.
    /// Default 1. Bounds: 0.2 … 3.
    pub thickness_scale: f64,
    /// Fraction of the soft-tissue depth that is dermal-fatty (the rest is the muscle layer).
    /// Default 0.6 [E: docs/model-notes.md §2.1]. Bounds: 0.1 … 0.9.
    pub dermal_fraction: f64,
    /// Smoothing passes on the vertex normals used for the inward offsets. Default 12. Bounds: 0 … 200.
    pub normal_smoothing_passes: u32,
    /// Skull non-penetration: a fascia node is kept at least this fraction of its rest muscle-layer
    /// depth above the skull surface under it. Default 0.15. Bounds: 0 … 0.9.
    pub skull_clearance_fraction: f64,
}

impl Default for TissueConfig {
    fn default() -> Self {
        TissueConfig {
            node_mass_kg: 0.00023,
            link_damping_kg_per_s: 0.050,
            epidermis_n_per_m: 30.0,
            dermal_alpha_n_per_m: 15.0,
            dermal_beta_n_per_m: 75.0,
            dermal_strain_threshold: 0.12,
            fascia_n_per_m: 15.0,
            muscle_layer_n_per_m: 8.0,
            volume_modulus_pa: 10000.0,
            restoration_n_per_m: 3.0,
            thickness_scale: 1.0,
            dermal_fraction: 0.6,
            normal_smoothing_passes: 12,
            skull_clearance_fraction: 0.15,
        }
    }
}

/// Hill-curve constants (OpenSim Thelen 2003 defaults [S:THELEN]) and the activation filter.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct HillConfig {
    /// Width of the Gaussian active force-length curve, γ (dimensionless). Default 0.45. Bounds: 0.01 … 10.
    pub gamma: f64,
    /// Passive force-length exponential shape, k_PE. Default 5. Bounds: 0.1 … 20.
    pub k_pe: f64,
    /// Passive strain at which the passive force reaches F_max, ε₀. Default 0.6. Bounds: 0.01 … 5.
    pub eps0: f64,
    /// Force-velocity curvature, A_f. Default 0.25. Bounds: 0.01 … 5.
    pub a_f: f64,
    /// Maximum normalised lengthening force, F_len. Default 1.4. Bounds: 1 … 3.
    pub f_len: f64,
    /// Maximum shortening velocity, optimal lengths per second. Default 10. Bounds: 0.1 … 100.
    pub v_max_per_s: f64,
    /// Activation filter time constant τ of eq. (1), s. Default 0.015 [S:PM]. Bounds: 1e-4 … 1.
    pub tau_s: f64,
}

impl Default for HillConfig {
    fn default() -> Self {
        HillConfig { gamma: 0.45, k_pe: 5.0, eps0: 0.6, a_f: 0.25, f_len: 1.4, v_max_per_s: 10.0, tau_s: 0.015 }
    }
}

/// The jaw: a rotation about the condylar axis, a protrusion along the occlusal plane and a lateral
/// shift along the axis (3 DOF; a bare angle is the paper's 1-DOF hinge).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct JawConfig {
    /// A point on the hinge axis (between the condyles), m, in the face frame. Default
    /// (0, −0.008, −0.034): 1.5 cm below and 1 cm behind the face's lateral edge at landmark 234.
    pub axis_point_m: [f64; 3],
    /// Hinge axis direction (normalised internally). Default (1, 0, 0): a positive angle opens the mouth.
    pub axis_dir: [f64; 3],
    /// Height of the boundary between the maxilla and the mandible at the midline, m. Default −0.0427
    /// (between the inner lips, landmarks 13 / 14). Bounds: −0.2 … 0.2.
    pub boundary_y_m: f64,
    /// Half-width of the smooth band over which skull nodes pass from the skull to the mandible, m.
    /// Default 0.003. Bounds: 1e-4 … 0.05.
    pub band_m: f64,
    /// Rise of the boundary per metre of lateral distance beyond the lip corners (toward the ramus).
    /// Default 0.5. Bounds: −5 … 5.
    pub lateral_rise: f64,
    /// Passes of neighbour averaging of the membership along the surface mesh (see `model.rs`).
    /// Default 12. Bounds: 0 … 100.
    pub smoothing_passes: u32,
    /// Allowed jaw angles, degrees [min, max]. Default [−5, 35]: the jaw's rotation in speech (issue #10;
    /// 40 until session 8). Bounds: −90 … 90, min ≤ max.
    pub angle_range_deg: [f64; 2],
    /// Fastest jaw rotation a frame may ask for, degrees per second. Default 240: measured on the default
    /// face with a full LAO+ZYG command, jaw sweeps at 240°/s stay stable and at 360°/s the tissue at the
    /// commissures tears (the kinematic mandible outruns it). Speech jaw rotation stays well below
    /// ~150°/s. A faster frame is refused with an error naming it. Bounds: 1 … 5000.
    pub max_speed_deg_per_s: f64,
    /// Protrusion direction of the mandible, forward along the occlusal plane (made perpendicular to the
    /// axis, normalised internally). Default (0, 0, 1): the face's forward; the occlusal plane's tilt (a
    /// few degrees to the Frankfort plane) is left out [D].
    pub protrusion_dir: [f64; 3],
    /// Allowed protrusion of the mandible, mm [min, max] (negative = retrusion). Default [−3, 8]:
    /// the range of the mandible's forward–backward motion in speech [E] (REAL-DATA.md, the jaw in
    /// speech: translation of a few mm beside the rotation). Bounds: −20 … 20.
    pub protrusion_range_mm: [f64; 2],
    /// Allowed lateral shift of the mandible along the condylar axis, mm [min, max]. Default [−4, 4] [E].
    /// Bounds: −20 … 20.
    pub lateral_range_mm: [f64; 2],
    /// Fastest translation of the mandible a frame may ask for (each component), mm/s. Default 150: a
    /// 5 mm protrusion in 1/30 s [E]. Bounds: 1 … 5000.
    pub max_shift_speed_mm_per_s: f64,
}

impl Default for JawConfig {
    fn default() -> Self {
        JawConfig {
            axis_point_m: [0.0, -0.008, -0.034],
            axis_dir: [1.0, 0.0, 0.0],
            boundary_y_m: -0.0427,
            band_m: 0.003,
            lateral_rise: 0.5,
            smoothing_passes: 12,
            angle_range_deg: [-5.0, 35.0],
            max_speed_deg_per_s: 240.0,
            protrusion_dir: [0.0, 0.0, 1.0],
            protrusion_range_mm: [-3.0, 8.0],
            lateral_range_mm: [-4.0, 4.0],
            max_shift_speed_mm_per_s: 150.0,
        }
    }
}

/// The eyeballs and the eyelids. Each eye is a rigid sphere on the skull behind the eye opening of the
/// mesh (its centre on the opening's axis, set back until every eyelid node rests on or in front of
/// it); the eyelids' tissue (the lid margins and the row of vertices around them) slides on the globe
/// instead of being bound to bone, and no eyelid node may enter the sphere.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct EyeConfig {
    /// Eyeball radius, mm. Default 12 (the adult globe's axial length is ~24 mm [S: anatomy texts]).
    /// Bounds: 5 … 20.
    pub radius_mm: f64,
    /// Scale on the fascia-to-skull springs and the nodal restoration under the eyelids (the lids are
    /// held by the globe and the palpebral ligaments, not by bone), dimensionless. Default 0.05 [E].
    /// Bounds: 0.001 … 1.
    pub lid_binding: f64,
    /// Least gap between an eyelid's fascia node and the globe, mm. Default 0.3. Bounds: 0 … 3.
    pub clearance_mm: f64,
    /// Soft-tissue depth of the eyelids (skin, orbicularis and tarsus; the globe lies under it), mm.
    /// Default 1.5 [E: the upper lid is 1–2 mm thick]. Bounds: 0.5 … 6.
    pub lid_thickness_mm: f64,
    /// Scale on the epidermal and fascia membrane springs of every edge touching an eyelid vertex (the
    /// lid's skin is the body's thinnest, and the fold at the lid crease is spare skin that unfolds when
    /// the eye closes), dimensionless. Default 0.3 [E]. Bounds: 0.01 … 1.
    pub lid_skin_stiffness: f64,
}

impl Default for EyeConfig {
    fn default() -> Self {
        EyeConfig {
            radius_mm: 12.0,
            lid_binding: 0.05,
            clearance_mm: 0.3,
            lid_thickness_mm: 1.5,
            lid_skin_stiffness: 0.3,
        }
    }
}

/// Time stepping.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct IntegratorConfig {
    /// Data frame rate, Hz (one command vector and one jaw angle per frame). Default 60 [S:PM]. Bounds: 1 … 2000.
    pub frame_rate_hz: f64,
    /// Share of each element's stiffness put in the implicit matrix (K̃ = factor × K at rest; for the
    /// biphasic springs, factor × β). A mode stays stable as long as its true stiffness is at most
    /// 2 × K̃ = 2 × factor × its stiffness at rest; more adds numerical damping (a lag). Default 1.5 for
    /// the whole face, 0.5 for the paper's set ([`MuscleSet::implicit_factor`]; 0.5 for both up to
    /// model 0.3.0): the tissue stiffens under large contractions (the logarithmic compression law's
    /// k l⁰/l, the muscles' force-length slope), and with the whole face's forces calibrated to a real
    /// range of motion (`face_muscles`) every control held at full command blew up at 0.5 (`facedyn
    /// anatomy`, frame 16) and CheeksMoCap's inversion diverged at 1.0 (frame 1198). Bounds: 0.5 … 2.
    pub implicit_factor: f64,
    /// Substeps per frame. Default 6 (Δt = 2.78 ms at 60 Hz), chosen by the accuracy and cost study in
    /// `integrator.rs` (every count is stable; more is more accurate and slower). Bounds: 1 … 2000.
    pub substeps_per_frame: u32,
    /// Treat the linear muscles' force-velocity damping implicitly (one more sparse solve per substep;
    /// `Model::implicit_muscles` in `muscle_damping.rs`). Explicit, as by default, that damping (tens of
    /// kg/s at full activity on a few 0.23 g nodes) chatters at the Nyquist rate: a control held at full
    /// command leaves its insertion's fascia moving at 0.13–0.94 m/s after 0.5 s; implicit, the linear
    /// muscles come to rest (≤ 0.003 m/s; the sphincters and the muscles in the skin stay explicit —
    /// since model 0.2.0 that includes the whole face's lower-face linear muscles, so it covers the
    /// paper's set and the whole face's upper face; on model 0.2.0 with `w_size` 1e-6 the four takes
    /// came out neutral, held-out ρ 0.869 on against 0.870 off). On model 0.1.0, the four AnimFace
    /// takes (measured 2026-12-16, `facedyn invert TAKE --held-out …`): RMS median
    /// 1.48 / 2.94 / 1.58 / 2.10 mm on against 1.43 / 2.90 / 1.75 / 1.89 off (Jaw / Cheeks / Eyebrows /
    /// Nose), held-out ρ 0.873 / 0.899 / 0.794 / 0.906 against 0.869 / 0.896 / 0.779 / 0.904, at
    /// 0.74–0.86 of the frames per second: off by default until it pays. On model 0.4.0 (the whole
    /// face's forces for a real range of motion, 2026-12-18) it was tried again beside the
    /// sphincters': the brows then rose 7.7 mm in 0.5 s instead of 10 at the same force and the
    /// inversion ran at 130–140 frames/s instead of 180–210. Default false.
    pub implicit_muscle_damping: bool,
    /// Treat the sphincters' force-velocity damping implicitly (those on the fascia: the lips'
    /// orbicularis and the orbital orbicularis oculi; the eyelids' stay explicit), by the same step as
    /// `implicit_muscle_damping`. Explicit, a sphincter's damping chatters like a linear muscle's, and
    /// at the whole face's forces for a real range of motion the chatter broke the face's mirror
    /// symmetry: OOS at full command moved the upper lip's midline 0.3–0.9 mm sideways, to a side
    /// set by rounding. Implicit, every control moves the face symmetrically. Default true for the
    /// whole face, false for the paper's set ([`MuscleSet::implicit_sphincter_damping`]; false for
    /// both up to model 0.3.0, when the orbicularis implicit still let CheeksMoCap's inversion diverge
    /// at frame 446 with `implicit_factor` 0.5).
    pub implicit_sphincter_damping: bool,
}

impl Default for IntegratorConfig {
    fn default() -> Self {
        IntegratorConfig {
            frame_rate_hz: 60.0,
            implicit_factor: 1.5,
            substeps_per_frame: 6,
            implicit_muscle_damping: false,
            implicit_sphincter_damping: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every `Default N` written in a field's doc comment is the value the code sets: the docs are read
    /// from this file's source and compared with the serialised default config.
    #[test]
    fn documented_defaults_are_the_defaults() {
        let src = include_str!("mod.rs");
        let defaults = serde_json::to_value(ModelConfig::default()).unwrap();
        let sections = [
            ("TissueConfig", "tissue"),
            ("HillConfig", "hill"),
            ("JawConfig", "jaw"),
            ("IntegratorConfig", "integrator"),
        ];
        let (mut section, mut doc, mut checked) = (None, String::new(), 0);
        for line in src.lines().map(str::trim) {
            if let Some(name) = line.strip_prefix("pub struct ").and_then(|r| r.split_whitespace().next()) {
                section = sections.iter().find(|s| s.0 == name).map(|s| s.1);
                doc.clear();
            } else if let Some(d) = line.strip_prefix("///") {
                doc.push_str(d);
                doc.push(' ');
            } else if let (Some(sec), Some(field)) =
                (section, line.strip_prefix("pub ").and_then(|r| r.split(':').next()))
            {
                if let Some(pos) = doc.find("Default ") {
                    let num: String = doc[pos + 8..]
                        .chars()
                        .take_while(|c| c.is_ascii_digit() || matches!(c, '.' | '-' | 'e'))
                        .collect();
                    let num = num.trim_end_matches('.');
                    if let (Ok(want), Some(got)) = (num.parse::<f64>(), defaults[sec][field].as_f64()) {
                        assert_eq!(got, want, "{sec}.{field}: the doc says Default {want}, the code sets {got}");
                        checked += 1;
                    }
                }
                doc.clear();
            } else if !line.starts_with("#[") {
                doc.clear();
            }
        }
        assert!(checked >= 20, "only {checked} documented defaults were found to check");
    }
}
