//! Marker data in: one trajectory type and an adapter per format (issue #4; TRC so far).

pub mod trc;

use crate::error::{CoreError, Result};
use serde::Serialize;

/// Length unit of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Units {
    /// Millimetres.
    Mm,
    /// Centimetres.
    Cm,
    /// Metres.
    M,
}

impl Units {
    /// Parses a unit field ("mm", "  mm", "cm", "m", "meters", …).
    pub fn parse(s: &str) -> Option<Units> {
        match s.trim().to_ascii_lowercase().as_str() {
            "mm" | "millimeters" | "millimetres" => Some(Units::Mm),
            "cm" | "centimeters" | "centimetres" => Some(Units::Cm),
            "m" | "meters" | "metres" => Some(Units::M),
            _ => None,
        }
    }
    /// Metres per unit.
    pub fn to_metres(self) -> f64 {
        match self {
            Units::Mm => 1e-3,
            Units::Cm => 1e-2,
            Units::M => 1.0,
        }
    }
    /// The unit's usual spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Units::Mm => "mm",
            Units::Cm => "cm",
            Units::M => "m",
        }
    }
}

/// A marker recording: frames × markers × 3 coordinates in the file's units, missing = NaN.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trajectory {
    /// Marker names, unique.
    pub names: Vec<String>,
    /// Frame rate (Hz).
    pub rate_hz: f64,
    /// Units of `data`.
    pub units: Units,
    /// Coordinates, frame-major: `data[(frame * markers + marker) * 3 + axis]`.
    pub data: Vec<f64>,
    /// Things worth knowing that are not errors (e.g. fewer frames than the header declares).
    pub warnings: Vec<String>,
}

impl Trajectory {
    /// Number of markers.
    pub fn markers(&self) -> usize {
        self.names.len()
    }
    /// Number of frames.
    pub fn frames(&self) -> usize {
        if self.names.is_empty() {
            0
        } else {
            self.data.len() / (3 * self.names.len())
        }
    }
    /// Number of missing samples (a marker in a frame with any NaN coordinate).
    pub fn missing_samples(&self) -> usize {
        self.data.chunks(3).filter(|p| p.iter().any(|v| v.is_nan())).count()
    }
    /// Checks the invariants every adapter must deliver.
    pub fn validate(&self) -> Result<()> {
        if self.names.is_empty() {
            return Err(CoreError::Decode { what: "trajectory".into(), reason: "no marker".into() });
        }
        let mut seen = std::collections::BTreeSet::new();
        for n in &self.names {
            if !seen.insert(n.as_str()) {
                return Err(CoreError::Decode { what: "trajectory".into(), reason: format!("duplicate marker name `{n}`") });
            }
        }
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            return Err(CoreError::Decode { what: "trajectory".into(), reason: format!("frame rate must be a positive number, got {}", self.rate_hz) });
        }
        if self.data.len() % (3 * self.names.len()) != 0 {
            return Err(CoreError::Decode { what: "trajectory".into(), reason: "data is not frames × markers × 3".into() });
        }
        if self.data.iter().any(|v| v.is_infinite()) {
            return Err(CoreError::Decode { what: "trajectory".into(), reason: "infinite coordinate".into() });
        }
        Ok(())
    }
}
