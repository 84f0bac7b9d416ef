//! Signal processing shared by the marker preparation and the EMG path: a zero-phase Butterworth
//! low-pass ([`filtfilt`], [`lowpass`] over a trajectory's present runs) and Catmull-Rom resampling with
//! a time scale ([`resample`]).

use super::{bad, present, pt, set};
use crate::error::Result;
use crate::io::Trajectory;
use glam::DVec3;

/// Zero-phase low-pass of one series in place: a second-order Butterworth run forwards and backwards
/// (4th-order magnitude, no lag), with odd reflection of 3 × fs / fc samples at each end (as filtfilt
/// does). Series shorter than 4 samples are left alone. The caller checks 0 < fc < fs / 2.
pub fn filtfilt(x: &mut [f64], fs: f64, cutoff_hz: f64) {
    if x.len() < 4 {
        return;
    }
    let wc = libm::tan(std::f64::consts::PI * cutoff_hz / fs);
    let k1 = std::f64::consts::SQRT_2 * wc;
    let k2 = wc * wc;
    let a0 = 1.0 + k1 + k2;
    let (b0, b1, b2) = (k2 / a0, 2.0 * k2 / a0, k2 / a0);
    let (a1, a2) = (2.0 * (k2 - 1.0) / a0, (1.0 - k1 + k2) / a0);
    let run = |x: &[f64]| -> Vec<f64> {
        let mut y = Vec::with_capacity(x.len());
        let (mut x1, mut x2, mut y1, mut y2) = (x[0], x[0], x[0], x[0]);
        for &v in x {
            let o = b0 * v + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
            x2 = x1;
            x1 = v;
            y2 = y1;
            y1 = o;
            y.push(o);
        }
        y
    };
    let pad = (3 * (fs / cutoff_hz).ceil() as usize).min(x.len() - 1);
    let l = x.len() - 1;
    let mut ext = Vec::with_capacity(x.len() + 2 * pad);
    for i in (1..=pad).rev() {
        ext.push(2.0 * x[0] - x[i]);
    }
    ext.extend_from_slice(x);
    for i in 1..=pad {
        ext.push(2.0 * x[l] - x[l - i]);
    }
    let mut y = run(&ext);
    y.reverse();
    let mut z = run(&y);
    z.reverse();
    x.copy_from_slice(&z[pad..pad + x.len()]);
}

/// [`filtfilt`] over each run of present samples of every marker coordinate.
pub fn lowpass(t: &mut Trajectory, cutoff_hz: f64) -> Result<()> {
    let fs = t.rate_hz;
    if !(cutoff_hz.is_finite() && cutoff_hz > 0.0 && cutoff_hz < fs / 2.0) {
        return Err(bad(
            "lowpass_hz",
            format!("{cutoff_hz} Hz: the cutoff must be above 0 and below half the rate ({} Hz)", fs / 2.0),
        ));
    }
    let (m, n) = (t.markers(), t.frames());
    for k in 0..m {
        for a in 0..3 {
            let mut f = 0;
            while f < n {
                if !t.data[(f * m + k) * 3 + a].is_finite() {
                    f += 1;
                    continue;
                }
                let s = f;
                while f < n && t.data[(f * m + k) * 3 + a].is_finite() {
                    f += 1;
                }
                let mut seg: Vec<f64> = (s..f).map(|g| t.data[(g * m + k) * 3 + a]).collect();
                filtfilt(&mut seg, fs, cutoff_hz);
                for (i, g) in (s..f).enumerate() {
                    t.data[(g * m + k) * 3 + a] = seg[i];
                }
            }
        }
    }
    Ok(())
}

/// The frames [`resample`] makes of `n` frames at `rate_in`.
pub fn resampled_frames(n: usize, rate_in: f64, rate_out: f64, time_scale: f64) -> usize {
    let duration = (n.max(1) - 1) as f64 / rate_in * time_scale;
    (duration * rate_out + 1e-9).floor() as usize + 1
}

/// Resamples to `rate_out` with output frame j at file time `j / rate_out / time_scale`… i.e. playback
/// time scaled by `time_scale`. Catmull-Rom cubic between present samples, linear at the ends of a run,
/// missing when either neighbour is missing.
pub fn resample(t: &Trajectory, rate_out: f64, time_scale: f64) -> Trajectory {
    let (m, n) = (t.markers(), t.frames());
    let nout = resampled_frames(n, t.rate_hz, rate_out, time_scale);
    let mut data = vec![f64::NAN; nout * m * 3];
    for j in 0..nout {
        let u = j as f64 / rate_out / time_scale * t.rate_hz;
        let i = (u.floor() as usize).min(n - 1);
        let s = u - i as f64;
        for k in 0..m {
            let p1 = pt(&t.data, m, i, k);
            let p = if s < 1e-12 || i + 1 >= n {
                p1
            } else {
                let p2 = pt(&t.data, m, i + 1, k);
                let p0 = if i >= 1 { pt(&t.data, m, i - 1, k) } else { DVec3::NAN };
                let p3 = if i + 2 < n { pt(&t.data, m, i + 2, k) } else { DVec3::NAN };
                if !(present(p1) && present(p2)) {
                    DVec3::NAN
                } else if present(p0) && present(p3) {
                    let (s2, s3) = (s * s, s * s * s);
                    (p1 * 2.0
                        + (p2 - p0) * s
                        + (p0 * 2.0 - p1 * 5.0 + p2 * 4.0 - p3) * s2
                        + (p1 * 3.0 - p0 - p2 * 3.0 + p3) * s3)
                        * 0.5
                } else {
                    p1.lerp(p2, s)
                }
            };
            set(&mut data, m, j, k, p);
        }
    }
    Trajectory {
        names: t.names.clone(),
        rate_hz: rate_out,
        units: t.units,
        data,
        warnings: Vec::new(),
        not_markers: Vec::new(),
    }
}
