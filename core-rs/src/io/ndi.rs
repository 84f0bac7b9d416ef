//! NDI OPTOTRAK: the First Principles text export (TSV or CSV) and the binary float file
//! (.dat / NDF / N3D, filetype byte 32). Facts: docs/data-formats.md §C3. Hand-written: both are a page of
//! layout, and no crate here reads either.

use super::{Trajectory, Units};
use crate::error::{CoreError, Result};

fn err_line(line: usize, reason: impl Into<String>) -> CoreError {
    CoreError::Decode { what: format!("NDI export line {line}"), reason: reason.into() }
}
fn err_byte(at: usize, reason: impl Into<String>) -> CoreError {
    CoreError::Decode { what: format!("NDI float file byte {at}"), reason: reason.into() }
}

/// True when the text looks like a First Principles export (a `Number of frames:` line near the top).
pub fn looks_like_export(text: &str) -> bool {
    text.lines().take(10).any(|l| l.trim_start().to_ascii_lowercase().starts_with("number of frames"))
}

/// Reads a First Principles export: `Number of frames: N`, `Frequency: F`, `Units: mm`, a blank line,
/// `Frame<d><M> x<d><M> y<d><M> z…`, rows that end with an extra delimiter, empty cell = missing.
pub fn read_export(text: &str) -> Result<Trajectory> {
    let lines: Vec<&str> = text.split('\n').map(|l| l.strip_suffix('\r').unwrap_or(l)).collect();
    let head = export_header(&lines)?;
    let title_no = head.title + 1;
    let title =
        *lines.get(head.title).ok_or_else(|| err_line(title_no, "no column-title line (`Frame<TAB><marker> x …`)"))?;
    let delim = if title.contains('\t') {
        '\t'
    } else if title.contains(',') {
        ','
    } else {
        return Err(err_line(title_no, "column titles are neither tab- nor comma-separated"));
    };
    let names = marker_names(title, delim, title_no)?;
    super::check_names(&names).map_err(|r| err_line(title_no, r))?;
    let (data, frames) = export_rows(&lines, head.title, delim, names.len())?;
    let mut warnings = Vec::new();
    if let Some(d) = head.declared {
        if d != frames as u64 {
            warnings.push(format!("the header declares {d} frames; {frames} are present (read as present)"));
        }
    }
    Trajectory { names, rate_hz: head.rate, units: head.units, data, warnings, not_markers: Vec::new() }.finish()
}

/// The export's header (`key: value` lines until the column titles): the frames declared, the rate, the
/// units (mm when absent), and the column-title line's index.
struct ExportHeader {
    declared: Option<u64>,
    rate: f64,
    units: Units,
    title: usize,
}

fn export_header(lines: &[&str]) -> Result<ExportHeader> {
    let mut declared: Option<u64> = None;
    let mut rate: Option<f64> = None;
    let mut units = None;
    let mut li = 0;
    while li < lines.len() {
        let l = lines[li].trim();
        if l.is_empty() {
            li += 1;
            continue;
        }
        let Some((k, v)) = l.split_once(':') else { break };
        let k = k.trim().to_ascii_lowercase();
        let v = v.trim().trim_end_matches([',', '\t']).trim();
        match k.as_str() {
            "number of frames" => {
                declared = Some(
                    v.parse()
                        .map_err(|_| err_line(li + 1, format!("`Number of frames` is not a whole number: `{v}`")))?,
                )
            }
            "frequency" => {
                let f: f64 = v.parse().map_err(|_| err_line(li + 1, format!("`Frequency` is not a number: `{v}`")))?;
                if !(f.is_finite() && f > 0.0) {
                    return Err(err_line(li + 1, format!("`Frequency` must be a positive number of Hz, got {v}")));
                }
                rate = Some(f);
            }
            "units" => {
                units = Some(
                    Units::parse(v).ok_or_else(|| err_line(li + 1, format!("unknown Units `{v}` (mm, cm or m)")))?,
                )
            }
            _ => {}
        }
        li += 1;
    }
    let rate = rate.ok_or_else(|| err_line(li.min(lines.len()).max(1), "no `Frequency:` line in the header"))?;
    Ok(ExportHeader { declared, rate, units: units.unwrap_or(Units::Mm), title: li })
}

/// The markers named by the column titles (`Frame`, then `<marker> x`, `<marker> y`, `<marker> z` each).
fn marker_names(title: &str, delim: char, title_no: usize) -> Result<Vec<String>> {
    let cols: Vec<&str> = title.split(delim).map(str::trim).collect();
    if !cols.first().is_some_and(|c| c.eq_ignore_ascii_case("frame")) {
        return Err(err_line(
            title_no,
            format!("the first column title must be `Frame`, got `{}`", cols.first().unwrap_or(&"")),
        ));
    }
    let mut titles: Vec<&str> = cols[1..].to_vec();
    while titles.last().is_some_and(|s| s.is_empty()) {
        titles.pop();
    }
    if titles.is_empty() || titles.len() % 3 != 0 {
        return Err(err_line(title_no, format!("{} coordinate columns: expected 3 per marker", titles.len())));
    }
    let mut names = Vec::new();
    for (k, tri) in titles.chunks(3).enumerate() {
        let mut base = None;
        for (a, axis) in ["x", "y", "z"].iter().enumerate() {
            let t = tri[a];
            let b =
                t.strip_suffix(axis).or_else(|| t.strip_suffix(&axis.to_ascii_uppercase())).map(str::trim).ok_or_else(
                    || err_line(title_no, format!("column {}: `{t}` should end in ` {axis}`", 2 + 3 * k + a)),
                )?;
            if base.is_some_and(|p: &str| p != b) {
                return Err(err_line(
                    title_no,
                    format!("column {}: `{t}` does not belong to marker `{}`", 2 + 3 * k + a, base.unwrap_or("")),
                ));
            }
            base = Some(b);
        }
        names.push(base.unwrap_or("").to_string());
    }
    Ok(names)
}

/// The rows after the column titles: `m` markers' coordinates per frame, and the frames read.
fn export_rows(lines: &[&str], title: usize, delim: char, m: usize) -> Result<(Vec<f64>, usize)> {
    let mut data = Vec::new();
    let mut frames = 0usize;
    for (i, line) in lines.iter().enumerate().skip(title + 1) {
        let lineno = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(delim).collect();
        let coords = cells.len().saturating_sub(1);
        if coords < 3 * m {
            return Err(err_line(
                lineno,
                format!("{coords} coordinate cells, expected {} (3 × {m} markers): a ragged row", 3 * m),
            ));
        }
        if let Some((c, extra)) = cells.iter().enumerate().skip(1 + 3 * m).find(|(_, s)| !s.trim().is_empty()) {
            return Err(err_line(
                lineno,
                format!("column {}: unexpected value `{}` after the last marker", c + 1, extra.trim()),
            ));
        }
        super::parse_cells(&cells[1..1 + 3 * m], &mut data, |c, why| {
            err_line(lineno, format!("column {}: {why}", c + 2))
        })?;
        frames += 1;
    }
    if frames == 0 {
        return Err(err_line(lines.len(), "no data rows"));
    }
    Ok((data, frames))
}

/// Missing-marker threshold of the float file (the value written is −3.697314e+28).
pub const MISSING_BELOW: f32 = -1e25;

/// True when the bytes look like an NDI float file: filetype 32, 3 subitems, a plausible rate.
pub fn looks_like_float_file(b: &[u8]) -> bool {
    if b.len() < 256 || b[0] != 32 {
        return false;
    }
    let sub = i16::from_le_bytes([b[3], b[4]]);
    let freq = f32::from_le_bytes([b[9], b[10], b[11], b[12]]);
    sub == 3 && freq.is_finite() && freq > 0.0 && freq < 1e6
}

/// Reads an NDI float file (little-endian PC layout): 256-byte header, then float32 frames × items × 3.
/// Marker names are `Marker_01` …, units millimetres (the Optotrak convention).
pub fn read_float_file(b: &[u8]) -> Result<Trajectory> {
    if b.is_empty() {
        return Err(err_byte(0, "the file is empty"));
    }
    if b.len() < 256 {
        return Err(err_byte(b.len(), format!("truncated: the header is 256 bytes, the file has {}", b.len())));
    }
    if b[0] != 32 {
        return Err(err_byte(0, format!("not an NDI float file: filetype byte must be 32, got {}", b[0])));
    }
    let items = i16::from_le_bytes([b[1], b[2]]);
    let sub = i16::from_le_bytes([b[3], b[4]]);
    let declared = i32::from_le_bytes([b[5], b[6], b[7], b[8]]);
    let freq = f32::from_le_bytes([b[9], b[10], b[11], b[12]]) as f64;
    if items <= 0 {
        return Err(err_byte(1, format!("number of markers must be positive, got {items}")));
    }
    if sub != 3 {
        return Err(err_byte(3, format!("{sub} subitems per marker; only 3-D positions (3) are supported")));
    }
    if declared < 0 {
        return Err(err_byte(5, format!("negative frame count {declared}")));
    }
    if !(freq.is_finite() && freq > 0.0) {
        return Err(err_byte(9, format!("frequency must be a positive number of Hz, got {freq}")));
    }
    let m = items as usize;
    let frame_bytes = m * 12;
    let present = (b.len() - 256) / frame_bytes;
    let frames = (declared as usize).min(present);
    let mut warnings = Vec::new();
    if frames < declared as usize {
        warnings.push(format!(
            "the header declares {declared} frames; only {frames} are present in the file's {} bytes (read as present)",
            b.len()
        ));
    }
    if frames == 0 {
        return Err(err_byte(256, "no complete frame after the header"));
    }
    let mut data = Vec::with_capacity(frames * m * 3);
    for f in 0..frames {
        for k in 0..m {
            let at = 256 + f * frame_bytes + k * 12;
            let v: [f32; 3] = std::array::from_fn(|a| {
                f32::from_le_bytes([b[at + 4 * a], b[at + 4 * a + 1], b[at + 4 * a + 2], b[at + 4 * a + 3]])
            });
            if v.iter().any(|x| !x.is_finite() || *x < MISSING_BELOW) {
                data.extend_from_slice(&[f64::NAN; 3]);
            } else {
                data.extend(v.iter().map(|&x| x as f64));
            }
        }
    }
    let names = (1..=m).map(|k| format!("Marker_{k:02}")).collect();
    Trajectory { names, rate_hz: freq, units: Units::Mm, data, warnings, not_markers: Vec::new() }.finish()
}

/// Writes an NDI float file (for tests): missing samples as −3.697314e+28.
pub fn write_float_file(t: &Trajectory) -> Vec<u8> {
    let mut out = vec![0u8; 256];
    out[0] = 32;
    out[1..3].copy_from_slice(&(t.markers() as i16).to_le_bytes());
    out[3..5].copy_from_slice(&3i16.to_le_bytes());
    out[5..9].copy_from_slice(&(t.frames() as i32).to_le_bytes());
    out[9..13].copy_from_slice(&(t.rate_hz as f32).to_le_bytes());
    for v in &t.data {
        let x = if v.is_nan() { -3.697314e28f32 } else { *v as f32 };
        out.extend_from_slice(&x.to_le_bytes());
    }
    out
}
