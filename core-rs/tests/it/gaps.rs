//! A recording with gaps (markers lost for a few frames, as occlusions leave them): the inversion keeps
//! its Jacobian across them — no finite differences at every change of the markers present — and the
//! evaluation's correlations count the frames where a marker is present, not nothing. Short tracking
//! spikes become gaps; a landmark lost where the take is most neutral leaves the rest to a full frame.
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

/// The take prepared with a test split and inverted.
fn study(t: Trajectory) -> Study {
    let mut s = Study::new(&ModelConfig::default()).unwrap();
    s.set_split(Some(SplitOptions::default())).unwrap();
    s.set_recording(Format::Trc, t);
    s.prepare(&PrepareOptions::default()).unwrap();
    s.start_inversion(&InversionOptions::default()).unwrap();
    s.run(&mut |_| true).unwrap();
    s
}

/// Evaluations per frame and the test part.
fn run(t: Trajectory) -> (f64, Part) {
    let s = study(t);
    let evals = s.report(None, None).unwrap().evals_per_frame;
    (evals, s.evaluate().unwrap().test.unwrap())
}

fn marker(t: &Trajectory, name: &str) -> usize {
    t.names.iter().position(|n| n == name).unwrap()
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

#[test]
fn tracking_spikes_become_gaps_and_the_fit_is_the_clean_takes() {
    let t = take();
    let m = t.markers();
    let mut spiked = t.clone();
    // two-frame spikes of 12 mm (under the 20-mm single-frame glitch): on a forehead marker, the lip, the chin
    let spikes = [("ForeHead_M", 60), ("Mouth_Up", 200), ("Chin", 330), ("Leyebrow_Outside", 420)];
    for (name, f) in spikes {
        let k = marker(&t, name);
        for g in f..f + 2 {
            spiked.data[(g * m + k) * 3] += 12.0 * t.units.to_metres().recip() * 1e-3;
        }
    }
    let (clean, dirty) = (study(t), study(spiked));
    let w = &dirty.prepared().unwrap().warnings;
    assert!(w.iter().any(|x| x.starts_with("8 samples") && x.contains("tracking spikes")), "{w:?}");
    let rep = dirty.report(None, None).unwrap();
    assert!(rep.stopped.is_none() && rep.frames == FRAMES, "{:?}", rep.stopped);
    let rms = |s: &Study| s.evaluate().unwrap().table3.unwrap().median;
    assert!(
        (rms(&dirty) / rms(&clean) - 1.0).abs() < 0.05,
        "RMS median {} with the spikes, {} without",
        rms(&dirty),
        rms(&clean)
    );
}

#[test]
fn a_landmark_lost_where_the_take_is_most_neutral_leaves_the_rest_to_a_full_frame() {
    let t = take();
    let m = t.markers();
    let mut lost = t.clone();
    // the upper lip (a landmark the registration is anchored on) lost for the first 3.3 s and a cheek
    // from 1.5 s to 4.2 s, in a training part of 4.6 s: a stretch as neutral as any, where a missing
    // marker used to count little
    for (name, frames) in [("Mouth_Up", 0..200), ("Lcheek_Up", 90..250)] {
        let k = marker(&t, name);
        for f in frames {
            lost.data[(f * m + k) * 3..(f * m + k) * 3 + 3].fill(f64::NAN);
        }
    }
    let s = study(lost);
    let p = s.prepared().unwrap();
    let rf = p.setup.rest_frame;
    assert!(rf >= 250, "rest frame {rf}, where the upper lip or the cheek is missing");
    assert!(p.registration.rms_mm.is_finite(), "{:?}", p.registration);
    let rep = s.report(None, None).unwrap();
    assert!(rep.stopped.is_none() && rep.frames == FRAMES, "{:?}", rep.stopped);
    assert!(p.setup.landmarks.iter().any(|(n, _)| n == "Mouth_Up"), "{:?}", p.setup.landmarks);
}
