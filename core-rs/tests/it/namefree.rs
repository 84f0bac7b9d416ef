//! Setting a recording up without its names: JawMoCap with its markers renamed `M01`…`M41`, its axes
//! permuted to Z up and the whole recording turned and moved, gets the same head, jaw, rest frame and
//! nodes as the original, and the same fit; a face recorded with its mouth open in frame 0 gets a rest
//! frame elsewhere and a jaw that stays in range; a recording tilted away from every lab axis still
//! finds its face's up.
use crate::common;
use facedyn_core::inversion::track::InversionOptions;
use facedyn_core::io::{Format, Trajectory};
use facedyn_core::preprocess::{PrepareOptions, Prepared, Role};
use facedyn_core::{ModelConfig, Study};
use glam::{DMat3, DVec3};

const FIT_FRAMES: usize = 240;

/// `t` with names `M01`…, every point mapped by `f`.
fn transformed(t: &Trajectory, f: impl Fn(DVec3) -> DVec3) -> Trajectory {
    let mut u = t.clone();
    u.names = (0..t.markers()).map(|k| format!("M{:02}", k + 1)).collect();
    for p in u.data.chunks_mut(3) {
        let q = f(DVec3::new(p[0], p[1], p[2]));
        p.copy_from_slice(&q.to_array());
    }
    u
}

/// Prepared with `o`, and the RMS median (mm) of the first `FIT_FRAMES` frames inverted.
fn setup_and_fit(t: Trajectory, o: &PrepareOptions) -> (Prepared, f64) {
    let mut s = Study::new(&ModelConfig::default()).unwrap();
    s.set_recording(Format::Trc, t);
    let p = s.prepare(o).unwrap().clone();
    s.truncate(FIT_FRAMES).unwrap();
    s.start_inversion(&InversionOptions::default()).unwrap();
    s.run(&mut |_| true).unwrap();
    let median = s.evaluate().unwrap().table3.unwrap().median;
    (p, median)
}

fn indices(p: &Prepared, names: &[String]) -> Vec<usize> {
    let mut v: Vec<usize> = names.iter().map(|n| p.names.iter().position(|x| x == n).unwrap()).collect();
    v.sort_unstable();
    v
}

#[test]
fn renamed_z_up_and_moved_jawmocap_is_set_up_alike() {
    let (_, t) = common::read_shared("data/animface/JawMoCap.trc");
    // Y up → Z up: (x, y, z) → (x, −z, y); then the subject turned 25° about the vertical and moved (mm)
    let turn = DMat3::from_rotation_z(25f64.to_radians());
    let moved = transformed(&t, |p| turn * DVec3::new(p.x, -p.z, p.y) + DVec3::new(650.0, -1200.0, 900.0));
    let o = PrepareOptions { name_hints: false, ..Default::default() };
    let (a, fit_a) = setup_and_fit(t, &o);
    let (b, fit_b) = setup_and_fit(moved, &o);
    // what was chosen, and that the original's choice is a sensible one
    println!("original: {:?}\nmoved: {:?}\nfit {fit_a:.3} vs {fit_b:.3} mm", a.setup, b.setup);
    assert_eq!(indices(&a, &a.setup.head), indices(&b, &b.setup.head), "the same head set");
    assert!(
        a.setup.head.len() >= 3 && a.setup.head.iter().all(|n| !n.starts_with("Mouth") && !n.starts_with("Chin")),
        "{:?}",
        a.setup.head
    );
    assert_eq!(indices(&a, &a.setup.jaw), indices(&b, &b.setup.jaw), "the same jaw markers");
    assert!(a.setup.jaw.iter().any(|n| n == "Chin"), "{:?}", a.setup.jaw);
    assert!(
        (a.setup.rest_frame as i64 - b.setup.rest_frame as i64).abs() <= 2,
        "rest frames {} vs {}",
        a.setup.rest_frame,
        b.setup.rest_frame
    );
    let got: Vec<(String, u32)> = a.setup.landmarks.clone();
    for (name, node) in
        [("NoseHead", 1), ("Mouth_Up", 0), ("Mouth_Down", 17), ("Chin", 152), ("Mouth_Lend", 291), ("Mouth_Rend", 61)]
    {
        assert!(got.contains(&(name.to_string(), node)), "landmark {name} → {node} in {got:?}");
    }
    assert_eq!(b.setup.axes.unwrap().up_from, "lab-axis");
    let up = DVec3::from_array(b.setup.axes.unwrap().up);
    assert!(up.dot(DVec3::Z) > 0.98, "up {up}");
    // ≥ 90 % of the same nodes and roles
    let same =
        a.correspondences.iter().zip(&b.correspondences).filter(|(x, y)| x.node == y.node && x.role == y.role).count();
    assert!(same * 10 >= 9 * a.correspondences.len(), "{same} of {} the same", a.correspondences.len());
    assert!(a.correspondences.iter().filter(|c| c.role == Role::Tracked).count() >= 6);
    assert!((fit_a - fit_b).abs() <= 0.1 * fit_a, "fit {fit_a:.3} vs {fit_b:.3} mm");
}

#[test]
fn a_recording_tilted_away_from_every_lab_axis_finds_its_up() {
    let (_, t) = common::read_shared("data/animface/JawMoCap.trc");
    // tilted 45° about X and 30° about Z: up is 45° or more from every axis
    let r = DMat3::from_rotation_z(30f64.to_radians()) * DMat3::from_rotation_x(45f64.to_radians());
    let tilted = transformed(&t, |p| r * p);
    let mut s = Study::new(&ModelConfig::default()).unwrap();
    s.set_recording(Format::Trc, tilted);
    let p = s.prepare(&PrepareOptions::default()).unwrap();
    let axes = p.setup.axes.unwrap();
    assert_eq!(axes.up_from, "head");
    let up = DVec3::from_array(axes.up);
    assert!(up.dot(r * DVec3::Y) > 0.98, "up {up} vs {}", r * DVec3::Y);
    assert_eq!(p.setup.landmarks.len(), 6, "{:?}", p.setup.landmarks);
}

#[test]
fn a_mouth_open_in_frame_0_gets_a_rest_frame_elsewhere_and_a_jaw_in_range() {
    let (_, t0) = common::read_shared("data/animface/JawMoCap.trc");
    let (m, up, down) = (
        t0.markers(),
        t0.names.iter().position(|n| n == "Mouth_Up").unwrap(),
        t0.names.iter().position(|n| n == "Mouth_Down").unwrap(),
    );
    let lips = |t: &Trajectory, f: usize| {
        let p = |k: usize| DVec3::from_slice(&t.data[(f * m + k) * 3..(f * m + k) * 3 + 3]);
        p(up).distance(p(down))
    };
    // the take from its widest opening on: frame 0 has the mouth open
    let open = (0..t0.frames()).max_by(|a, b| lips(&t0, *a).total_cmp(&lips(&t0, *b))).unwrap();
    let mut t = t0.clone();
    t.data.drain(..open * m * 3);
    assert!(t.frames() > 600);
    let mut s = Study::new(&ModelConfig::default()).unwrap();
    s.set_recording(Format::Trc, t.clone());
    let p = s.prepare(&PrepareOptions::default()).unwrap();
    let rf = p.setup.rest_frame;
    println!(
        "lips {:.1} mm apart in frame 0, {:.1} mm in the rest frame {rf}; jaw {:?}",
        lips(&t, 0),
        lips(&t, rf),
        p.jaw_deg
    );
    assert!(
        rf > 0 && lips(&t, 0) > lips(&t, rf) + 10.0,
        "frame 0 is open ({:.1} mm), the rest frame {rf} is not ({:.1} mm)",
        lips(&t, 0),
        lips(&t, rf)
    );
    assert!(!p.warnings.iter().any(|w| w.contains("jaw angle") && w.contains("clipped")), "{:?}", p.warnings);
    assert!(
        p.jaw_deg.min > -5.0 && p.jaw_deg.max > 10.0,
        "the jaw opens from the rest frame and stays in range: {:?}",
        p.jaw_deg
    );
    // the model starts at rest: the first frames reach the open jaw at the speed limit (said so), and
    // the inversion runs from frame 0 (it used to stop there: the jaw cannot jump open in one frame)
    assert!(p.warnings.iter().any(|w| w.contains("from rest at the first frame")), "{:?}", p.warnings);
    let dof = p.jaw_dof;
    let step = s.model().jaw.max_speed / 60.0;
    let ang = s.jaw_angles();
    assert!(ang[0].abs() <= step + 1e-12 && ang.windows(2).all(|w| (w[1] - w[0]).abs() <= step + 1e-12));
    // the 3-DOF jaw (three chin markers): its translation within the model's ranges and speed
    let (j, dmax) = (&s.model().jaw, s.model().jaw.max_shift_speed / 60.0);
    assert_eq!(dof, 3);
    assert!(s.jaw().iter().all(|q| (j.protrusion_range[0]..=j.protrusion_range[1]).contains(&q.protrusion)
        && (j.lateral_range[0]..=j.lateral_range[1]).contains(&q.lateral)));
    assert!(s.jaw().windows(2).all(|w| (w[1].protrusion - w[0].protrusion).abs() <= dmax + 1e-12
        && (w[1].lateral - w[0].lateral).abs() <= dmax + 1e-12));
    s.truncate(120).unwrap();
    s.start_inversion(&Default::default()).unwrap();
    assert_eq!(s.run(&mut |_| true).unwrap(), None, "the inversion stopped");
    assert_eq!(s.commands().len(), 120);
}

#[test]
fn the_heads_own_motion_is_kept_to_be_re_applied() {
    // JawMoCap swayed by a known turn about the lab's vertical (12° · sin, through the face) and moved:
    // the pose the preparation keeps turns, frame to frame, by the sway's own angle on top of the
    // talker's head motion, and the motion removed from the targets is the same as the original's
    let (_, t) = common::read_shared("data/animface/JawMoCap.trc");
    let n = 300;
    let mut t = t.clone();
    t.data.truncate(n * t.markers() * 3);
    let m = t.markers();
    let c = (0..m)
        .map(|k| DVec3::new(t.data[3 * k], t.data[3 * k + 1], t.data[3 * k + 2]))
        .filter(|p| p.is_finite())
        .fold((DVec3::ZERO, 0.0), |(s, n), p| (s + p, n + 1.0));
    let centre = c.0 / c.1;
    let theta = |f: usize| 12f64.to_radians() * (std::f64::consts::TAU * f as f64 / 150.0).sin();
    let mut swayed = t.clone();
    for f in 0..n {
        let r = DMat3::from_rotation_y(theta(f));
        let shift = DVec3::new(15.0, 5.0, -8.0) * (std::f64::consts::TAU * f as f64 / 200.0).sin();
        for p in swayed.data[f * m * 3..(f + 1) * m * 3].chunks_mut(3) {
            let q = r * (DVec3::new(p[0], p[1], p[2]) - centre) + centre + shift;
            p.copy_from_slice(&q.to_array());
        }
    }
    let prep = |t: Trajectory, adapt: bool| {
        let mut s = Study::new(&ModelConfig::default()).unwrap();
        s.set_recording(Format::Trc, t);
        let p = s.prepare(&PrepareOptions { name_hints: false, adapt, ..Default::default() }).unwrap().clone();
        (p, s.targets().to_vec())
    };
    // the talker's face (a rigid registration: the head's motion maps exactly), then the default face
    // (registered with a scale per axis: the head's turn in the model's frame is the best rigid fit to
    // a turn seen through that scale)
    for (adapt, tolerance_deg) in [(true, 0.05), (false, 0.5)] {
        let ((a, ta), (b, tb)) = (prep(t.clone(), adapt), prep(swayed.clone(), adapt));
        assert_eq!((a.head_pose.len(), b.head_pose.len()), (n, n));
        let quat = |p: &[f64; 7]| glam::DQuat::from_xyzw(p[0], p[1], p[2], p[3]);
        let angle = |q: glam::DQuat| 2.0 * q.w.abs().min(1.0).acos();
        // the talker's own head moves a little; every pose is a unit quaternion and a finite translation
        let own = a.head_pose.iter().map(|p| angle(quat(p))).fold(0.0, f64::max).to_degrees();
        assert!(
            own < 5.0
                && a.head_pose
                    .iter()
                    .chain(&b.head_pose)
                    .all(|p| p.iter().all(|v| v.is_finite()) && (quat(p).length() - 1.0).abs() < 1e-9),
            "own head turn {own}°"
        );
        // the sway between frames f and 0, from the two preparations' poses
        let e = |f: usize| quat(&b.head_pose[f]) * quat(&a.head_pose[f]).inverse();
        let mut worst: f64 = 0.0;
        for f in (0..n).step_by(7) {
            let got = angle(e(f) * e(0).inverse());
            worst = worst.max((got - (theta(f) - theta(0)).abs()).abs());
        }
        println!(
            "adapt {adapt}: the kept head turn within {:.3}° of the sway (registration scale {:?})",
            worst.to_degrees(),
            a.registration.scale
        );
        assert!(
            worst.to_degrees() < tolerance_deg,
            "adapt {adapt}: the kept head turn is off the sway by {:.3}°",
            worst.to_degrees()
        );
        // the face's own motion is the same in both
        let d = ta
            .iter()
            .zip(&tb)
            .flat_map(|(p, q)| p.iter().zip(q))
            .filter(|(p, q)| p.is_finite() && q.is_finite())
            .map(|(p, q)| p.distance(*q))
            .fold(0.0, f64::max);
        assert!(d * 1e3 < 1.0, "targets {:.3} mm apart", d * 1e3);
    }
}
