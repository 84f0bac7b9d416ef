//! A talker's profile: the few physical scalars a calibration fitted to one talker's motion, as a
//! small file (`facedyn calibrate … --out talker.json`, `facedyn invert --profile talker.json`). It
//! changes the model, never the commands' meaning: a command stays a share of its muscles' (now the
//! talker's) maximum force in [0, 1], so amplitude scaling, retiming and another face still work.

use crate::error::{CoreError, Result};
use crate::physics::config::ModelConfig;
use serde::{Deserialize, Serialize};

/// The profile format's version.
pub const PROFILE_VERSION: u32 = 1;

/// The bounds of a strength gain: a talker's muscles from half to three times the default face's.
pub const GAIN_BOUNDS: [f64; 2] = [0.5, 3.0];

/// The bounds of a tissue scale: from a fiftieth of the default face's stiffness to three times it.
pub const TISSUE_BOUNDS: [f64; 2] = [0.02, 3.0];

/// Scales on the soft tissue's stiffness under the skin (the face's geometry is unchanged): how far a
/// muscle's pull spreads over the skin and how much the tissue resists being squeezed, so they change
/// the directions the muscles move the markers in, not only how far (a strength gain's job).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TissueScales {
    /// Scale on the muscle layer's springs (fascia to skull: `tissue.muscle_layer_n_per_m`).
    /// Bounds [`TISSUE_BOUNDS`].
    pub muscle_layer: f64,
    /// Scale on the prisms' volume modulus (`tissue.volume_modulus_pa`). Bounds [`TISSUE_BOUNDS`].
    pub volume: f64,
}

/// What a calibration fitted, and on what.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// [`PROFILE_VERSION`].
    pub version: u32,
    /// Per control (by name, the model's control order): the gain on its muscles' maximum isometric
    /// force (`f_max_n`). Default 1 for a control not listed. Bounds [`GAIN_BOUNDS`].
    pub gains: Vec<(String, f64)>,
    /// The tissue's stiffness scales; absent: the default face's tissue.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tissue: Option<TissueScales>,
    /// The recordings and frames it was fitted on, for the record (free text).
    #[serde(default)]
    pub fitted_on: Vec<String>,
    /// The command-driven corrective learned at the tracked markers' nodes
    /// ([`super::corrective`]); absent: the physics alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corrective: Option<super::corrective::Field>,
}

impl Profile {
    /// The profile that changes nothing, for these controls.
    pub fn neutral(controls: &[String]) -> Self {
        Profile {
            version: PROFILE_VERSION,
            gains: controls.iter().map(|c| (c.clone(), 1.0)).collect(),
            tissue: None,
            fitted_on: Vec::new(),
            corrective: None,
        }
    }

    /// Reads a profile from JSON, checking every field.
    pub fn from_json(text: &str) -> Result<Self> {
        let p: Profile = serde_json::from_str(text)
            .map_err(|e| CoreError::Decode { what: "profile".into(), reason: e.to_string() })?;
        p.validate()?;
        Ok(p)
    }

    /// The profile as JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Checks the version, every gain's bounds (the error names the control) and the tissue scales'.
    pub fn validate(&self) -> Result<()> {
        if self.version != PROFILE_VERSION {
            return Err(CoreError::arg(
                "profile.version",
                format!("{}: this build reads version {PROFILE_VERSION}", self.version),
            ));
        }
        for (name, g) in &self.gains {
            if !(g.is_finite() && (GAIN_BOUNDS[0]..=GAIN_BOUNDS[1]).contains(g)) {
                return Err(CoreError::arg(
                    "profile.gains",
                    format!("`{name}`: {g} is outside {} … {}", GAIN_BOUNDS[0], GAIN_BOUNDS[1]),
                ));
            }
        }
        if let Some(t) = &self.tissue {
            for (name, v) in [("muscle_layer", t.muscle_layer), ("volume", t.volume)] {
                if !(v.is_finite() && (TISSUE_BOUNDS[0]..=TISSUE_BOUNDS[1]).contains(&v)) {
                    return Err(CoreError::arg(
                        format!("profile.tissue.{name}"),
                        format!("{v} is outside {} … {}", TISSUE_BOUNDS[0], TISSUE_BOUNDS[1]),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The gain of a control (1 when not listed).
    pub fn gain(&self, control: &str) -> f64 {
        self.gains.iter().find(|(n, _)| n == control).map_or(1.0, |g| g.1)
    }

    /// `config` with the profile applied: each muscle's maximum force times its control's gain, the
    /// tissue's stiffness times its scales. A gain
    /// for a control the config does not have is an error (a profile of another muscle set).
    pub fn apply(&self, config: &ModelConfig) -> Result<ModelConfig> {
        self.validate()?;
        if let Some((name, _)) = self.gains.iter().find(|(n, _)| !config.controls.contains(n)) {
            return Err(CoreError::arg(
                "profile.gains",
                format!(
                    "`{name}` is not a control of this model ({} controls: {})",
                    config.controls.len(),
                    config.controls.join(", ")
                ),
            ));
        }
        let mut c = config.clone();
        for m in c.muscles.iter_mut() {
            m.f_max_n *= self.gain(&config.controls[m.control]);
        }
        if let Some(t) = &self.tissue {
            c.tissue.muscle_layer_n_per_m *= t.muscle_layer;
            c.tissue.volume_modulus_pa *= t.volume;
        }
        if let Some(f) = &self.corrective {
            let features = super::corrective::feature_count(config.controls.len());
            if f.features != features || f.b.len() != 3 * f.nodes.len() * features || !f.b.iter().all(|v| v.is_finite())
            {
                return Err(CoreError::arg(
                    "profile.corrective",
                    format!("{} features and {} values for {} nodes: this model needs {features} features (its controls, the jaw's 3 and a constant), finite", f.features, f.b.len(), f.nodes.len()),
                ));
            }
        }
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_profile_scales_its_controls_muscles_and_refuses_what_is_not_its() {
        let cfg = ModelConfig::default();
        let mut p = Profile::neutral(&cfg.controls);
        p.gains[0].1 = 2.0;
        let c = p.apply(&cfg).unwrap();
        for (a, b) in cfg.muscles.iter().zip(&c.muscles) {
            let g = if a.control == 0 { 2.0 } else { 1.0 };
            assert_eq!(b.f_max_n, a.f_max_n * g, "{}", a.name);
        }
        let back = Profile::from_json(&p.to_json()).unwrap();
        assert_eq!(back, p);
        p.gains[1].1 = 9.0;
        assert!(p.apply(&cfg).unwrap_err().to_string().contains(&cfg.controls[1]));
        p.gains[1] = ("NOPE".into(), 1.0);
        assert!(p.apply(&cfg).unwrap_err().to_string().contains("NOPE"));
        assert!(Profile::from_json("{\"version\": 1}").is_err(), "gains are required");
    }

    #[test]
    fn a_profile_scales_the_tissue_within_its_bounds_and_reads_back_to_the_bit() {
        let cfg = ModelConfig::default();
        let mut p = Profile::neutral(&cfg.controls);
        assert!(!p.to_json().contains("tissue"), "a profile without scales writes none (older links read the same)");
        p.tissue = Some(TissueScales { muscle_layer: 0.15, volume: 0.05 });
        let c = p.apply(&cfg).unwrap();
        assert_eq!(c.tissue.muscle_layer_n_per_m, cfg.tissue.muscle_layer_n_per_m * 0.15);
        assert_eq!(c.tissue.volume_modulus_pa, cfg.tissue.volume_modulus_pa * 0.05);
        assert_eq!(c.tissue.epidermis_n_per_m, cfg.tissue.epidermis_n_per_m, "the skin is not scaled");
        assert_eq!(Profile::from_json(&p.to_json()).unwrap(), p);
        for bad in [0.0, 5.0, f64::NAN] {
            p.tissue = Some(TissueScales { muscle_layer: 0.5, volume: bad });
            let e = p.apply(&cfg).unwrap_err().to_string();
            assert!(e.contains("profile.tissue.volume"), "{e}");
        }
    }
}
