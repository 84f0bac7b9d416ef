//! EMG in (the paper's Experiment 2 and its predecessor, Pitermann & Munhall's EMG-driven runs): a CSV
//! with one column per control (named as the controls — `LLS`, `LAO+ZYG` or `LAO`/`ZYG` averaged, `DAO`,
//! `DLI`, `MENT`, `OOS`, `OOI` — case-insensitive) and an optional `time` column, at its own rate;
//! rectified and integrated (zero-phase low-pass, default 6 Hz) into the command M̄, resampled to the
//! frame rate and normalised per control to [0, 1] by its maximum. Table IV is the Pearson r between
//! these EMG commands and the commands inverted from markers, per control.

use crate::error::{CoreError, Result};

use crate::preprocess::filtfilt;
use serde::Serialize;

fn err(line: usize, reason: impl Into<String>) -> CoreError {
    CoreError::Decode { what: format!("EMG CSV line {line}"), reason: reason.into() }
}

/// Raw EMG: channels × samples.
#[derive(Debug, Clone)]
pub struct Emg {
    /// Column names (controls they feed).
    pub names: Vec<String>,
    /// Sampling rate (Hz).
    pub rate_hz: f64,
    /// Per channel, the samples.
    pub channels: Vec<Vec<f64>>,
    /// Which control each channel feeds.
    pub control: Vec<usize>,
}

/// Reads an EMG CSV (comma, tab or semicolon). `rate_hz` is used when there is no `time` column.
pub fn read_csv(text: &str, rate_hz: Option<f64>, controls: &[String]) -> Result<Emg> {
    let lines: Vec<&str> = text.split('\n').map(|l| l.strip_suffix('\r').unwrap_or(l)).collect();
    let Some(hi) = lines.iter().position(|l| !l.trim().is_empty() && !l.trim_start().starts_with('#')) else {
        return Err(err(1, "the file is empty"));
    };
    let header = lines[hi];
    let delim = crate::io::csv::sniff_delimiter(header, lines.get(hi + 1).copied());
    let titles: Vec<String> = header.split(delim).map(|s| s.trim().trim_matches('"').to_string()).collect();
    let mut time_col = None;
    let mut names = Vec::new();
    let mut cols = Vec::new();
    let mut control = Vec::new();
    for (c, t) in titles.iter().enumerate() {
        let low = t.to_ascii_lowercase();
        if crate::io::csv::is_time_title(&low) {
            time_col = Some(c);
            continue;
        }
        if low == "frame" || low == "sample" {
            continue;
        }
        let key = low.replace([' ', '_'], "");
        let ctl = controls.iter().position(|n| n.to_ascii_lowercase().replace([' ', '_'], "") == key).or(
            match key.as_str() {
                "lao" | "zyg" | "zygomaticus" | "levatoranguli" => Some(1),
                _ => None,
            },
        );
        let Some(ctl) = ctl else {
            return Err(err(
                hi + 1,
                format!("column {}: `{t}` is not a control ({}), `time` or `frame`", c + 1, controls.join(", ")),
            ));
        };
        names.push(t.clone());
        cols.push(c);
        control.push(ctl);
    }
    if names.is_empty() {
        return Err(err(hi + 1, "no EMG column"));
    }
    let mut channels = vec![Vec::new(); names.len()];
    let mut times = Vec::new();
    for (i, l) in lines.iter().enumerate().skip(hi + 1) {
        if l.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = l.split(delim).collect();
        if cells.len() < titles.len() {
            return Err(err(i + 1, format!("{} cells, the header has {}: a ragged row", cells.len(), titles.len())));
        }
        let num = |c: usize| -> Result<f64> {
            let s = cells[c].trim();
            let v: f64 = s.parse().map_err(|_| {
                err(i + 1, format!("column {}: not a number: `{}`", c + 1, s.chars().take(30).collect::<String>()))
            })?;
            if !v.is_finite() {
                return Err(err(i + 1, format!("column {}: not finite", c + 1)));
            }
            Ok(v)
        };
        if let Some(tc) = time_col {
            times.push(num(tc)?);
        }
        for (k, &c) in cols.iter().enumerate() {
            channels[k].push(num(c)?);
        }
    }
    let n = channels[0].len();
    if n < 4 {
        return Err(err(lines.len(), format!("{n} samples: at least 4 are needed")));
    }
    let rate = match (rate_hz, times.len()) {
        (Some(r), _) => r,
        (None, t) if t >= 2 => {
            crate::io::csv::rate_from_times(&times).ok_or_else(|| err(hi + 1, "the time column does not increase"))?
        }
        _ => return Err(err(hi + 1, "the EMG rate is unknown: add a `time` column or give --emg-rate")),
    };
    if !(rate.is_finite() && rate > 0.0) {
        return Err(err(hi + 1, format!("EMG rate must be a positive number of Hz, got {rate}")));
    }
    Ok(Emg { names, rate_hz: rate, channels, control })
}

/// How the envelope was made.
#[derive(Debug, Clone, Serialize)]
pub struct EnvelopeReport {
    /// Low-pass cutoff of the rectified EMG (Hz).
    pub cutoff_hz: f64,
    /// Per control: the channels used and the normalising maximum (EMG units), or None when no channel.
    pub controls: Vec<(String, Vec<String>, Option<f64>)>,
    /// Output frames.
    pub frames: usize,
}

/// Rectifies, low-passes (zero phase), resamples to `rate_out` and normalises each control to [0, 1].
/// Controls without a channel stay at 0.
pub fn commands(
    emg: &Emg,
    rate_out: f64,
    cutoff_hz: f64,
    controls: &[String],
) -> Result<(Vec<Vec<f64>>, EnvelopeReport)> {
    if !(cutoff_hz > 0.0 && cutoff_hz < emg.rate_hz / 2.0 && cutoff_hz < rate_out / 2.0) {
        return Err(CoreError::arg(
            "cutoff_hz",
            format!(
                "{cutoff_hz} Hz must be above 0 and below half the EMG rate ({} Hz) and half the frame rate ({} Hz)",
                emg.rate_hz / 2.0,
                rate_out / 2.0
            ),
        ));
    }
    let n = emg.channels[0].len();
    let duration = (n - 1) as f64 / emg.rate_hz;
    let frames = (duration * rate_out + 1e-9).floor() as usize + 1;
    let mut out = vec![vec![0.0; controls.len()]; frames];
    let mut report = Vec::new();
    for (c, name) in controls.iter().enumerate() {
        let chans: Vec<usize> = (0..emg.names.len()).filter(|&k| emg.control[k] == c).collect();
        if chans.is_empty() {
            report.push((name.to_string(), vec![], None));
            continue;
        }
        let mut env = vec![0.0; n];
        for &k in &chans {
            let mut r: Vec<f64> = emg.channels[k].iter().map(|v| v.abs()).collect();
            filtfilt(&mut r, emg.rate_hz, cutoff_hz);
            for (e, v) in env.iter_mut().zip(&r) {
                *e += v.max(0.0) / chans.len() as f64;
            }
        }
        for (f, o) in out.iter_mut().enumerate() {
            let u = (f as f64 / rate_out * emg.rate_hz).min((n - 1) as f64);
            let i = (u.floor() as usize).min(n - 1);
            let s = u - i as f64;
            o[c] = if i + 1 < n { env[i] * (1.0 - s) + env[i + 1] * s } else { env[i] };
        }
        let max = out.iter().map(|o| o[c]).fold(0.0, f64::max);
        if max > 0.0 {
            for o in out.iter_mut() {
                o[c] /= max;
            }
        }
        report.push((name.to_string(), chans.iter().map(|&k| emg.names[k].clone()).collect(), Some(max)));
    }
    Ok((out, EnvelopeReport { cutoff_hz, controls: report, frames }))
}
