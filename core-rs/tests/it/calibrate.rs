//! Calibration on a synthetic talker: the default face driven by known commands, its markers displaced
//! by a known field linear in those commands (what this face's muscles cannot do); calibrated on the
//! training part, the test part fits better, and the held-out markers take no part in the fit.
use crate::common;
use facedyn_core::inversion::track::InversionOptions;
use facedyn_core::io::Trajectory;
use facedyn_core::study::{calibrate, CalibrateOptions};
use facedyn_core::{Face, ModelConfig, Study};

const FRAMES: usize = 480;

/// The talker's markers (mm) on every 29th epidermal node: the default face under a smooth drive of
/// every control, with the lower face's motion 40 % larger than the default face's muscles make it (the
/// real takes' model moves at 0.45–0.8 of the data's amplitude, `facedyn diagnose`).
fn talker() -> (Trajectory, Vec<u32>) {
    let mut face = Face::new(&ModelConfig::default()).unwrap();
    let nodes: Vec<u32> = (0..face.model.ns as u32).step_by(29).collect();
    let nc = face.model.nc();
    let rest: Vec<glam::DVec3> = nodes.iter().map(|&v| face.state.x[v as usize] * 1000.0).collect();
    let mut data = Vec::new();
    for f in 0..FRAMES {
        let t = f as f64 / 60.0;
        let u: Vec<f64> = (0..nc).map(|c| 0.3 + 0.25 * (t * (0.7 + 0.13 * c as f64) + c as f64).sin()).collect();
        face.step_frame(&u, 0.0).unwrap();
        for (&v, r) in nodes.iter().zip(&rest) {
            let p = face.state.x[v as usize] * 1000.0;
            let low = (-(r.y + 20.0) / 15.0).exp().min(1.0);
            data.extend((*r + (p - *r) * (1.0 + 0.4 * low)).to_array());
        }
    }
    let t = common::node_recording(&nodes, data);
    (t, nodes)
}

/// The test part's RMS median; each frame's talker RMS as it was solved is checked against the
/// evaluation's (with a profile's corrective added in both).
fn test_rms(s: &mut Study) -> f64 {
    s.start_inversion(&InversionOptions::default()).unwrap();
    let mut live = Vec::new();
    s.run(&mut |r| {
        live.push(r.rms_talker_mm);
        true
    })
    .unwrap();
    let ev = s.evaluate().unwrap();
    assert_eq!(live, ev.frame_rms_mm, "the frames' talker RMS as solved against the evaluation's");
    ev.test.unwrap().table3.unwrap().median
}

#[test]
fn the_corrective_learns_what_the_muscles_cannot_do_and_never_reads_the_held_out_markers() {
    let (t, nodes) = talker();
    let held: Vec<String> = [3, 7, 11].iter().map(|&k| format!("N{}", nodes[k])).collect();
    let mut s = common::split_node_study(t.clone(), &nodes, &held);
    let before = test_rms(&mut s);
    let mut calls = 0;
    let cal = calibrate(
        std::slice::from_mut(&mut s),
        &InversionOptions::default(),
        &CalibrateOptions::default(),
        &mut |_, _| {
            calls += 1;
            true
        },
    )
    .unwrap();
    assert!(calls >= 2, "progress is reported per round");
    assert!(cal.profile.corrective.is_some());
    let after = test_rms(&mut s);
    let ev = s.evaluate().unwrap();
    let share = ev.corrective.as_ref().unwrap();
    assert_eq!(
        share.without_test_rms_mm.map(|x| (x * 1e9).round()),
        Some((before * 1e9).round()),
        "the commands are the physics' own"
    );
    println!("test RMS {before:.3} mm before, {after:.3} mm calibrated; rounds {:?}", cal.rounds);
    assert!(after < 0.6 * before, "test RMS {after:.3} mm calibrated against {before:.3} mm");
    // the held-out markers' data changed: nothing fitted changes
    let mut moved = t.clone();
    let m = moved.markers();
    let held_idx: Vec<usize> = held.iter().map(|h| moved.names.iter().position(|n| n == h).unwrap()).collect();
    for (f, frame) in moved.data.chunks_mut(3 * m).enumerate() {
        for &k in &held_idx {
            frame[3 * k + 2] += 3.0 * (f as f64 * 0.1).sin();
        }
    }
    let mut s2 = common::split_node_study(moved, &nodes, &held);
    let cal2 = calibrate(
        std::slice::from_mut(&mut s2),
        &InversionOptions::default(),
        &CalibrateOptions::default(),
        &mut |_, _| true,
    )
    .unwrap();
    assert_eq!(cal2.profile, cal.profile, "the held-out markers moved the profile");
    // a cancelled calibration says so
    let e = calibrate(
        std::slice::from_mut(&mut s2),
        &InversionOptions::default(),
        &CalibrateOptions::default(),
        &mut |_, _| false,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("cancelled"), "{e}");
}
