//! Degenerate recordings get warnings, refusals or masks, never nonsense: a recording that does not
//! move, coordinates past ±50 m, a one-frame tracking glitch.
use crate::common;
use facedyn_core::inversion::track::InversionOptions;
use facedyn_core::io::{trc, Format};
use facedyn_core::preprocess::PrepareOptions;
use facedyn_core::{ModelConfig, Study};

fn jaw_take(frames: usize) -> facedyn_core::io::Trajectory {
    let (_, mut t) = common::read_shared("data/animface/JawMoCap.trc");
    t.data.truncate(frames * 3 * t.markers());
    t
}

fn invert(t: facedyn_core::io::Trajectory) -> (Study, serde_json::Value) {
    let mut s = Study::new(&ModelConfig::default()).unwrap();
    s.set_recording(Format::Trc, t);
    // the setup fixed (head, rest frame, no jaw), so that a masked sample cannot move the choices
    let o = PrepareOptions {
        head: Some(["ForeHead_M", "ForeHead_L", "ForeHead_R", "NoseTop"].map(String::from).to_vec()),
        reference_frame: Some(0),
        jaw: Some(Vec::new()),
        held_out: vec!["Mouth_DownR".into()],
        ..Default::default()
    };
    s.prepare(&o).unwrap();
    s.start_inversion(&InversionOptions::default()).unwrap();
    s.run(&mut |_| true).unwrap();
    let r: serde_json::Value = serde_json::from_str(&s.report_json().unwrap()).unwrap();
    (s, r)
}

#[test]
fn a_recording_that_does_not_move_is_warned_about_and_has_no_correlation() {
    let mut t = jaw_take(60);
    let m = t.markers();
    let first: Vec<f64> = t.data[..3 * m].to_vec();
    for f in 1..60 {
        t.data[3 * m * f..3 * m * (f + 1)].copy_from_slice(&first);
    }
    let (s, r) = invert(t);
    let w = &s.prepared().unwrap().warnings;
    assert!(w.iter().any(|x| x.contains("does not move")), "{w:?}");
    for list in ["tracked", "held_out"] {
        for fit in r["evaluation"][list].as_array().unwrap() {
            assert!(fit["rho"].is_null(), "{}: ρ {} for a marker that does not move", fit["marker"], fit["rho"]);
        }
    }
    assert!(r["evaluation"]["mean_rho_tracked"].is_null() && r["evaluation"]["mean_rho_held_out"].is_null());
    assert_eq!(r["frames"], 60);
}

#[test]
fn samples_past_fifty_metres_are_masked_with_the_marker_frames_and_count() {
    let mut t = jaw_take(10);
    let m = t.markers();
    for f in [2, 3, 4, 7] {
        t.data[(f * m + 3) * 3 + 1] = 1e308;
    }
    // a hand 10.0009 m from the origin of a large capture volume is a real sample (the old bound refused it)
    t.data[(5 * m + 2) * 3] = 10_000.9;
    let r = facedyn_core::io::trc::read(&trc::write(&t, "x.trc")).unwrap();
    let w = r.warnings.iter().find(|w| w.contains(&format!("`{}`", t.names[3]))).expect("a warning naming the marker");
    assert!(w.contains("4 sample(s)") && w.contains("frames 2–4, 7") && w.contains("50 m"), "{w}");
    assert_eq!(r.warnings.iter().filter(|w| w.contains("beyond")).count(), 1, "{:?}", r.warnings);
    for f in 0..10 {
        let masked = [2, 3, 4, 7].contains(&f);
        assert_eq!(r.data[(f * m + 3) * 3].is_nan(), masked, "frame {f}");
    }
    assert_eq!(r.data[(5 * m + 2) * 3], 10_000.9);
    assert_eq!(r.missing_samples(), t.missing_samples() + 4);
    // no usable sample left: refused, saying why
    let mut all = t.clone();
    all.data.iter_mut().for_each(|v| *v = 1e300);
    let e = facedyn_core::io::trc::read(&trc::write(&all, "x.trc")).unwrap_err().to_string();
    assert!(e.contains("no usable marker") && e.contains("50 m"), "{e}");
    // in metres, in the model's frame: the Study refuses it, naming the frame and marker
    let mut s = Study::new(&ModelConfig::default()).unwrap();
    let frames = vec![vec![glam::DVec3::new(0.0, 51.0, 0.0)], vec![glam::DVec3::ZERO]];
    let e = s.load_targets(vec!["A".into()], 60.0, frames).unwrap_err().to_string();
    assert!(e.contains("frame 0") && e.contains("`A`"), "{e}");
}

#[test]
fn a_one_frame_glitch_is_masked_and_the_inversion_goes_on() {
    let frames = 200;
    let clean = jaw_take(frames);
    let mut t = clean.clone();
    let m = t.markers();
    let k = t.names.iter().position(|n| n == "Mouth_Up").unwrap();
    t.data[(50 * m + k) * 3 + 1] += 45.0; // 45 mm up for one frame: a marker swap
    let (s, r) = invert(t);
    let w = &s.prepared().unwrap().warnings;
    assert!(w.iter().any(|x| x.contains("1 single-frame jumps") && x.contains("Mouth_Up at frame 50")), "{w:?}");
    assert_eq!(r["frames"], frames, "the inversion ran to the end: {}", r["stopped"]);
    assert!(r["stopped"].is_null());
    let (_, rc) = invert(clean);
    let (a, b) =
        (r["evaluation"]["table3"]["median"].as_f64().unwrap(), rc["evaluation"]["table3"]["median"].as_f64().unwrap());
    assert!((a - b).abs() < 0.05, "RMS median {a} mm with the glitch masked vs {b} mm without it");
    assert!(r["rms_mm"].as_array().unwrap().iter().all(|v| v.as_f64().is_some_and(|x| x < 10.0)));
}

#[test]
fn a_recording_with_no_marker_on_the_moving_skin_is_prepared_with_nothing_tracked() {
    // fifteen forehead markers on the paper's face (no muscle of its lower face moves them; the whole
    // face's frontalis would): registered to the face (enough to show its shape), but none is tracked
    let paper = ModelConfig::with_muscles(facedyn_core::MuscleSet::Paper);
    let mut face = facedyn_core::Face::new(&paper).unwrap();
    let t = common::markers_on_nodes(
        &mut face,
        &[10, 151, 9, 108, 337, 67, 297, 109, 338, 69, 299, 104, 333, 103, 332],
        30,
    );
    let mut s = Study::new(&paper).unwrap();
    s.set_recording(Format::Trc, t);
    let p = s.prepare(&PrepareOptions::default()).unwrap();
    assert!(
        p.warnings.iter().any(|w| w.contains("none is tracked yet") && w.contains("--track")),
        "{:?} {:?} {:?}",
        p.warnings,
        p.correspondences.iter().map(|c| (c.name.clone(), c.node, c.role, c.distance_mm)).collect::<Vec<_>>(),
        p.registration
    );
    assert!(s.tracked().is_empty());
    let e = s.start_inversion(&InversionOptions::default()).unwrap_err().to_string();
    assert!(e.contains("no tracked marker") && e.contains("click the face"), "{e}");
    // by hand: the first marker on its node, and the inversion runs
    s.set_correspondences(vec![(0, 10)], vec![]).unwrap();
    s.start_inversion(&InversionOptions::default()).unwrap();
    s.step().unwrap();
    assert_eq!(
        s.inversion().unwrap().result.commands.len() + usize::from(s.inversion().unwrap().stopped()),
        1,
        "one frame solved, or a stop that says why"
    );
}
