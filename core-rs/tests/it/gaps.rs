//! A recording with gaps (markers lost for a few frames, as occlusions leave them): the inversion keeps
//! its Jacobian across them — no finite differences at every change of the markers present — and the
//! evaluation's correlations count the frames where a marker is present, not nothing.
use crate::common;
use facedyn_core::evaluation::{Part, SplitOptions};
use facedyn_core::inversion::track::InversionOptions;
use facedyn_core::io::{Format, Trajectory};
use facedyn_core::preprocess::PrepareOptions;
use facedyn_core::{ModelConfig, Study};

const FRAMES: usize = 480;

/// JawMoCap's first eight seconds.
fn take() -> Trajectory {
    let (_, mut t) = common::read_shared("data/animface/JawMoCap.trc");
    t.data.truncate(FRAMES * 3 * t.markers());
    t
}

/// `t` with every third marker lost for 6 frames at a time, three times over the take, each marker at
/// its own frames.
fn with_gaps(mut t: Trajectory) -> Trajectory {
    let m = t.markers();
    for k in (0..m).step_by(3) {
        for g in 0..3 {
            let start = 30 + 140 * g + 7 * k % 90;
            for f in start..start + 6 {
                t.data[(f * m + k) * 3..(f * m + k) * 3 + 3].fill(f64::NAN);
            }
        }
    }
    t
}

/// Evaluations per frame and the test part.
fn run(t: Trajectory) -> (f64, Part) {
    let mut s = Study::new(&ModelConfig::default()).unwrap();
    s.set_split(Some(SplitOptions::default())).unwrap();
    s.set_recording(Format::Trc, t);
    s.prepare(&PrepareOptions::default()).unwrap();
    s.start_inversion(&InversionOptions::default()).unwrap();
    s.run(&mut |_| true).unwrap();
    let evals = s.report(None, None).unwrap().evals_per_frame;
    (evals, s.evaluate().unwrap().test.unwrap())
}

#[test]
fn gaps_keep_the_jacobian_and_the_correlations() {
    let t = take();
    let (plain_evals, plain) = run(t.clone());
    let (gap_evals, gappy) = run(with_gaps(t));
    let rms = |p: &Part| p.table3.as_ref().unwrap().median;
    println!(
        "evaluations per frame {plain_evals:.2} → {gap_evals:.2} with gaps; test RMS {:.3} → {:.3} mm, ρ {:?} → {:?}",
        rms(&plain),
        rms(&gappy),
        plain.mean_rho_tracked,
        gappy.mean_rho_tracked
    );
    // each change of the markers present used to cost a Jacobian by finite differences (20 simulations)
    assert!(
        gap_evals <= 1.25 * plain_evals,
        "{gap_evals:.2} evaluations per frame with gaps, {plain_evals:.2} without"
    );
    let (a, b) = (plain.mean_rho_tracked.unwrap(), gappy.mean_rho_tracked.expect("ρ over the frames present"));
    assert!((a - b).abs() < 0.1, "ρ {a:.3} without gaps, {b:.3} with");
    assert!((rms(&gappy) / rms(&plain) - 1.0).abs() < 0.15, "test RMS {} vs {}", rms(&gappy), rms(&plain));
}
