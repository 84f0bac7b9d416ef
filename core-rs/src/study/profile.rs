//! How a study judges and shapes its model: the test split its preparations make, and the talker's
//! profile (strength gains, a corrective) applied to both faces.

use super::Study;
use crate::error::{CoreError, Result};
use crate::evaluation::{Split, SplitOptions};
use crate::physics::model::Model;
use crate::preprocess::PrepareOptions;

impl Study {
    /// Sets how the next preparations split a take (None: no split). A split's preparation chooses its
    /// setup from the training part only, and the evaluation reports both parts with their floors.
    pub fn set_split(&mut self, o: Option<SplitOptions>) -> Result<()> {
        if let Some(o) = &o {
            o.validate()?;
        }
        self.split_options = o;
        Ok(())
    }

    /// Applies a talker's profile (None: the default face's physics) to the default face and to the
    /// adapted one; the targets stay (the geometry is unchanged), the inversion is dropped. On error
    /// nothing changes.
    pub fn set_profile(&mut self, profile: Option<crate::calibrate::Profile>) -> Result<()> {
        let cfg = match &profile {
            Some(p) => p.apply(&self.base)?,
            None => self.base.clone(),
        };
        let generic = Model::new(&cfg)?;
        let adapted = match &self.adapted {
            Some(a) => {
                let mut c = cfg.clone();
                c.adapt = a.config.adapt.clone();
                Some(Model::new(&c)?)
            }
            None => None,
        };
        let field = self.spread_field(profile.as_ref(), adapted.as_ref().unwrap_or(&generic))?;
        let plain = match (&profile, self.plain.take()) {
            (None, _) => None,
            (Some(_), Some(p)) => Some(p),
            (Some(_), None) => Some(Model::new(&self.base)?),
        };
        (self.generic, self.adapted, self.profile, self.field, self.plain) = (generic, adapted, profile, field, plain);
        self.inversion = None;
        self.trail.clear();
        Ok(())
    }

    /// A profile's corrective spread over every epidermal node of `face`.
    pub(crate) fn spread_field(
        &self,
        profile: Option<&crate::calibrate::Profile>,
        face: &Model,
    ) -> Result<Option<crate::calibrate::corrective::Field>> {
        let Some(f) = profile.and_then(|p| p.corrective.as_ref()) else { return Ok(None) };
        if let Some(v) = f.nodes.iter().find(|&&v| v as usize >= face.ns) {
            return Err(CoreError::arg(
                "profile.corrective",
                format!("node {v} is not an epidermal node (0 … {})", face.ns - 1),
            ));
        }
        Ok(Some(f.spread(face, &(0..face.ns as u32).collect::<Vec<_>>())?))
    }

    /// The model config the study was made on, before any profile or adaptation: what another study of
    /// the same recording starts from.
    pub fn base_config(&self) -> &crate::physics::config::ModelConfig {
        &self.base
    }

    /// The profile's corrective spread over every epidermal node (indexed by node), if it has one: what
    /// the evaluation adds to the physics' nodes.
    pub fn corrective(&self) -> Option<&crate::calibrate::corrective::Field> {
        self.field.as_ref()
    }

    /// The profile applied, if any.
    pub fn profile(&self) -> Option<&crate::calibrate::Profile> {
        self.profile.as_ref()
    }

    /// The split the last preparation made, if any.
    pub fn split(&self) -> Option<Split> {
        self.split
    }

    /// The split of the frames `o` will prepare from `raw` (at the output rate), and the options with
    /// `fit_until_s` at the training part's end, when a split is set.
    pub(crate) fn split_for(
        &self,
        raw: &crate::io::Trajectory,
        o: &PrepareOptions,
    ) -> Result<(Option<Split>, PrepareOptions)> {
        let Some(so) = &self.split_options else { return Ok((None, o.clone())) };
        let n = o.frame_range.map_or(raw.frames(), |[a, b]| (b + 1).saturating_sub(a));
        let rate_out = o.rate_hz.unwrap_or(self.generic.config.integrator.frame_rate_hz);
        let same = (raw.rate_hz - rate_out).abs() <= 1e-9 && o.time_scale == 1.0;
        let nout =
            if same { n } else { crate::preprocess::signal::resampled_frames(n, raw.rate_hz, rate_out, o.time_scale) };
        let split = Split::new(nout, rate_out, so)?;
        let until = (split.train[1].saturating_sub(1)) as f64 / rate_out / o.time_scale;
        Ok((
            Some(split),
            PrepareOptions { fit_until_s: Some(o.fit_until_s.map_or(until, |t| t.min(until))), ..o.clone() },
        ))
    }
}
