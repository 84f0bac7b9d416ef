//! The evaluation protocol: figures in the talker's millimetres whatever scale the registration gave the
//! targets, and a blocked test split whose training part alone chooses the setup.
use crate::common;
use facedyn_core::evaluation::SplitOptions;
use facedyn_core::inversion::track::InversionOptions;
use facedyn_core::io::{Format, Trajectory};
use facedyn_core::math::metrics::sd3;
use facedyn_core::preprocess::PrepareOptions;
use facedyn_core::{Face, ModelConfig, Study};
use glam::DVec3;

/// A talker 30 % wider, 10 % taller and 20 % deeper than the default face: the default face's markers
/// under the random drive, scaled per axis (mm).
fn big_talker(frames: usize) -> (Trajectory, Vec<u32>) {
    let mut face = Face::new(&ModelConfig::default()).unwrap();
    let nodes: Vec<u32> = (0..face.model.ns as u32).step_by(23).collect();
    let mut t = common::markers_on_nodes(&mut face, &nodes, frames);
    for p in t.data.chunks_mut(3) {
        p[0] *= 1.3;
        p[1] *= 1.1;
        p[2] *= 1.2;
    }
    (t, nodes)
}

fn options(nodes: &[u32]) -> PrepareOptions {
    PrepareOptions {
        head: Some(Vec::new()),
        jaw: Some(Vec::new()),
        correspondences: nodes.iter().map(|v| (format!("N{v}"), *v)).collect(),
        ..Default::default()
    }
}

/// Table III's movement of the recording's own markers (mm): 2 × the RMS of their 3-D s.d.
fn movement(t: &Trajectory, markers: &[usize]) -> f64 {
    let m = t.markers();
    let sds: Vec<f64> = markers
        .iter()
        .map(|&k| {
            let p: Vec<DVec3> =
                t.data.chunks(3 * m).map(|f| DVec3::new(f[3 * k], f[3 * k + 1], f[3 * k + 2])).collect();
            sd3(&p)
        })
        .collect();
    2.0 * (sds.iter().map(|s| s * s).sum::<f64>() / sds.len() as f64).sqrt()
}

#[test]
fn figures_are_in_the_talkers_millimetres_whatever_the_registrations_scale() {
    let (t, nodes) = big_talker(90);
    let mut study = Study::new(&ModelConfig::default()).unwrap();
    study.set_recording(Format::Csv, t.clone());
    let p = study.prepare(&options(&nodes)).unwrap().clone();
    assert!(p.target_scale.iter().all(|s| *s < 0.95), "the registration shrinks this talker: {:?}", p.target_scale);
    study.truncate(40).unwrap();
    study.start_inversion(&InversionOptions::default()).unwrap();
    let mut live = Vec::new();
    study
        .run(&mut |r| {
            live.push((r.rms_talker_mm, r.rms_mm));
            true
        })
        .unwrap();
    let ev = study.evaluate().unwrap();
    assert_eq!(ev.units, "talker_mm");
    // each frame's figure as it is solved (the page's progress) is the evaluation's, to the bit, and
    // not the solver's model-space one
    let frames: Vec<Option<f64>> = live.iter().map(|l| l.0).collect();
    assert_eq!(frames, ev.frame_rms_mm, "the frames' talker RMS as solved against the evaluation's");
    assert!(live.iter().all(|(t, m)| t.unwrap() > *m), "the talker's mm are larger here: {live:?}");
    let tracked: Vec<usize> = study.tracked().iter().map(|p| p.0).collect();
    let mut first = t.clone();
    first.data.truncate(40 * 3 * t.markers());
    let raw = movement(&first, &tracked);
    let (talker, model) = (ev.table3.as_ref().unwrap(), ev.table3_model_mm.as_ref().unwrap());
    assert!((talker.movement - raw).abs() < 1e-6 * raw, "talker's movement {} vs the file's {raw}", talker.movement);
    assert!(
        model.movement < 0.95 * talker.movement,
        "the model's mm are smaller: {} vs {}",
        model.movement,
        talker.movement
    );
    assert!(
        talker.median > model.median,
        "the misfit is larger in the talker's mm: {} vs {}",
        talker.median,
        model.median
    );
}

#[test]
fn a_split_chooses_the_setup_on_its_training_part_and_reports_both_parts_beside_the_floor() {
    let (t, nodes) = big_talker(420);
    let mut study = Study::new(&ModelConfig::default()).unwrap();
    study.set_split(Some(SplitOptions::default())).unwrap();
    study.set_recording(Format::Csv, t);
    let o = PrepareOptions { correspondences: Vec::new(), ..options(&nodes) };
    let p = study.prepare(&o).unwrap().clone();
    let split = study.split().unwrap();
    assert_eq!(split.test, [294, 420]);
    assert_eq!(split.train, [0, 234]);
    assert!(p.setup.rest_frame < split.train[1], "the rest frame {} was chosen from the test part", p.setup.rest_frame);
    study.start_inversion(&InversionOptions::default()).unwrap();
    study.run(&mut |_| true).unwrap();
    let ev = study.evaluate().unwrap();
    let (train, test) = (ev.train.unwrap(), ev.test.unwrap());
    assert_eq!(test.frames, split.test);
    assert_eq!(test.pca_k, study.model().nc());
    let floor = test.pca_floor_mm.unwrap();
    assert!(floor.is_finite() && floor >= 0.0, "{floor}");
    assert!(test.pca7_mm.unwrap() >= floor - 1e-9, "7 components fit no better than {}", test.pca_k);
    assert!(train.pca_floor_mm.unwrap() <= floor + 1e-9, "the floor fits its own training part best");
    let r = test.over_pca_floor.unwrap();
    assert!((r - test.table3.as_ref().unwrap().median / floor).abs() < 1e-12);
    assert!(test.commands_at_bound.is_some_and(|b| (0.0..=1.0).contains(&b)));
}

#[test]
fn a_test_part_shorter_than_two_seconds_is_refused_and_the_targets_stay() {
    let (t, nodes) = big_talker(180);
    let mut study = Study::new(&ModelConfig::default()).unwrap();
    study.set_recording(Format::Csv, t);
    study.prepare(&options(&nodes)).unwrap();
    study.set_split(Some(SplitOptions::default())).unwrap();
    let e = study.prepare(&options(&nodes)).unwrap_err().to_string();
    assert!(e.contains("at least 2 s"), "{e}");
    assert_eq!(study.frames(), 180, "the targets prepared before stay");
    assert!(study.set_split(Some(SplitOptions::with_fraction(1.5))).is_err());
}
