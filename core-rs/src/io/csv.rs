//! Wide CSV: a header row (`frame`, `time`, then x/y/z columns per marker in the common spellings
//! `M_x`, `M x`, `M.X`, `M:X`, `MX`, optionally with a unit `M_x (mm)` / `M_x [mm]`), one row per frame,
//! delimiter sniffed (comma, tab, semicolon), empty / NaN cell = missing. Optional leading comment lines
//! `# rate_hz: 60` and `# units: mm` (what [`write`] emits). Rate from the comment, the `time` column or
//! the caller; units from the comment, the column titles or the caller — or inferred from the size of
//! the marker cloud with a warning. Hand-written rather than the `csv` crate: the cells are numbers in a
//! rectangle, and the work is in the header conventions, which no crate knows.

use super::{Trajectory, Units};
use crate::error::{CoreError, Result};

fn err(line: usize, reason: impl Into<String>) -> CoreError {
    CoreError::Decode { what: format!("CSV line {line}"), reason: reason.into() }
}

/// What the caller knows that the file may not say.
#[derive(Debug, Clone, Default)]
pub struct CsvOptions {
    /// Frame rate (Hz), if the file has neither a `time` column nor a `# rate_hz:` line.
    pub rate_hz: Option<f64>,
    /// Units, overriding inference.
    pub units: Option<Units>,
}

/// The delimiter (comma, tab or semicolon) that splits the header most, among those the next line has
/// as many of. Shared with the EMG reader.
pub fn sniff_delimiter(header: &str, next: Option<&str>) -> char {
    let mut best = (',', 0usize);
    for d in [',', '\t', ';'] {
        let n = header.matches(d).count();
        let consistent = next.is_none_or(|l| l.matches(d).count() + 1 >= n);
        if n > best.1 && consistent {
            best = (d, n);
        }
    }
    best.0
}

/// Splits a column title into (marker, axis 0..3, unit).
fn split_title(t: &str) -> Option<(String, usize, Option<Units>)> {
    let mut s = t.trim().trim_matches('"').trim().to_string();
    let mut unit = None;
    for (o, c) in [('(', ')'), ('[', ']')] {
        if let Some(i) = s.rfind(o) {
            if s.ends_with(c) {
                unit = Units::parse(&s[i + 1..s.len() - 1]);
                s = s[..i].trim_end().to_string();
            }
        }
    }
    let last = s.chars().last()?;
    let axis = match last.to_ascii_lowercase() {
        'x' => 0,
        'y' => 1,
        'z' => 2,
        _ => return None,
    };
    let base = s[..s.len() - 1].trim_end();
    let base = base.strip_suffix(['_', '.', ':', '-', ' ']).unwrap_or(base).trim_end();
    if base.is_empty() {
        return None;
    }
    Some((base.to_string(), axis, unit))
}

/// Reads a wide CSV.
pub fn read(text: &str, opts: &CsvOptions) -> Result<Trajectory> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    if text.trim().is_empty() {
        return Err(err(1, "the file is empty"));
    }
    let lines: Vec<&str> = text.split('\n').map(|l| l.strip_suffix('\r').unwrap_or(l)).collect();
    let pre = preamble(&lines, opts)?;
    let hno = pre.header + 1;
    let header = *lines.get(pre.header).ok_or_else(|| err(hno, "no header row"))?;
    let delim = sniff_delimiter(header, lines.get(pre.header + 1).copied());
    let columns = Columns::of(header, delim, hno)?;
    super::check_names(&columns.names).map_err(|r| err(hno, r))?;
    let (data, times) = rows(&lines, pre.header, delim, &columns)?;
    let rate = frame_rate(pre.rate, &times, hno)?;
    let mut warnings = Vec::new();
    let units = match pre.units.or(columns.title_units) {
        Some(u) => u,
        None => {
            let u = infer_units(&data, columns.names.len());
            warnings.push(format!("units not given; inferred {} from the size of the marker cloud", u.as_str()));
            u
        }
    };
    Trajectory { names: columns.names, rate_hz: rate, units, data, warnings, not_markers: Vec::new() }.finish()
}

/// What the lines before the header say: `# rate_hz: 60`, `# units: mm` (the options given win), and
/// the header's line index.
struct Preamble {
    rate: Option<f64>,
    units: Option<Units>,
    header: usize,
}

fn preamble(lines: &[&str], opts: &CsvOptions) -> Result<Preamble> {
    let mut rate = opts.rate_hz;
    let mut units = opts.units;
    let mut li = 0;
    while li < lines.len() && (lines[li].trim().is_empty() || lines[li].trim_start().starts_with('#')) {
        let l = lines[li].trim_start().trim_start_matches('#');
        for part in l.split([';', ',']) {
            if let Some((k, v)) = part.split_once([':', '=']) {
                let (k, v) = (k.trim().to_ascii_lowercase(), v.trim());
                if (k == "rate_hz" || k == "rate") && opts.rate_hz.is_none() {
                    let r: f64 = v.parse().map_err(|_| err(li + 1, format!("rate is not a number: `{v}`")))?;
                    rate = Some(r);
                } else if k == "units" && opts.units.is_none() {
                    units =
                        Some(Units::parse(v).ok_or_else(|| err(li + 1, format!("unknown units `{v}` (mm, cm or m)")))?);
                }
            }
        }
        li += 1;
    }
    Ok(Preamble { rate, units, header: li })
}

/// The header's columns: the frame and time columns, each marker's x, y and z column, the units a title
/// names.
struct Columns {
    count: usize,
    time: Option<usize>,
    names: Vec<String>,
    xyz: Vec<[Option<usize>; 3]>,
    title_units: Option<Units>,
}

impl Columns {
    fn of(header: &str, delim: char, hno: usize) -> Result<Columns> {
        let titles: Vec<&str> = header.split(delim).collect();
        let mut frame_col = None;
        let mut c = Columns { count: titles.len(), time: None, names: Vec::new(), xyz: Vec::new(), title_units: None };
        for (i, t) in titles.iter().enumerate() {
            let tt = t.trim().trim_matches('"').trim();
            let low = tt.to_ascii_lowercase();
            if tt.is_empty() {
                continue;
            }
            if frame_col.is_none() && matches!(low.as_str(), "frame" | "frame#" | "frames" | "frame number") {
                frame_col = Some(i);
                continue;
            }
            if c.time.is_none() && is_time_title(&low) {
                c.time = Some(i);
                continue;
            }
            c.add_coordinate(i, tt, hno)?;
        }
        if c.names.is_empty() {
            return Err(err(hno, "no marker columns in the header"));
        }
        for (k, x) in c.xyz.iter().enumerate() {
            if let Some(a) = x.iter().position(Option::is_none) {
                return Err(err(hno, format!("marker `{}` has no {} column", c.names[k], ["x", "y", "z"][a])));
            }
        }
        Ok(c)
    }

    /// Column `i`, titled `tt`: a marker's coordinate (its marker added the first time).
    fn add_coordinate(&mut self, i: usize, tt: &str, hno: usize) -> Result<()> {
        let (base, axis, u) = split_title(tt).ok_or_else(|| {
            err(
                hno,
                format!(
                    "column {}: `{tt}` is not `frame`, `time` or a marker coordinate (`name_x`, `name y`, `name.Z` …)",
                    i + 1
                ),
            )
        })?;
        if u.is_some() {
            self.title_units = u;
        }
        let k = match self.names.iter().position(|n| *n == base) {
            Some(k) => k,
            None => {
                self.names.push(base.clone());
                self.xyz.push([None; 3]);
                self.names.len() - 1
            }
        };
        if self.xyz[k][axis].is_some() {
            return Err(err(
                hno,
                format!("column {}: duplicate column for marker `{base}` axis {}", i + 1, ["x", "y", "z"][axis]),
            ));
        }
        self.xyz[k][axis] = Some(i);
        Ok(())
    }
}

/// The data rows after the header: every marker's coordinates per frame and the time column's values.
fn rows(lines: &[&str], header: usize, delim: char, c: &Columns) -> Result<(Vec<f64>, Vec<f64>)> {
    let mut data = Vec::new();
    let mut times = Vec::new();
    let mut frames = 0usize;
    let ncols = c.count;
    for (i, line) in lines.iter().enumerate().skip(header + 1) {
        let lineno = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(delim).collect();
        let trailing_empty = cells.len() > ncols && cells[ncols..].iter().all(|s| s.trim().is_empty());
        if cells.len() != ncols && !trailing_empty {
            return Err(err(lineno, format!("{} cells, the header has {ncols}: a ragged row", cells.len())));
        }
        if let Some(tc) = c.time {
            let s = cells[tc].trim();
            let t: f64 =
                s.parse().map_err(|_| err(lineno, format!("column {}: time is not a number: `{s}`", tc + 1)))?;
            if !t.is_finite() {
                return Err(err(lineno, format!("column {}: time is not finite", tc + 1)));
            }
            times.push(t);
        }
        let row: Vec<&str> = c.xyz.iter().flat_map(|x| x.iter().map(|o| cells[o.unwrap_or(0)])).collect();
        super::parse_cells(&row, &mut data, |j, why| {
            err(lineno, format!("column {}: {why}", c.xyz[j / 3][j % 3].unwrap_or(0) + 1))
        })?;
        frames += 1;
    }
    if frames == 0 {
        return Err(err(lines.len(), "no data rows"));
    }
    Ok((data, times))
}

/// The frame rate: given (an option or the preamble), else from the time column.
fn frame_rate(given: Option<f64>, times: &[f64], hno: usize) -> Result<f64> {
    let rate = match given {
        Some(r) => r,
        None if times.len() >= 2 => {
            rate_from_times(times).ok_or_else(|| err(hno, "the time column does not increase"))?
        }
        None => {
            return Err(err(
                hno,
                "the frame rate is unknown: add a `time` column, a `# rate_hz: 60` line, or give the rate",
            ))
        }
    };
    if !(rate.is_finite() && rate > 0.0) {
        return Err(err(hno, format!("frame rate must be a positive number of Hz, got {rate}")));
    }
    Ok(rate)
}

/// A lower-case column title that names the time column (`time`, `time (s)`, `time [s]`, `t`, `time_s`).
pub fn is_time_title(low: &str) -> bool {
    low == "time" || low.starts_with("time (") || low.starts_with("time [") || low == "t" || low == "time_s"
}

/// The rate (Hz) of samples at `times` (s, ≥ 2): (n − 1) / span, snapped to a whole number of Hz within
/// 1e-4 (times printed with few digits give e.g. 59.9999). `None` when the times do not increase.
pub fn rate_from_times(times: &[f64]) -> Option<f64> {
    let span = times[times.len() - 1] - times[0];
    if !(span > 0.0) {
        return None;
    }
    let r = (times.len() - 1) as f64 / span;
    let rr = r.round();
    Some(if (r - rr).abs() < 1e-4 * r { rr } else { r })
}

/// A face's markers span about 0.1–0.2 m: the bounding-box diagonal of the first complete frame decides.
pub fn infer_units(data: &[f64], m: usize) -> Units {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in data.chunks(3).take(m * 50) {
        if p.iter().all(|v| v.is_finite()) {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
    }
    let d = (0..3).map(|a| (hi[a] - lo[a]).max(0.0).powi(2)).sum::<f64>().sqrt();
    if d < 2.0 {
        Units::M
    } else if d < 60.0 {
        Units::Cm
    } else {
        Units::Mm
    }
}

/// Writes a wide CSV (comma, `# rate_hz` / `# units` lines, `frame,time,M_x,M_y,M_z…`; missing = empty;
/// shortest round-trip decimals, so `read(write(t))` gives the same numbers).
pub fn write(t: &Trajectory) -> String {
    let (m, n) = (t.markers(), t.frames());
    let mut s = format!("# rate_hz: {}\n# units: {}\nframe,time", t.rate_hz, t.units.as_str());
    for name in &t.names {
        s.push_str(&format!(",{name}_x,{name}_y,{name}_z"));
    }
    s.push('\n');
    for f in 0..n {
        s.push_str(&format!("{},{}", f + 1, f as f64 / t.rate_hz));
        for v in &t.data[f * 3 * m..(f + 1) * 3 * m] {
            if v.is_nan() {
                s.push(',');
            } else {
                s.push_str(&format!(",{v}"));
            }
        }
        s.push('\n');
    }
    s
}
