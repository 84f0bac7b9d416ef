//! A blocked split of a take into a training part and a test part, with a guard gap between them:
//! everything that is fitted (the preparation's data-driven setup, the warp, a calibration) sees only
//! the training part, and the test part's figures are reported apart. Frames at 60 Hz are strongly
//! autocorrelated, so a random split would leak; the gap keeps the low-pass filter and the dynamics of
//! the last training frames out of the test part.

use crate::error::{CoreError, Result};
use serde::{Deserialize, Serialize};

/// The shortest part a split makes (s): a test part of a second or so has too few independent
/// samples to judge a fit by.
pub const MIN_PART_S: f64 = 2.0;

/// How to split a take: the last `test_fraction` of its frames are the test part, with `gap_s`
/// seconds before them in neither part.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SplitOptions {
    /// The test part's share of the frames. Default 0.3. Bounds: 0 < f < 1.
    pub test_fraction: f64,
    /// The gap between the parts (s). Default 1. Bounds: 0 … 60 s.
    pub gap_s: f64,
}

impl Default for SplitOptions {
    fn default() -> Self {
        SplitOptions { test_fraction: 0.3, gap_s: 1.0 }
    }
}

impl SplitOptions {
    /// The split with this test fraction and the default gap.
    pub fn with_fraction(test_fraction: f64) -> Self {
        SplitOptions { test_fraction, ..SplitOptions::default() }
    }

    /// Checks the bounds; the error names the field.
    pub fn validate(&self) -> Result<()> {
        if !(self.test_fraction.is_finite() && self.test_fraction > 0.0 && self.test_fraction < 1.0) {
            return Err(CoreError::arg(
                "test_split",
                format!("{}: the test part's share of the frames must be between 0 and 1", self.test_fraction),
            ));
        }
        if !(self.gap_s.is_finite() && (0.0..=60.0).contains(&self.gap_s)) {
            return Err(CoreError::arg("test_gap_s", format!("{} s: must be between 0 and 60 s", self.gap_s)));
        }
        Ok(())
    }
}

/// The two parts of a take, in its frames (half-open ranges).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Split {
    /// The training part: frames `train[0] .. train[1]`.
    pub train: [usize; 2],
    /// The test part: frames `test[0] .. test[1]`.
    pub test: [usize; 2],
}

impl Split {
    /// The split of `frames` frames at `rate_hz`. Refuses parts shorter than [`MIN_PART_S`].
    pub fn new(frames: usize, rate_hz: f64, o: &SplitOptions) -> Result<Split> {
        o.validate()?;
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(CoreError::arg("rate_hz", format!("{rate_hz} Hz: a split needs a positive rate")));
        }
        let test_start = ((frames as f64 * (1.0 - o.test_fraction)).ceil() as usize).min(frames);
        let gap = (o.gap_s * rate_hz).round() as usize;
        let train_end = test_start.saturating_sub(gap);
        let secs = |n: usize| n as f64 / rate_hz;
        let (test_s, train_s) = (secs(frames - test_start), secs(train_end));
        if test_s < MIN_PART_S || train_s < MIN_PART_S {
            return Err(CoreError::arg(
                "test_split",
                format!(
                    "{frames} frames at {rate_hz} Hz split into {train_s:.2} s of training and {test_s:.2} s of test \
                     (with a {} s gap): each part needs at least {MIN_PART_S} s",
                    o.gap_s
                ),
            ));
        }
        Ok(Split { train: [0, train_end], test: [test_start, frames] })
    }

    /// The training part's frames.
    pub fn train(&self) -> std::ops::Range<usize> {
        self.train[0]..self.train[1]
    }

    /// The test part's frames.
    pub fn test(&self) -> std::ops::Range<usize> {
        self.test[0]..self.test[1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_last_thirty_percent_after_a_one_second_gap() {
        let s = Split::new(1000, 60.0, &SplitOptions::default()).unwrap();
        assert_eq!(s.test, [700, 1000]);
        assert_eq!(s.train, [0, 640]);
        assert!(s.train[1] <= s.test[0]);
    }

    #[test]
    fn a_test_part_shorter_than_two_seconds_is_refused() {
        // 0.3 × 390 frames = 117 frames = 1.95 s at 60 Hz
        let e = Split::new(390, 60.0, &SplitOptions::default()).unwrap_err().to_string();
        assert!(e.contains("at least 2 s"), "{e}");
        assert!(Split::new(400, 60.0, &SplitOptions::default()).is_ok());
        assert!(Split::new(1000, 60.0, &SplitOptions::with_fraction(1.0)).is_err());
        assert!(Split::new(1000, 60.0, &SplitOptions { test_fraction: 0.3, gap_s: -1.0 }).is_err());
    }
}
