//! Stimulus links for the page: `encodeLink`, `decodeLink` and `linkSetupJson`, free functions (no
//! engine is needed; the page's worker, its embeddable player and the jsPsych example call them). The
//! stimulus's fields cross as the link's own header JSON (`web/src/worker/link-codec.ts` maps it to the
//! page's `Stimulus`), its series as Float64Arrays.

use super::js;
use crate::link::{self, Stimulus};
use wasm_bindgen::prelude::*;

/// A stimulus as its link holds it (quantised), with the link's hash (`s=1.…`, without `#`).
#[wasm_bindgen]
pub struct LinkData {
    hash: String,
    header: String,
    s: Stimulus,
}

#[wasm_bindgen]
impl LinkData {
    /// The hash (`s=1.…`).
    #[wasm_bindgen(getter)]
    pub fn hash(&self) -> String {
        self.hash.clone()
    }
    /// The link's header (JSON): model, rate, frames, muscle set, face, command scale, view,
    /// manipulations.
    #[wasm_bindgen(getter, js_name = headerJson)]
    pub fn header_json(&self) -> String {
        self.header.clone()
    }
    /// frames × controls, frame-major.
    #[wasm_bindgen(getter)]
    pub fn commands(&self) -> Vec<f64> {
        self.s.commands.clone()
    }
    /// The jaw's angle per frame (rad).
    #[wasm_bindgen(getter)]
    pub fn jaw(&self) -> Vec<f64> {
        self.s.jaw.clone()
    }
    /// The jaw's translation, 2 per frame (m), when it translates.
    #[wasm_bindgen(getter, js_name = jawShift)]
    pub fn jaw_shift(&self) -> Option<Vec<f64>> {
        self.s.jaw_shift.clone()
    }
    /// The head's motion, 7 per frame, when re-applied.
    #[wasm_bindgen(getter)]
    pub fn head(&self) -> Option<Vec<f64>> {
        self.s.head.clone()
    }
}

fn data(hash: String, s: Stimulus) -> Result<LinkData, JsError> {
    Ok(LinkData { hash, header: link::header_json(&s).map_err(js)?, s })
}

/// The link of a stimulus (its fields as a link's header has them: `headerJson`), and the stimulus
/// quantised as the link holds it (what the page then plays).
#[wasm_bindgen(js_name = encodeLink)]
pub fn encode_link(
    header_json: &str,
    commands: Vec<f64>,
    jaw: Vec<f64>,
    jaw_shift: Option<Vec<f64>>,
    head: Option<Vec<f64>>,
) -> Result<LinkData, JsError> {
    let meta = link::meta_from_header(header_json).map_err(js)?;
    let s = Stimulus { meta, commands, jaw, jaw_shift, head };
    let hash = link::encode(&s).map_err(js)?;
    data(hash, link::quantize(&s).map_err(js)?)
}

/// The stimulus of a link's hash (with or without `#`) for the model `modelVersion` at `rateHz`; an
/// error says what is wrong with the link.
#[wasm_bindgen(js_name = decodeLink)]
pub fn decode_link(hash: &str, model_version: &str, rate_hz: f64) -> Result<LinkData, JsError> {
    let s = link::decode(hash, model_version, rate_hz).map_err(js)?;
    data(hash.strip_prefix('#').unwrap_or(hash).to_string(), s)
}

/// `{"muscles": …, "face": …|null}`, what a link needs built before it plays; `null` when the hash is
/// not a readable link.
#[wasm_bindgen(js_name = linkSetupJson)]
pub fn link_setup_json(hash: &str) -> String {
    match link::setup(hash) {
        Some((m, face)) => serde_json::json!({"muscles": m.name(), "face": face}).to_string(),
        None => "null".into(),
    }
}
