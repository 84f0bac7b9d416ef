//! Reading a config: [`ModelConfig::from_json`] (the JSON path of a bad field in the error, the
//! integrator's share taken from the muscle set when left out) and [`ModelConfig::validate`] (every
//! value against the bounds its field's doc comment in `mod.rs` gives).

use super::{ModelConfig, MuscleKind, CONFIG_VERSION, MAX_CONTROLS};
use crate::error::{CoreError, Result};
use serde::Deserialize;

fn check(field: &str, v: f64, lo: f64, hi: f64, lo_open: bool, unit: &str) -> Result<()> {
    if !v.is_finite() {
        return Err(CoreError::config(field, format!("must be a finite number, got {v}")));
    }
    let below = if lo_open { v <= lo } else { v < lo };
    if below || v > hi {
        let l = if lo_open { "(" } else { "[" };
        return Err(CoreError::config(field, format!("must be in {l}{lo}, {hi}] {unit}, got {v}")));
    }
    Ok(())
}

impl ModelConfig {
    /// Parses and validates a JSON config. Errors name the JSON path of the offending field.
    ///
    /// The integrator's `implicit_factor` and `implicit_sphincter_damping` depend on the muscles' forces
    /// ([`crate::MuscleSet::implicit_factor`]): when the file leaves one out and its muscles are exactly one of
    /// the sets, that set's value is taken rather than the whole face's default, so a config of the
    /// paper's muscles written before model 0.4.0 (without those fields) still runs the paper's
    /// integrator instead of the whole face's.
    pub fn from_json(text: &str) -> Result<Self> {
        let mut cfg: ModelConfig = crate::error::from_json_path(text).map_err(|(path, why)| {
            let field = if path == "." || path.is_empty() { "(root)".to_string() } else { path };
            CoreError::config(field, why)
        })?;
        // which of the two the file gives (a small probe, not a `serde_json::Value`: 7 KB less wasm)
        #[derive(Deserialize, Default)]
        #[serde(default)]
        struct Given {
            implicit_factor: Option<serde::de::IgnoredAny>,
            implicit_sphincter_damping: Option<serde::de::IgnoredAny>,
        }
        #[derive(Deserialize)]
        struct Probe {
            #[serde(default)]
            integrator: Given,
        }
        if let (Some(set), Ok(p)) = (cfg.muscle_set(), serde_json::from_str::<Probe>(text)) {
            if p.integrator.implicit_factor.is_none() {
                cfg.integrator.implicit_factor = set.implicit_factor();
            }
            if p.integrator.implicit_sphincter_damping.is_none() {
                cfg.integrator.implicit_sphincter_damping = set.implicit_sphincter_damping();
            }
        }
        cfg.validate(crate::math::mesh::SurfaceMesh::canonical_face().len())?;
        Ok(cfg)
    }

    /// Checks every value against its bounds; `n_vertices` bounds the landmark ids.
    pub fn validate(&self, n_vertices: usize) -> Result<()> {
        self.validate_controls()?;
        self.validate_tissue()?;
        self.validate_hill()?;
        self.validate_muscles(n_vertices)?;
        self.validate_eyes()?;
        self.validate_jaw()?;
        self.validate_adapt(n_vertices)?;
        self.validate_integrator()
    }

    /// The version read, and the controls: 1 … MAX_CONTROLS, each named once.
    fn validate_controls(&self) -> Result<()> {
        if self.version != CONFIG_VERSION {
            return Err(CoreError::config(
                "version",
                format!("this build reads version {CONFIG_VERSION}, got {}", self.version),
            ));
        }
        if self.controls.is_empty() || self.controls.len() > MAX_CONTROLS {
            return Err(CoreError::config(
                "controls",
                format!("must name 1 … {MAX_CONTROLS} controls, got {}", self.controls.len()),
            ));
        }
        for (c, name) in self.controls.iter().enumerate() {
            if name.trim().is_empty() || self.controls[..c].contains(name) {
                return Err(CoreError::config(format!("controls[{c}]"), format!("`{name}` is empty or named twice")));
            }
        }
        Ok(())
    }

    /// The mesh's refinement and the tissue's constants.
    fn validate_tissue(&self) -> Result<()> {
        if let Some(y) = self.mesh.refine_below_y_m {
            check("mesh.refine_below_y_m", y, -0.1, 0.1, false, "m")?;
        }
        let t = &self.tissue;
        check("tissue.node_mass_kg", t.node_mass_kg, 1e-6, 0.1, false, "kg")?;
        check("tissue.link_damping_kg_per_s", t.link_damping_kg_per_s, 0.0, 10.0, false, "kg/s")?;
        check("tissue.epidermis_n_per_m", t.epidermis_n_per_m, 0.0, 1e5, true, "N/m")?;
        check("tissue.dermal_alpha_n_per_m", t.dermal_alpha_n_per_m, 0.0, 1e5, true, "N/m")?;
        check("tissue.dermal_beta_n_per_m", t.dermal_beta_n_per_m, t.dermal_alpha_n_per_m, 1e5, false, "N/m (β ≥ α)")?;
        check("tissue.dermal_strain_threshold", t.dermal_strain_threshold, 0.001, 2.0, false, "")?;
        check("tissue.fascia_n_per_m", t.fascia_n_per_m, 0.0, 1e5, true, "N/m")?;
        check("tissue.muscle_layer_n_per_m", t.muscle_layer_n_per_m, 0.0, 1e5, true, "N/m")?;
        check("tissue.volume_modulus_pa", t.volume_modulus_pa, 0.0, 1e8, false, "Pa")?;
        check("tissue.restoration_n_per_m", t.restoration_n_per_m, 0.0, 1e5, false, "N/m")?;
        check("tissue.thickness_scale", t.thickness_scale, 0.2, 3.0, false, "")?;
        check("tissue.dermal_fraction", t.dermal_fraction, 0.1, 0.9, false, "")?;
        check("tissue.normal_smoothing_passes", t.normal_smoothing_passes as f64, 0.0, 200.0, false, "")?;
        check("tissue.skull_clearance_fraction", t.skull_clearance_fraction, 0.0, 0.9, false, "")?;
        Ok(())
    }

    /// The Hill muscle model's constants.
    fn validate_hill(&self) -> Result<()> {
        let h = &self.hill;
        check("hill.gamma", h.gamma, 0.01, 10.0, false, "")?;
        check("hill.k_pe", h.k_pe, 0.1, 20.0, false, "")?;
        check("hill.eps0", h.eps0, 0.01, 5.0, false, "")?;
        check("hill.a_f", h.a_f, 0.01, 5.0, false, "")?;
        check("hill.f_len", h.f_len, 1.0, 3.0, false, "")?;
        check("hill.v_max_per_s", h.v_max_per_s, 0.1, 100.0, false, "1/s")?;
        check("hill.tau_s", h.tau_s, 1e-4, 1.0, false, "s")?;
        Ok(())
    }

    /// Every muscle: its name, its control, its force, its landmarks (vertices of the face); every control drives a muscle.
    fn validate_muscles(&self, n_vertices: usize) -> Result<()> {
        if self.muscles.is_empty() {
            return Err(CoreError::config("muscles", "at least one muscle is needed"));
        }
        let nv = n_vertices as u32;
        let lm = |field: String, id: u32| -> Result<()> {
            if id >= nv {
                Err(CoreError::config(field, format!("landmark id {id} is not a vertex of the {nv}-vertex face mesh")))
            } else {
                Ok(())
            }
        };
        for (k, m) in self.muscles.iter().enumerate() {
            let f = |s: &str| format!("muscles[{k}].{s}");
            if m.name.trim().is_empty() {
                return Err(CoreError::config(f("name"), "must not be empty"));
            }
            if m.control >= self.controls.len() {
                return Err(CoreError::config(
                    f("control"),
                    format!(
                        "must be 0..{} (one of the {} controls), got {}",
                        self.controls.len().saturating_sub(1),
                        self.controls.len(),
                        m.control
                    ),
                ));
            }
            check(&f("f_max_n"), m.f_max_n, 0.0, 100.0, true, "N")?;
            check(&f("zone_radius_mm"), m.zone_radius_mm, 0.0, 30.0, false, "mm")?;
            check(&f("protrusion"), m.protrusion, 0.0, 2.0, false, "")?;
            match m.kind {
                MuscleKind::Linear => {
                    let o = m.origin.ok_or_else(|| {
                        CoreError::config(f("origin"), "missing field `origin` (required for a linear muscle)")
                    })?;
                    let i = m.insertion.ok_or_else(|| {
                        CoreError::config(f("insertion"), "missing field `insertion` (required for a linear muscle)")
                    })?;
                    lm(f("origin"), o)?;
                    lm(f("insertion"), i)?;
                }
                MuscleKind::Sphincter => {
                    if m.chain.len() < 2 {
                        return Err(CoreError::config(f("chain"), "a sphincter needs at least 2 landmark ids"));
                    }
                    for (q, &id) in m.chain.iter().enumerate() {
                        lm(format!("muscles[{k}].chain[{q}]"), id)?;
                    }
                }
            }
        }
        for (c, name) in self.controls.iter().enumerate() {
            if !self.muscles.iter().any(|m| m.control == c) {
                return Err(CoreError::config(
                    format!("controls[{c}]"),
                    format!("no muscle is driven by control `{name}` (a command nothing obeys cannot be inverted)"),
                ));
            }
        }
        Ok(())
    }

    /// The eyes and lids, when the face has them.
    fn validate_eyes(&self) -> Result<()> {
        if let Some(e) = &self.eyes {
            check("eyes.radius_mm", e.radius_mm, 5.0, 20.0, false, "mm")?;
            check("eyes.lid_binding", e.lid_binding, 0.001, 1.0, false, "")?;
            check("eyes.clearance_mm", e.clearance_mm, 0.0, 3.0, false, "mm")?;
            check("eyes.lid_thickness_mm", e.lid_thickness_mm, 0.5, 6.0, false, "mm")?;
            check("eyes.lid_skin_stiffness", e.lid_skin_stiffness, 0.01, 1.0, false, "")?;
        }
        Ok(())
    }

    /// The jaw: its axis, its region, its ranges and speeds.
    fn validate_jaw(&self) -> Result<()> {
        let j = &self.jaw;
        for (q, v) in j.axis_point_m.iter().enumerate() {
            check(&format!("jaw.axis_point_m[{q}]"), *v, -1.0, 1.0, false, "m")?;
        }
        for (q, v) in j.axis_dir.iter().enumerate() {
            check(&format!("jaw.axis_dir[{q}]"), *v, -1.0, 1.0, false, "")?;
        }
        if j.axis_dir.iter().map(|v| v * v).sum::<f64>() < 1e-12 {
            return Err(CoreError::config("jaw.axis_dir", "must not be the zero vector"));
        }
        check("jaw.boundary_y_m", j.boundary_y_m, -0.2, 0.2, false, "m")?;
        check("jaw.band_m", j.band_m, 1e-4, 0.05, false, "m")?;
        check("jaw.lateral_rise", j.lateral_rise, -5.0, 5.0, false, "")?;
        check("jaw.smoothing_passes", j.smoothing_passes as f64, 0.0, 100.0, false, "")?;
        check("jaw.angle_range_deg[0]", j.angle_range_deg[0], -90.0, 90.0, false, "deg")?;
        check("jaw.angle_range_deg[1]", j.angle_range_deg[1], j.angle_range_deg[0], 90.0, false, "deg (≥ min)")?;
        check("jaw.max_speed_deg_per_s", j.max_speed_deg_per_s, 1.0, 5000.0, false, "deg/s")?;
        for (q, v) in j.protrusion_dir.iter().enumerate() {
            check(&format!("jaw.protrusion_dir[{q}]"), *v, -1.0, 1.0, false, "")?;
        }
        check("jaw.protrusion_range_mm[0]", j.protrusion_range_mm[0], -20.0, 0.0, false, "mm (≤ 0: rest is in range)")?;
        check("jaw.protrusion_range_mm[1]", j.protrusion_range_mm[1], 0.0, 20.0, false, "mm (≥ 0)")?;
        check("jaw.lateral_range_mm[0]", j.lateral_range_mm[0], -20.0, 0.0, false, "mm (≤ 0: rest is in range)")?;
        check("jaw.lateral_range_mm[1]", j.lateral_range_mm[1], 0.0, 20.0, false, "mm (≥ 0)")?;
        check("jaw.max_shift_speed_mm_per_s", j.max_shift_speed_mm_per_s, 1.0, 5000.0, false, "mm/s")?;
        Ok(())
    }

    /// The adaptation's landmarks: at least 4, each on an epidermal node, in metres.
    fn validate_adapt(&self, n_vertices: usize) -> Result<()> {
        if let Some(a) = &self.adapt {
            check("adapt.smoothing_m", a.smoothing_m, 0.0, 0.1, false, "m")?;
            if a.landmarks.len() < 4 {
                return Err(CoreError::config(
                    "adapt.landmarks",
                    format!("{} landmarks: at least 4 are needed", a.landmarks.len()),
                ));
            }
            for (q, (node, p)) in a.landmarks.iter().enumerate() {
                if *node as usize >= n_vertices {
                    return Err(CoreError::config(
                        format!("adapt.landmarks[{q}]"),
                        format!("node {node} is not an epidermal node (0 … {})", n_vertices - 1),
                    ));
                }
                for (k, v) in p.iter().enumerate() {
                    check(&format!("adapt.landmarks[{q}][1][{k}]"), *v, -1.0, 1.0, false, "m")?;
                }
            }
        }
        Ok(())
    }

    /// The integrator: the frame rate, the implicit factor, the substeps.
    fn validate_integrator(&self) -> Result<()> {
        let i = &self.integrator;
        check("integrator.frame_rate_hz", i.frame_rate_hz, 1.0, 2000.0, false, "Hz")?;
        check("integrator.implicit_factor", i.implicit_factor, 0.5, 2.0, false, "")?;
        check("integrator.substeps_per_frame", i.substeps_per_frame as f64, 1.0, 2000.0, false, "")?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::MuscleSet;
    use super::*;

    #[test]
    fn a_config_without_the_integrators_share_takes_its_muscle_sets() {
        // the paper's muscles without `implicit_factor` / `implicit_sphincter_damping` (as written
        // before model 0.4.0): the paper's integrator, not the whole face's default
        let paper = ModelConfig::with_muscles(MuscleSet::Paper);
        let mut v = serde_json::to_value(&paper).unwrap();
        let i = v["integrator"].as_object_mut().unwrap();
        i.remove("implicit_factor");
        i.remove("implicit_sphincter_damping");
        let old = ModelConfig::from_json(&v.to_string()).unwrap();
        assert_eq!((old.integrator.implicit_factor, old.integrator.implicit_sphincter_damping), (0.5, false));
        assert_eq!(old, paper);
        // given, they are kept; the whole face and a hand-made set keep the default
        v["integrator"]["implicit_factor"] = 1.0.into();
        assert_eq!(ModelConfig::from_json(&v.to_string()).unwrap().integrator.implicit_factor, 1.0);
        let face = ModelConfig::from_json(r#"{"version": 1, "integrator": {"frame_rate_hz": 60}}"#).unwrap();
        assert_eq!((face.integrator.implicit_factor, face.integrator.implicit_sphincter_damping), (1.5, true));
        let mut hand = serde_json::to_value(&paper).unwrap();
        hand["muscles"][0]["f_max_n"] = 2.0.into();
        hand["integrator"].as_object_mut().unwrap().remove("implicit_factor");
        assert_eq!(ModelConfig::from_json(&hand.to_string()).unwrap().integrator.implicit_factor, 1.5);
    }
}
