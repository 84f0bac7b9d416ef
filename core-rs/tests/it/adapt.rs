//! The model adapted to a talker: a synthetic talker (the default face warped by a known spline, driven
//! by known commands) is recorded at some of its nodes; adapting the default face to that recording
//! recovers the talker's face, and inverting it fits the markers (and follows the commands as far as
//! they are identifiable).
use crate::common;
use facedyn_core::inversion::track::{Constraint, InversionOptions, Solver};
use facedyn_core::io::Format;
use facedyn_core::math::metrics;
use facedyn_core::physics::config::AdaptConfig;
use facedyn_core::preprocess::PrepareOptions;
use facedyn_core::{Model, ModelConfig, MuscleSet, Study};
use glam::DVec3;

/// Every 13th epidermal node, and the mouth and chin landmarks.
fn marker_nodes(ns: usize) -> Vec<u32> {
    let mut v: Vec<u32> = (0..ns as u32).step_by(13).collect();
    for n in [0, 17, 61, 291, 152, 199, 13, 14] {
        if !v.contains(&n) {
            v.push(n);
        }
    }
    v
}

#[test]
fn a_warped_talker_is_recovered_and_so_are_its_commands() {
    let generic = Model::new(&ModelConfig::with_muscles(MuscleSet::Paper)).unwrap();
    // the talker: 12 % wider, 5 % shorter, the lower face 4 mm further forward
    let g = |p: DVec3| DVec3::new(p.x * 1.12, p.y * 0.95, p.z + 0.004 * (-(p.y + 0.05) * 20.0).exp().min(1.0));
    let ns = generic.ns;
    let shape: Vec<(u32, [f64; 3])> =
        (0..ns as u32).step_by(7).map(|v| (v, g(generic.rest[v as usize]).to_array())).collect();
    let talker = Model::new(&ModelConfig {
        adapt: Some(AdaptConfig { landmarks: shape, smoothing_m: 0.0 }),
        ..ModelConfig::with_muscles(MuscleSet::Paper)
    })
    .unwrap();
    // known smooth commands, jaw at rest
    let frames = 60;
    let cmds: Vec<Vec<f64>> =
        (0..frames).map(|f| (0..7).map(|c| 0.5 + 0.4 * ((f as f64) * 0.08 + c as f64).sin()).collect()).collect();
    let nodes = marker_nodes(ns);
    let (mut ws, mut s) = (talker.workspace(), talker.rest_state());
    let mut data = Vec::new();
    for c in &cmds {
        talker.step_frame(&mut ws, &mut s, c, 0.0).unwrap();
        for &v in &nodes {
            data.extend((s.x[v as usize] * 1000.0).to_array());
        }
    }
    // the rest frame first: the recording starts at rest
    let rest_frame: Vec<f64> = nodes.iter().flat_map(|&v| (talker.rest[v as usize] * 1000.0).to_array()).collect();
    let data = [rest_frame, data].concat();
    let t = common::node_recording(&nodes, data);
    let mut study = Study::new(&ModelConfig::with_muscles(MuscleSet::Paper)).unwrap();
    study.set_recording(Format::Csv, t);
    // the rest frame is given: the drive never comes back to rest, so the data's most neutral frame is not it
    let o = PrepareOptions {
        reference_frame: Some(0),
        adapt: true,
        adapt_smoothing_m: 0.0,
        correspondences: nodes.iter().map(|v| (format!("N{v}"), *v)).collect(),
        ..Default::default()
    };
    let p = study.prepare(&o).unwrap().clone();
    println!("{:?} {:?}", p.steps, p.jaw_deg);
    let a = p.adapt.as_ref().unwrap();
    assert!(a.rest_residual_mm < 0.01, "{}", a.rest_residual_mm);
    // the adapted face is the talker's, up to the rigid registration: compare every epidermal node after
    // a rigid fit
    let adapted = study.model();
    let (r, tr) = facedyn_core::preprocess::kabsch(&adapted.rest[..ns], &talker.rest[..ns], &vec![1.0; ns]).unwrap();
    let d: Vec<f64> = (0..ns).map(|v| (r * adapted.rest[v] + tr).distance(talker.rest[v]) * 1e3).collect();
    let rms = (d.iter().map(|x| x * x).sum::<f64>() / ns as f64).sqrt();
    assert!(rms < 1.0, "the adapted face is {rms:.2} mm RMS from the talker's");
    let generic_rms =
        ((0..ns).map(|v| generic.rest[v].distance_squared(talker.rest[v])).sum::<f64>() / ns as f64).sqrt() * 1e3;
    assert!(rms < 0.2 * generic_rms, "adapted {rms:.2} mm vs the default face {generic_rms:.2} mm from the talker");
    // its commands come back
    // made by the model itself: exactly identifiable, so the paper's unregularised cost
    study.start_inversion(&InversionOptions::new(Solver::GaussNewton, Constraint::Bounds)).unwrap();
    study.run(&mut |_| true).unwrap();
    let inv = study.commands();
    assert_eq!(inv.len(), frames + 1);
    let rs: Vec<f64> = (0..study.model().nc())
        .map(|c| {
            let truth: Vec<f64> = cmds.iter().map(|u| u[c]).collect();
            let got: Vec<f64> = inv[1..].iter().map(|u| u[c]).collect();
            metrics::pearson(&truth[5..], &got[5..])
        })
        .collect();
    let ev = study.evaluate().unwrap();
    println!("adapted face {rms:.3} mm from the talker's (default face {generic_rms:.2} mm); r per control {rs:.3?}; RMS median {:.4} mm", ev.table3.as_ref().unwrap().median);
    let median = ev.table3.unwrap().median;
    assert!(median < 0.1, "RMS median {median} mm");
    // seven controls all moving at once are not all identifiable from the markers (the paper's Table I):
    // measured r 0.49 … 0.88, mean 0.67 (2026-12-15)
    let mean = rs.iter().sum::<f64>() / rs.len() as f64;
    assert!(mean > 0.5 && rs.iter().all(|r| *r > 0.3), "r per control {rs:.3?}");
}

#[test]
fn a_warp_that_folds_the_face_is_refused_by_name() {
    let generic = Model::new(&ModelConfig::default()).unwrap();
    // pull one node through the face: the tissue folds
    let mut shape: Vec<(u32, [f64; 3])> =
        (0..generic.ns as u32).step_by(11).map(|v| (v, generic.rest[v as usize].to_array())).collect();
    shape[3].1[2] -= 0.08;
    let e = Model::new(&ModelConfig {
        adapt: Some(AdaptConfig { landmarks: shape, smoothing_m: 0.0 }),
        ..Default::default()
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("adapt") && e.contains("folds"), "{e}");
}
