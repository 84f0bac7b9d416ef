//! Calibration and the test split in the page: the next preparations split the take (`setTestSplit`),
//! and the `Engine` fits a talker's profile to its prepared recording's training
//! part (`study::calibrate`), reporting each stage to a JavaScript callback that may return `false` to
//! cancel, and another engine applies the profile. The page runs the fit in a worker of its own, so
//! that Cancel can end it without touching the engine the user's work is in.
#![allow(non_snake_case)]

use super::{js, to_json, Engine};
use crate::calibrate::Profile;
use crate::inversion::track::InversionOptions;
use crate::study::CalibrateOptions;
use wasm_bindgen::prelude::*;

#[wasm_bindgen]
extern "C" {
    /// A JavaScript function `(stage: string, fraction: number) => boolean | undefined`.
    pub type Progress;
    #[wasm_bindgen(method, js_name = call)]
    fn report(this: &Progress, ctx: &JsValue, stage: &str, fraction: f64) -> JsValue;
}

#[wasm_bindgen]
impl Engine {
    /// Sets the share of the take's last frames the next preparations keep out of every fit (the setup,
    /// a calibration), with a 1-s gap before it; 0 for none. The report then gives the training and test
    /// parts beside their data-only floors. Bounds: 0 (none), or strictly between 0 and 1.
    pub fn setTestSplit(&mut self, fraction: f64) -> Result<(), JsError> {
        let o = (fraction != 0.0).then(|| crate::evaluation::SplitOptions::with_fraction(fraction));
        self.study.set_split(o).map_err(js)
    }

    /// The model config the study was made on (no profile, no adaptation), as JSON: a calibration
    /// worker's engine starts from it and prepares the same recording the same way.
    pub fn baseConfigJson(&self) -> Result<String, JsError> {
        to_json(self.study.base_config())
    }

    /// Fits a talker's profile (strength gains, the corrective) to the prepared recording's training part
    /// with `inversionOptionsJson` and `calibrateOptionsJson` (`{}`: 2 rounds of gains and the
    /// corrective), calling `progress(stage, fraction)` after each stage (`false` cancels). Returns
    /// `{"profile", "rounds", "frames"}`; the engine keeps the profile applied (on an error or a cancel,
    /// the one it had).
    pub fn calibrate(
        &mut self,
        inversion_options_json: &str,
        calibrate_options_json: &str,
        progress: &Progress,
    ) -> Result<String, JsError> {
        let opt = InversionOptions::from_json(inversion_options_json).map_err(js)?;
        let co = CalibrateOptions::from_json(calibrate_options_json).map_err(js)?;
        let mut go = |stage: &str, fraction: f64| progress.report(&JsValue::NULL, stage, fraction) != JsValue::FALSE;
        let c = crate::study::calibrate(std::slice::from_mut(&mut self.study), &opt, &co, &mut go);
        // the face was rebuilt either way (the profile fitted, or the one before it back)
        self.sync_model();
        to_json(&c.map_err(js)?)
    }

    /// Applies a talker's profile (`facedyn calibrate`'s JSON, or `calibrate`'s `profile`); `""` removes
    /// it. The targets stay; a running inversion is dropped. On error nothing changes.
    pub fn setProfileJson(&mut self, json: &str) -> Result<(), JsError> {
        let p = if json.trim().is_empty() { None } else { Some(Profile::from_json(json).map_err(js)?) };
        self.study.set_profile(p).map_err(js)?;
        self.sync_model();
        Ok(())
    }

    /// The profile applied (JSON), or `""`.
    pub fn profileJson(&self) -> String {
        self.study.profile().map(Profile::to_json).unwrap_or_default()
    }
}
