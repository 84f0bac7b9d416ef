//! Issue #4: head-motion correction, gaps, resampling and low-pass, registration to the model, jaw angle.
use crate::common::{self, shared};
use facedyn_core::io::{trc, Trajectory, Units};
use facedyn_core::preprocess::{self as prepare, prepare, PrepareOptions, Registration, Role};
use facedyn_core::{Face, JawPose};
use glam::{DMat3, DVec3};

fn synthetic(face: &mut Face, nodes: &[u32], frames: usize) -> Trajectory {
    common::markers_on_nodes(face, nodes, frames)
}

const MARKERS: [u32; 12] = [10, 151, 9, 1, 0, 17, 61, 291, 199, 152, 205, 425];

#[test]
fn head_motion_correction_recovers_a_known_rigid_motion() {
    let mut face = Face::default_face().unwrap();
    let clean = synthetic(&mut face, &MARKERS, 60);
    let mut moved = clean.clone();
    let m = clean.markers();
    // Head markers: forehead 10, 151, 9 and nose tip 1 — rigid in the model (far from every muscle).
    for f in 0..clean.frames() {
        let t = f as f64 / 60.0;
        let r = DMat3::from_euler(glam::EulerRot::XYZ, 0.2 * (3.0 * t).sin(), 0.15 * t, -0.1 * (2.0 * t).cos());
        let d = DVec3::new(12.0 * t, -5.0 * (4.0 * t).sin(), 30.0 * t * t);
        for k in 0..m {
            let i = (f * m + k) * 3;
            let p = r * DVec3::new(clean.data[i], clean.data[i + 1], clean.data[i + 2]) + d;
            moved.data[i..i + 3].copy_from_slice(&p.to_array());
        }
    }
    // The reference frame is frame 0 of the moved recording; align clean to the same frame first.
    let (res, lost) = prepare::remove_head_motion(&mut moved, &[0, 1, 2, 3], 0).unwrap();
    assert_eq!(lost, 0);
    let mut reference = clean.clone();
    prepare::remove_head_motion(&mut reference, &[0, 1, 2, 3], 0).unwrap();
    // Frame 0 of `moved` is `clean` under a known motion: bring reference into that frame.
    let r0 = DMat3::from_euler(glam::EulerRot::XYZ, 0.0, 0.0, -0.1);
    let mut worst: f64 = 0.0;
    for f in 0..clean.frames() {
        for k in 0..m {
            let i = (f * m + k) * 3;
            let want = r0 * DVec3::new(reference.data[i], reference.data[i + 1], reference.data[i + 2]);
            let got = DVec3::new(moved.data[i], moved.data[i + 1], moved.data[i + 2]);
            worst = worst.max(want.distance(got));
        }
    }
    // The head markers are not perfectly rigid in the simulation (skin slides a little): compare to
    // the same correction on the clean data, which removes the same non-rigid part.
    assert!(worst < 0.01, "recovered to {worst} mm (< 0.01 mm required)");
    assert!(res.iter().all(|r| r.is_finite()));
}

#[test]
fn head_fit_residual_is_reported_per_frame_on_animface() {
    let t = trc::read(&std::fs::read_to_string(shared().join("data/animface/JawMoCap.trc")).unwrap()).unwrap();
    let face = Face::default_face().unwrap();
    let o = PrepareOptions {
        head: Some(vec!["ForeHead_M".into(), "ForeHead_L".into(), "ForeHead_R".into(), "NoseTop".into()]),
        ..Default::default()
    };
    let p = prepare(&t, &face.model, &o).unwrap();
    assert_eq!(p.head_residual_mm.len(), 1590);
    assert_eq!(p.head_residual_mm[0], 0.0);
    // Real markers on real skin: not rigid, but well under a millimetre.
    assert!(p.head_residual.median > 0.01 && p.head_residual.max < 2.0, "{:?}", p.head_residual);
    // Default roles: the mouth, chin and (the whole face's muscles moving them) brow markers are tracked,
    // the forehead is the head reference; on the paper's muscles the brows are not tracked.
    let role =
        |p: &facedyn_core::preprocess::Prepared, n: &str| p.correspondences.iter().find(|c| c.name == n).unwrap().role;
    for n in ["Mouth_Up", "Mouth_Down", "Mouth_Lend", "Mouth_Rend", "Chin", "Leyebrow_M", "Reyebrow_Inside"] {
        assert_eq!(role(&p, n), Role::Tracked, "{n}");
    }
    assert_eq!(role(&p, "ForeHead_M"), Role::Head);
    let paper = Face::new(&facedyn_core::ModelConfig::with_muscles(facedyn_core::MuscleSet::Paper)).unwrap();
    let pp = prepare(&t, &paper.model, &o).unwrap();
    assert_eq!(role(&pp, "Leyebrow_M"), Role::Unused);
    assert_eq!(role(&pp, "Mouth_Up"), Role::Tracked);
    assert!(p.registration.rms_mm < 10.0, "{:?}", p.registration);
}

#[test]
fn gaps_are_reported_and_short_ones_filled() {
    let mut face = Face::default_face().unwrap();
    let mut t = synthetic(&mut face, &MARKERS, 40);
    let m = t.markers();
    let orig = t.clone();
    for f in 10..13 {
        t.data[(f * m + 4) * 3..(f * m + 4) * 3 + 3].fill(f64::NAN);
    }
    for f in 20..35 {
        t.data[(f * m + 6) * 3] = f64::NAN;
    }
    let mut gaps = prepare::find_gaps(&t);
    assert_eq!(gaps.len(), 2);
    assert_eq!((gaps[0].marker.as_str(), gaps[0].first, gaps[0].length), ("N0", 10, 3));
    assert_eq!((gaps[1].marker.as_str(), gaps[1].first, gaps[1].length), ("N61", 20, 15));
    let filled = prepare::fill_gaps(&mut t, &mut gaps, 5);
    assert_eq!(filled, 1);
    assert!(gaps[0].filled && !gaps[1].filled);
    for f in 10..13 {
        let i = (f * m + 4) * 3;
        let d = DVec3::from_slice(&t.data[i..]).distance(DVec3::from_slice(&orig.data[i..]));
        assert!(d < 0.5, "filled sample {f} off by {d} mm");
    }
    assert!(t.data[(25 * m + 6) * 3].is_nan());
}

#[test]
fn resampling_and_zero_phase_lowpass() {
    // 100 Hz: a 2 Hz sine plus a 30 Hz one, 3 s.
    let n = 300;
    let sig = |t: f64, hi: bool| {
        10.0 * (2.0 * std::f64::consts::PI * 2.0 * t).sin()
            + if hi { 3.0 * (2.0 * std::f64::consts::PI * 30.0 * t).sin() } else { 0.0 }
    };
    let data: Vec<f64> = (0..n).flat_map(|f| [sig(f as f64 / 100.0, true), 0.0, 0.0]).collect();
    let mut t = Trajectory {
        names: vec!["A".into()],
        rate_hz: 100.0,
        units: Units::Mm,
        data,
        warnings: vec![],
        not_markers: vec![],
    };
    prepare::lowpass(&mut t, 8.0).unwrap();
    let mut worst: f64 = 0.0;
    for f in 30..n - 30 {
        worst = worst.max((t.data[3 * f] - sig(f as f64 / 100.0, false)).abs());
    }
    // 30 Hz at 8 Hz cutoff (4th-order magnitude): ×0.005; the 2 Hz passes with ×0.9996 and no lag.
    assert!(worst < 0.05, "low-passed signal off the 2 Hz sine by {worst} mm");
    assert!(prepare::lowpass(&mut t, 60.0).is_err());
    let r = prepare::resample(&t, 60.0, 1.0);
    assert_eq!(r.frames(), 180);
    for j in 20..160 {
        let e = (r.data[3 * j] - sig(j as f64 / 60.0, false)).abs();
        assert!(e < 0.06, "resampled frame {j} off by {e} mm");
    }
    // Twice as slow: twice the frames.
    assert_eq!(prepare::resample(&t, 60.0, 2.0).frames(), 359);
}

#[test]
fn registration_recovers_scale_and_correspondences() {
    let mut face = Face::default_face().unwrap();
    let nodes: [u32; 14] = [0, 17, 61, 291, 199, 152, 205, 425, 37, 267, 84, 314, 57, 287];
    let mut t = synthetic(&mut face, &nodes, 10);
    // A bigger talker: per-axis scale 1/(0.8, 0.85, 0.9), a small rotation, an offset (mm).
    let r = DMat3::from_rotation_y(0.05);
    for p in t.data.chunks_mut(3) {
        let q = r.transpose() * DVec3::new(p[0] / 0.8, p[1] / 0.85, p[2] / 0.9) + DVec3::new(40.0, -900.0, 15.0);
        p.copy_from_slice(&q.to_array());
    }
    // the recording starts at rest (the drive never comes back to it: the data's most neutral frame is not it)
    let p = prepare(&t, &face.model, &PrepareOptions { reference_frame: Some(0), ..Default::default() }).unwrap();
    let s = p.registration.scale;
    for (a, want) in [0.8, 0.85, 0.9].iter().enumerate() {
        assert!((s[a] / want - 1.0).abs() < 0.03, "scale {s:?}");
    }
    let right = p.correspondences.iter().filter(|c| c.node == nodes[c.marker]).count();
    assert!(
        right >= 12,
        "{right} of 14 nearest nodes are the true ones: {:?}",
        p.correspondences.iter().map(|c| (c.node, c.distance_mm)).collect::<Vec<_>>()
    );
    assert!(p.registration.rms_mm < 1.5, "{:?}", p.registration);
    // The paper's two-marker scaling, exact when the markers lie on their nodes.
    let o = PrepareOptions {
        reference_frame: Some(0),
        registration: Registration::TwoMarker { a: "N61".into(), node_a: 61, b: "N152".into(), node_b: 152 },
        ..Default::default()
    };
    let p2 = prepare(&t, &face.model, &o).unwrap();
    assert!((p2.registration.scale[1] / 0.85 - 1.0).abs() < 0.06, "{:?}", p2.registration.scale);
    // Targets of tracked markers start at their nodes' rest positions.
    let f0 = p.frame(0);
    for c in p.correspondences.iter().filter(|c| c.role == Role::Tracked) {
        let d = f0[c.marker].distance(face.model.rest[c.node as usize]);
        assert!(d < 0.002, "{} starts {d} m from its node", c.name);
    }
}

#[test]
fn jaw_angle_from_chin_markers() {
    let face = Face::default_face().unwrap();
    let model = &face.model;
    let nodes: [u32; 5] = [152, 199, 0, 61, 291];
    let n = 30;
    let mut data = Vec::new();
    let truth: Vec<f64> = (0..n).map(|f| (8.0f64 * (f as f64 / (n - 1) as f64)).to_radians()).collect();
    for th in &truth {
        for (k, &v) in nodes.iter().enumerate() {
            let p = model.rest[v as usize];
            let q = if k < 2 { model.jaw.rotate(p, *th) } else { p };
            data.extend((q * 1000.0).to_array());
        }
    }
    let t = common::node_recording(&nodes, data);
    let o = PrepareOptions {
        reference_frame: Some(0),
        jaw: Some(vec!["N152".into(), "N199".into()]),
        correspondences: nodes.iter().map(|v| (format!("N{v}"), *v)).collect(),
        ..Default::default()
    };
    let p = prepare(&t, model, &o).unwrap();
    for (f, th) in truth.iter().enumerate() {
        assert!(
            (p.jaw[f].angle - th).abs() < 0.2f64.to_radians(),
            "frame {f}: {} vs {}",
            p.jaw[f].angle.to_degrees(),
            th.to_degrees()
        );
    }
    // two markers: rotation only, said so
    assert!(
        p.jaw_dof == 1
            && p.jaw.iter().all(|q| q.shift() == [0.0; 2])
            && p.steps.iter().any(|s| s.contains("rotation only")),
        "{:?}",
        p.steps
    );
}

#[test]
fn a_three_dof_jaw_is_recovered_from_three_jaw_markers() {
    // the mandible turned, protruded and shifted sideways by known amounts (as a rigid body): three
    // jaw markers (chin and the two sides of the jaw) give the pose back within 0.3° and 0.2 mm
    let face = Face::default_face().unwrap();
    let model = &face.model;
    let nodes: [u32; 7] = [152, 172, 397, 0, 61, 291, 4];
    let n = 40;
    let truth: Vec<JawPose> = (0..n)
        .map(|f| {
            let a = f as f64 / (n - 1) as f64;
            JawPose { angle: (12.0 * a).to_radians(), protrusion: 0.004 * (3.0 * a).sin(), lateral: -0.002 * a }
        })
        .collect();
    let mut data = Vec::new();
    for q in &truth {
        for (k, &v) in nodes.iter().enumerate() {
            let p = model.rest[v as usize];
            let x = if k < 3 { model.jaw.place(p, 1.0, q.angle, q.shift()) } else { p };
            data.extend((x * 1000.0).to_array());
        }
    }
    let t = common::node_recording(&nodes, data);
    let o = PrepareOptions {
        reference_frame: Some(0),
        head: Some(vec![]),
        jaw: Some(vec!["N152".into(), "N172".into(), "N397".into()]),
        correspondences: nodes.iter().map(|v| (format!("N{v}"), *v)).collect(),
        ..Default::default()
    };
    let p = prepare(&t, model, &o).unwrap();
    assert_eq!(p.jaw_dof, 3, "{:?}", p.steps);
    for (f, q) in truth.iter().enumerate() {
        let g = p.jaw[f];
        assert!(
            (g.angle - q.angle).abs() < 0.3f64.to_radians(),
            "frame {f}: angle {} vs {}",
            g.angle.to_degrees(),
            q.angle.to_degrees()
        );
        assert!(
            (g.protrusion - q.protrusion).abs() < 2e-4 && (g.lateral - q.lateral).abs() < 2e-4,
            "frame {f}: {g:?} vs {q:?}"
        );
    }
    assert!(p.jaw_residual_mm.max < 0.05, "{:?}", p.jaw_residual_mm);
    // jaw_dof 1: the paper's hinge, no translation
    let p1 = prepare(&t, model, &PrepareOptions { jaw_dof: 1, ..o.clone() }).unwrap();
    assert!(p1.jaw_dof == 1 && p1.jaw.iter().all(|q| q.shift() == [0.0; 2]));
    assert!(prepare(&t, model, &PrepareOptions { jaw_dof: 2, ..o }).unwrap_err().to_string().contains("jaw_dof"));
}

#[test]
fn impossible_settings_are_refused_with_the_field_named() {
    let face = Face::default_face().unwrap();
    let mut f = Face::default_face().unwrap();
    let t = synthetic(&mut f, &MARKERS, 5);
    let cases: Vec<(PrepareOptions, &str)> = vec![
        (PrepareOptions { head: Some(vec!["N10".into(), "N151".into()]), ..Default::default() }, "at least 3"),
        (PrepareOptions { head: Some(vec!["Nope".into()]), ..Default::default() }, "no marker named `Nope`"),
        (PrepareOptions { amplitude: -1.0, ..Default::default() }, "amplitude"),
        (PrepareOptions { time_scale: 0.0, ..Default::default() }, "time_scale"),
        (PrepareOptions { rate_hz: Some(f64::NAN), ..Default::default() }, "rate_hz"),
        (PrepareOptions { frame_range: Some([3, 99]), ..Default::default() }, "frame_range"),
        (PrepareOptions { lowpass_hz: Some(45.0), ..Default::default() }, "lowpass_hz"),
        (PrepareOptions { reference_frame: Some(7), ..Default::default() }, "reference_frame"),
        (PrepareOptions { correspondences: vec![("N0".into(), 5000)], ..Default::default() }, "epidermal"),
        (
            PrepareOptions { anatomical: vec!["N0".into(), "N0".into(), "N17".into()], ..Default::default() },
            "collinear",
        ),
    ];
    for (o, needle) in cases {
        let e = prepare(&t, &face.model, &o).unwrap_err().to_string();
        assert!(e.contains(needle), "`{e}` lacks `{needle}`");
    }
}

/// The moving region of a model that does not survive every control at full command at once (the
/// whole face's forces with the integrator of model 0.3.0 — `implicit_factor` 0.5, the sphincters'
/// damping explicit — blow up within 0.4 s): the union of each control alone, so the brows, the lips
/// and the cheeks stay tracked — not the mandible alone.
#[test]
fn the_moving_region_of_a_model_that_blows_up_under_every_control_at_once() {
    let mut cfg = facedyn_core::ModelConfig::default();
    cfg.integrator.implicit_factor = 0.5;
    cfg.integrator.implicit_sphincter_damping = false;
    let model = facedyn_core::physics::model::Model::new(&cfg).unwrap();
    let (mut ws, mut s) = (model.workspace(), model.rest_state());
    let full = vec![1.0; model.nc()];
    assert!(
        (0..24).any(|_| model.step_frame(&mut ws, &mut s, &full, 0.0).is_err()),
        "the premise: every control at once blows this model up"
    );
    let region = prepare::mobile_region(&model);
    let default = prepare::mobile_region(
        &facedyn_core::physics::model::Model::new(&facedyn_core::ModelConfig::default()).unwrap(),
    );
    for (v, what) in [(105usize, "brow"), (0, "upper lip"), (61, "corner"), (205, "cheek"), (159, "upper lid")] {
        assert!(region[v] && default[v], "{what} (node {v}): {} here, {} on the default face", region[v], default[v]);
    }
    let (n, nd) = (region.iter().filter(|r| **r).count(), default.iter().filter(|r| **r).count());
    assert!(n as f64 >= 0.8 * nd as f64, "{n} moving nodes against the default face's {nd}");
}
