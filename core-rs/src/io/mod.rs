//! Marker data in: one trajectory type, an adapter per format (C3D, TRC, NDI export and float file,
//! CSV) chosen by content sniffing. Only the formats live here: what is done to a recording before the
//! inversion is in [`crate::preprocess`].

pub mod c3d;
pub mod csv;
pub mod ndi;
pub mod trc;

use crate::error::{CoreError, Result};
use serde::{Deserialize, Serialize};

/// Length unit of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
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
    /// Entries of the file that are not markers (a C3D's angles, forces, moments, powers, scalars, or a
    /// point whose unit is not a length): kept apart from `names`/`data`, shown, never tracked.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub not_markers: Vec<NotMarker>,
}

/// A file entry that is not a marker, and why it is not.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NotMarker {
    /// Its label in the file.
    pub name: String,
    /// What it is: `angle`, `force`, `moment`, `power`, `scalar`, `reaction`, or `unit <u>`.
    pub kind: String,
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
    /// What every reader ends with: implausible samples masked as missing (a warning per marker), the
    /// invariants checked, and the file refused only when no usable sample remains.
    pub fn finish(mut self) -> Result<Self> {
        self.mask_implausible();
        self.validate()?;
        if self.data.iter().all(|v| v.is_nan()) {
            return Err(CoreError::Decode {
                what: "trajectory".into(),
                reason: format!(
                    "no usable marker: all {} samples of the {} markers are missing or beyond ±{MAX_COORDINATE_M} m",
                    self.frames() * self.markers(),
                    self.markers()
                ),
            });
        }
        Ok(self)
    }

    /// Masks as missing every sample with a coordinate that is infinite or beyond ±`MAX_COORDINATE_M`
    /// (a corrupt sample, a channel that is not a marker, or the wrong units), one warning per marker
    /// naming the frames (0-based) and the count.
    pub fn mask_implausible(&mut self) {
        let (m, limit) = (self.markers(), MAX_COORDINATE_M / self.units.to_metres());
        if m == 0 || self.data.len() % (3 * m) != 0 {
            return; // validate() says what is wrong
        }
        let mut frames_of: Vec<Vec<usize>> = vec![Vec::new(); m];
        for (i, p) in self.data.chunks_mut(3).enumerate() {
            if p.iter().any(|v| v.is_infinite() || v.abs() > limit) {
                frames_of[i % m].push(i / m);
                p.fill(f64::NAN);
            }
        }
        for (k, frames) in frames_of.iter().enumerate().filter(|(_, f)| !f.is_empty()) {
            self.warnings.push(format!(
                "marker `{}`: {} sample(s) beyond ±{MAX_COORDINATE_M} m read as missing (frames {})",
                self.names[k],
                frames.len(),
                frame_ranges(frames, 6)
            ));
        }
    }

    /// Checks the invariants every adapter must deliver.
    pub fn validate(&self) -> Result<()> {
        if self.names.is_empty() {
            return Err(CoreError::Decode { what: "trajectory".into(), reason: "no marker".into() });
        }
        let mut seen = std::collections::BTreeSet::new();
        for n in &self.names {
            if !seen.insert(n.as_str()) {
                return Err(CoreError::Decode {
                    what: "trajectory".into(),
                    reason: format!("duplicate marker name `{n}`"),
                });
            }
        }
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            return Err(CoreError::Decode {
                what: "trajectory".into(),
                reason: format!("frame rate must be a positive number, got {}", self.rate_hz),
            });
        }
        if self.data.len() % (3 * self.names.len()) != 0 {
            return Err(CoreError::Decode {
                what: "trajectory".into(),
                reason: "data is not frames × markers × 3".into(),
            });
        }
        // a face is a few decimetres across: a coordinate past ±10 m is a corrupt sample or wrong units
        let limit = MAX_COORDINATE_M / self.units.to_metres();
        if let Some(i) = self.data.iter().position(|v| v.is_infinite() || v.abs() > limit) {
            let m = self.names.len();
            let (f, k) = (i / (3 * m), (i / 3) % m);
            return Err(CoreError::Decode {
                what: "trajectory".into(),
                reason: format!("marker `{}` at frame {f}: coordinate {} {} is beyond ±{MAX_COORDINATE_M} m (a corrupt sample or the wrong units)", self.names[k], self.data[i], self.units.as_str()),
            });
        }
        Ok(())
    }
}

/// Largest coordinate a marker sample may have (m): generous, for large capture volumes (a hand 10 m from
/// the origin is a real sample); a sample beyond it is read as missing by every reader.
pub const MAX_COORDINATE_M: f64 = 50.0;

/// Sorted frame indices as ranges, `3–5, 9, 12–40`, the first `max` ranges and `… (N more)`.
fn frame_ranges(frames: &[usize], max: usize) -> String {
    let mut ranges: Vec<(usize, usize)> = Vec::new();
    for &f in frames {
        match ranges.last_mut() {
            Some((_, b)) if *b + 1 == f => *b = f,
            _ => ranges.push((f, f)),
        }
    }
    let mut out: Vec<String> =
        ranges.iter().take(max).map(|&(a, b)| if a == b { a.to_string() } else { format!("{a}–{b}") }).collect();
    if ranges.len() > max {
        out.push(format!("… ({} more ranges)", ranges.len() - max));
    }
    out.join(", ")
}

/// Rejects empty and duplicate marker names (the reason, for the caller to place).
pub(crate) fn check_names(names: &[String]) -> std::result::Result<(), String> {
    let mut seen = std::collections::BTreeSet::new();
    for (k, n) in names.iter().enumerate() {
        if n.trim().is_empty() {
            return Err(format!("marker {} has an empty name", k + 1));
        }
        if !seen.insert(n.as_str()) {
            return Err(format!("duplicate marker name `{n}`"));
        }
    }
    Ok(())
}

/// Parses coordinate cells (empty or `NaN` = missing; a marker with any missing axis is missing as a
/// whole) onto `out`. `fail(index, why)` places an error.
pub(crate) fn parse_cells(cells: &[&str], out: &mut Vec<f64>, fail: impl Fn(usize, String) -> CoreError) -> Result<()> {
    for (k, tri) in cells.chunks(3).enumerate() {
        let mut p = [0.0; 3];
        let mut missing = false;
        for (a, cell) in tri.iter().enumerate() {
            let s = cell.trim().trim_matches('"');
            if s.is_empty() || s.eq_ignore_ascii_case("nan") {
                missing = true;
                continue;
            }
            let v: f64 = s
                .parse()
                .map_err(|_| fail(3 * k + a, format!("not a number: `{}`", s.chars().take(40).collect::<String>())))?;
            if !v.is_finite() {
                return Err(fail(3 * k + a, format!("`{s}` is not a finite coordinate")));
            }
            p[a] = v;
        }
        out.extend_from_slice(if missing { &[f64::NAN; 3] } else { &p });
    }
    Ok(())
}

/// A marker file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Format {
    /// C3D (binary).
    C3d,
    /// TRC text.
    Trc,
    /// NDI First Principles text export.
    NdiExport,
    /// NDI float file (binary).
    NdiFloat,
    /// Wide CSV.
    Csv,
}

impl Format {
    /// Parses a `--format` value (`auto` → None).
    pub fn parse(s: &str) -> Result<Option<Format>> {
        Ok(match s {
            "auto" => None,
            "c3d" => Some(Format::C3d),
            "trc" => Some(Format::Trc),
            "ndi" | "ndi-export" | "tsv" => Some(Format::NdiExport),
            "ndi-float" | "n3d" | "dat" => Some(Format::NdiFloat),
            "csv" => Some(Format::Csv),
            o => {
                return Err(CoreError::arg(
                    "format",
                    format!("expected auto, c3d, trc, ndi, ndi-float or csv, got `{o}`"),
                ))
            }
        })
    }
    /// Short name.
    pub fn as_str(self) -> &'static str {
        match self {
            Format::C3d => "c3d",
            Format::Trc => "trc",
            Format::NdiExport => "ndi",
            Format::NdiFloat => "ndi-float",
            Format::Csv => "csv",
        }
    }
}

/// Largest file accepted (bytes): about 40 minutes of 60 markers at 100 Hz as text.
pub const MAX_FILE_BYTES: usize = 512 * 1024 * 1024;

/// Decides the format from the content (not the extension).
pub fn detect(bytes: &[u8]) -> Result<Format> {
    if bytes.is_empty() {
        return Err(CoreError::Decode { what: "marker file".into(), reason: "the file is empty (0 bytes)".into() });
    }
    if bytes.len() >= 512 && bytes[1] == 0x50 && bytes[0] >= 2 {
        let p = (bytes[0] as usize - 1) * 512 + 3;
        if bytes.get(p).is_some_and(|b| (84..=86).contains(b)) {
            return Ok(Format::C3d);
        }
    }
    if ndi::looks_like_float_file(bytes) {
        return Ok(Format::NdiFloat);
    }
    let text = as_text(bytes)?;
    let t = text.trim_start_matches('\u{feff}').trim_start();
    if t.starts_with("PathFileType") {
        Ok(Format::Trc)
    } else if ndi::looks_like_export(t) {
        Ok(Format::NdiExport)
    } else {
        Ok(Format::Csv)
    }
}

/// The bytes as UTF-8 text, or an error naming the first byte that is not text.
fn as_text(bytes: &[u8]) -> Result<&str> {
    match std::str::from_utf8(bytes) {
        Ok(s) => {
            if let Some(i) = s.bytes().position(|b| b == 0 || (b < 0x20 && !matches!(b, b'\t' | b'\n' | b'\r'))) {
                return Err(CoreError::Decode {
                    what: format!("marker file byte {i}"),
                    reason: format!(
                        "binary data (byte 0x{:02x}) in what should be a text file, and not a C3D or NDI float file",
                        bytes[i]
                    ),
                });
            }
            Ok(s)
        }
        Err(e) => Err(CoreError::Decode {
            what: format!("marker file byte {}", e.valid_up_to()),
            reason: "not UTF-8 text, and not a C3D or NDI float file".into(),
        }),
    }
}

/// Reads a marker file of the given format (or sniffed when `None`).
pub fn read_bytes(bytes: &[u8], format: Option<Format>, csv_opts: &csv::CsvOptions) -> Result<(Format, Trajectory)> {
    if bytes.len() > MAX_FILE_BYTES {
        return Err(CoreError::Decode {
            what: "marker file".into(),
            reason: format!("{} bytes is over the {} MB limit", bytes.len(), MAX_FILE_BYTES >> 20),
        });
    }
    let f = match format {
        Some(f) => f,
        None => detect(bytes)?,
    };
    let t = match f {
        Format::C3d => c3d::read(bytes)?,
        Format::NdiFloat => ndi::read_float_file(bytes)?,
        Format::Trc => trc::read(as_text(bytes)?)?,
        Format::NdiExport => ndi::read_export(as_text(bytes)?)?,
        Format::Csv => csv::read(as_text(bytes)?, csv_opts)?,
    };
    Ok((f, t))
}

/// The summary `facedyn import` prints.
pub fn summary_json(format: Format, t: &Trajectory) -> serde_json::Value {
    serde_json::json!({
        "format": format.as_str(), "markers": t.markers(), "frames": t.frames(), "rate_hz": t.rate_hz,
        "units": t.units.as_str(), "missing_samples": t.missing_samples(), "names": t.names, "warnings": t.warnings,
        "not_markers": t.not_markers,
    })
}
