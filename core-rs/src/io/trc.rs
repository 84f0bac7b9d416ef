//! TRC (OpenSim / Motion Analysis) read and write. Layout and real-file quirks: docs/data-formats.md §C2
//! (tab-delimited; header line 2 names the fields of line 3; marker names on line 4 over the first of
//! their three columns; X1/Y1/Z1 line; then rows `frame time x y z …`; empty or NaN cells = missing;
//! padded fields and trailing tabs). Hand-written: a line-oriented text format of a page, for which the
//! crates available here either cannot read TRC (c3dio writes it only) or are not in the index.

use super::{Trajectory, Units};
use crate::error::{CoreError, Result};

fn err(line: usize, reason: impl Into<String>) -> CoreError {
    CoreError::Decode { what: format!("TRC line {line}"), reason: reason.into() }
}

/// Reads a TRC file's text.
pub fn read(text: &str) -> Result<Trajectory> {
    let lines: Vec<&str> = text.split('\n').map(|l| l.strip_suffix('\r').unwrap_or(l)).collect();
    if text.trim().is_empty() {
        return Err(err(1, "the file is empty"));
    }
    if !lines[0].trim_start().starts_with("PathFileType") {
        return Err(err(1, "not a TRC file: it must start with `PathFileType`"));
    }
    if lines.len() < 5 {
        return Err(err(lines.len(), "truncated header: a TRC header has 5 lines"));
    }
    let keys: Vec<&str> = lines[1].split('\t').map(str::trim).collect();
    let vals: Vec<&str> = lines[2].split('\t').map(str::trim).collect();
    let field = |name: &str| -> Result<&str> {
        let i = keys
            .iter()
            .position(|k| k.eq_ignore_ascii_case(name))
            .ok_or_else(|| err(2, format!("header field `{name}` is missing")))?;
        vals.get(i)
            .copied()
            .filter(|v| !v.is_empty())
            .ok_or_else(|| err(3, format!("no value for `{name}` (column {})", i + 1)))
    };
    let rate: f64 = field("DataRate")?
        .parse()
        .map_err(|_| err(3, format!("DataRate is not a number: `{}`", field("DataRate").unwrap_or(""))))?;
    if !(rate.is_finite() && rate > 0.0) {
        return Err(err(3, format!("DataRate must be a positive number of Hz, got {rate}")));
    }
    let declared_frames: u64 = field("NumFrames")?.parse().map_err(|_| err(3, "NumFrames is not a whole number"))?;
    let declared_markers: usize =
        field("NumMarkers")?.parse().map_err(|_| err(3, "NumMarkers is not a whole number"))?;
    let units_s = field("Units")?;
    let units = Units::parse(units_s).ok_or_else(|| err(3, format!("unknown Units `{units_s}` (mm, cm or m)")))?;
    let names: Vec<String> =
        lines[3].split('\t').skip(2).map(str::trim).filter(|s| !s.is_empty()).map(String::from).collect();
    if names.len() != declared_markers {
        return Err(err(4, format!("{} marker names but NumMarkers is {declared_markers}", names.len())));
    }
    if names.is_empty() {
        return Err(err(4, "no marker"));
    }
    super::check_names(&names).map_err(|r| err(4, r))?;
    let m = names.len();
    // one row per remaining line at most: bounded by the file's size
    let mut data = Vec::with_capacity(lines.len().saturating_sub(5) * 3 * m);
    let mut frames = 0usize;
    for (li, line) in lines.iter().enumerate().skip(5) {
        let lineno = li + 1;
        if line.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split('\t').collect();
        let coords = cells.len().saturating_sub(2);
        if coords < 3 * m {
            return Err(err(
                lineno,
                format!("{coords} coordinate cells, expected {} (3 × {m} markers): a ragged row", 3 * m),
            ));
        }
        if let Some((c, extra)) = cells.iter().enumerate().skip(2 + 3 * m).find(|(_, s)| !s.trim().is_empty()) {
            return Err(err(
                lineno,
                format!("column {}: unexpected value `{}` after the last marker", c + 1, extra.trim()),
            ));
        }
        super::parse_cells(&cells[2..2 + 3 * m], &mut data, |c, why| err(lineno, format!("column {}: {why}", c + 3)))?;
        frames += 1;
    }
    if frames == 0 {
        return Err(err(lines.len(), "no data rows"));
    }
    let mut warnings = Vec::new();
    if frames as u64 != declared_frames {
        warnings.push(format!("the header declares {declared_frames} frames; {frames} are present (read as present)"));
    }
    Trajectory { names, rate_hz: rate, units, data, warnings, not_markers: Vec::new() }.finish()
}

/// Writes a trajectory as TRC (tab-delimited; missing samples as empty cells; shortest round-trip
/// decimal, so that `read(write(t))` gives the same numbers).
pub fn write(t: &Trajectory, file_name: &str) -> String {
    let (m, n) = (t.markers(), t.frames());
    let mut s = String::new();
    s.push_str(&format!("PathFileType\t4\t(X/Y/Z)\t{file_name}\n"));
    s.push_str("DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n");
    s.push_str(&format!("{r}\t{r}\t{n}\t{m}\t{u}\t{r}\t1\t{n}\n", r = t.rate_hz, u = t.units.as_str()));
    s.push_str("Frame#\tTime");
    for name in &t.names {
        s.push_str(&format!("\t{name}\t\t"));
    }
    s.push_str("\n\t");
    for k in 1..=m {
        s.push_str(&format!("\tX{k}\tY{k}\tZ{k}"));
    }
    s.push_str("\n\n");
    for f in 0..n {
        s.push_str(&format!("{}\t{}", f + 1, f as f64 / t.rate_hz));
        for v in &t.data[f * 3 * m..(f + 1) * 3 * m] {
            if v.is_nan() {
                s.push('\t');
            } else {
                s.push_str(&format!("\t{v}"));
            }
        }
        s.push('\n');
    }
    s
}
