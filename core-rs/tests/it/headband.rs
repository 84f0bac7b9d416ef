//! A head on a rigid body: JawMoCap with six markers added on a headband (rigid with the forehead,
//! 0.1 mm of noise each, as a camera system gives) and heavy head motion (a 15° nod, a 20° turn and a
//! 30-mm sway), names saying nothing. The band is the head: all six of its markers are head markers
//! (none tracked as skin), the face's axes and landmarks are found on the face, not on the band, and
//! as many markers are tracked as on the original. The same six markers standing still in the room
//! while the head moves are not taken for it. A layout with no marker above the nose, under the same
//! head motion, takes its head markers from the nose and the cheeks and says so.
use crate::common;
use facedyn_core::inversion::track::InversionOptions;
use facedyn_core::io::{Format, Trajectory};
use facedyn_core::preprocess::{kabsch, PrepareOptions, Prepared, Role};
use facedyn_core::{ModelConfig, Study};
use glam::{DMat3, DVec3};

const BAND: usize = 6;

/// Uniform in [−1, 1), from a 64-bit linear congruential generator (the test's own: no dependency).
fn noise(state: &mut u64) -> f64 {
    *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (*state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

/// `t` (in metres) with the band added and the whole head moved, names `M01`…; `head` are the markers
/// the band is fixed to (by their rigid fit to frame 0) when it `rides` the head, else it stands still.
fn with_headband(t: &Trajectory, head: &[usize], rides: bool) -> Trajectory {
    let (m, frames) = (t.markers(), t.frames());
    let at = |f: usize, k: usize| DVec3::from_slice(&t.data[(f * m + k) * 3..]);
    let reference: Vec<DVec3> = head.iter().map(|&k| at(0, k)).collect();
    let c0 = reference.iter().copied().sum::<DVec3>() / head.len() as f64;
    // a ring 19 cm across, 6 cm above the forehead's centre and reaching 15 cm behind it (Y up, Z forward)
    let band0: Vec<DVec3> = (0..BAND)
        .map(|i| {
            let a = 0.3 + i as f64 * std::f64::consts::TAU / BAND as f64;
            c0 + DVec3::new(0.095 * a.cos(), 0.06 + 0.008 * (3.0 * a).sin(), -0.07 + 0.085 * a.sin())
        })
        .collect();
    let pivot = c0 + DVec3::new(0.0, -0.12, -0.06);
    let mut rng = 7u64;
    let mut data = Vec::with_capacity(frames * (m + BAND) * 3);
    for f in 0..frames {
        let now: Vec<DVec3> = head.iter().map(|&k| at(f, k)).collect();
        let (r, tr) = kabsch(&reference, &now, &vec![1.0; head.len()]).unwrap();
        let s = f as f64 / t.rate_hz;
        let nod = DMat3::from_rotation_x(15f64.to_radians() * (std::f64::consts::TAU * 0.31 * s).sin());
        let turn = DMat3::from_rotation_y(20f64.to_radians() * (std::f64::consts::TAU * 0.17 * s + 1.0).sin());
        let sway = DVec3::new(
            0.03 * (std::f64::consts::TAU * 0.11 * s).sin(),
            0.0,
            0.02 * (std::f64::consts::TAU * 0.23 * s).sin(),
        );
        let moved = |p: DVec3| turn * nod * (p - pivot) + pivot + sway;
        for k in 0..m {
            data.extend_from_slice(&moved(at(f, k)).to_array());
        }
        for b in &band0 {
            let jitter = DVec3::new(noise(&mut rng), noise(&mut rng), noise(&mut rng)) * 1.7e-4; // σ ≈ 0.1 mm
            let p = if rides { moved(r * *b + tr) } else { *b };
            data.extend_from_slice(&(p + jitter).to_array());
        }
    }
    Trajectory { names: (0..m + BAND).map(|k| format!("M{:02}", k + 1)).collect(), data, ..t.clone() }
}

fn prepared(t: Trajectory) -> Prepared {
    let mut s = Study::new(&ModelConfig::default()).unwrap();
    s.set_recording(Format::Trc, t);
    s.prepare(&PrepareOptions { name_hints: false, ..Default::default() }).unwrap().clone()
}

fn index(p: &Prepared, name: &str) -> usize {
    p.names.iter().position(|x| x == name).unwrap()
}

/// JawMoCap in metres and its forehead markers (the band's mount).
fn jawmocap() -> (Trajectory, Vec<usize>) {
    let (_, mut t) = common::read_shared("data/animface/JawMoCap.trc");
    let to_m = t.units.to_metres();
    t.data.iter_mut().for_each(|v| *v *= to_m);
    t.units = facedyn_core::io::Units::M;
    let forehead: Vec<usize> = ["ForeHead_M", "ForeHead_L", "ForeHead_R", "NoseTop"]
        .iter()
        .map(|n| t.names.iter().position(|x| x == n).unwrap())
        .collect();
    (t, forehead)
}

#[test]
fn markers_on_a_headband_are_the_head_and_the_face_is_found_without_them() {
    let (t, forehead) = jawmocap();
    let m = t.markers();
    let banded = with_headband(&t, &forehead, true);
    let (a, b) = (prepared(t), prepared(banded));
    println!("original: {:?}\nbanded: {:?}", a.setup, b.setup);
    let band: Vec<String> = (m..m + BAND).map(|k| format!("M{:02}", k + 1)).collect();
    assert_eq!(b.setup.head_rule, Some("rigid body"));
    assert!(band.iter().all(|n| b.setup.head.contains(n)), "the band's six markers in {:?}", b.setup.head);
    assert!(b.setup.head.len() <= BAND + 1, "at most one forehead marker beside the band: {:?}", b.setup.head);
    for c in &b.correspondences {
        if band.contains(&c.name) {
            assert!(c.role != Role::Tracked && c.role != Role::HeldOut, "{c:?}");
        }
    }
    // the face's axes: the band's moving head turned the recording, so compare in the face's own terms —
    // the same landmarks on the same markers, and about as many markers tracked
    let marks = |p: &Prepared| {
        let mut v: Vec<(usize, u32)> = p.setup.landmarks.iter().map(|(n, node)| (index(p, n), *node)).collect();
        v.sort_unstable();
        v
    };
    assert_eq!(marks(&a), marks(&b), "landmarks");
    let tracked = |p: &Prepared| p.correspondences.iter().filter(|c| c.role == Role::Tracked).count();
    assert!(tracked(&b) * 10 >= tracked(&a) * 9, "tracked {} against {} on the original", tracked(&b), tracked(&a));
    // the head's motion is removed: what is left on the band is its noise
    let res = b.head_residual.median;
    assert!(res < 0.3, "the head fit's residual {res:.3} mm");
}

#[test]
fn a_rigid_body_standing_still_while_the_head_moves_is_not_the_head() {
    let (t, forehead) = jawmocap();
    let m = t.markers();
    let p = prepared(with_headband(&t, &forehead, false));
    println!("{:?}", p.setup);
    let band: Vec<String> = (m..m + BAND).map(|k| format!("M{:02}", k + 1)).collect();
    assert_eq!(p.setup.head_rule, Some("least residual motion"));
    assert!(p.setup.head.len() >= 3 && p.setup.head.iter().all(|n| !band.contains(n)), "{:?}", p.setup.head);
}

/// Markers `keep` of `t` only.
fn only(t: &Trajectory, keep: &[usize]) -> Trajectory {
    let m = t.markers();
    let data =
        t.data.chunks(3 * m).flat_map(|f| keep.iter().flat_map(move |&k| f[3 * k..3 * k + 3].to_vec())).collect();
    Trajectory { names: keep.iter().map(|&k| t.names[k].clone()).collect(), data, ..t.clone() }
}

#[test]
fn a_layout_without_upper_face_markers_takes_its_head_from_the_nose_and_cheeks_and_says_so() {
    let (t, forehead) = jawmocap();
    // the nose (10–13), the cheeks (22–27), the mouth and the chin (28–40): nothing above the nose
    let keep: Vec<usize> = (10..14).chain(22..41).collect();
    let moved = only(&with_headband(&t, &forehead, true), &keep);
    let mut s = Study::new(&ModelConfig::default()).unwrap();
    s.set_recording(Format::Trc, moved);
    let p = s.prepare(&PrepareOptions { name_hints: false, ..Default::default() }).unwrap().clone();
    println!("{:?}\n{:?}", p.setup, p.warnings);
    assert!(p.setup.head.len() >= 3, "a head set: {:?}", p.setup.head);
    assert!(p.warnings.iter().any(|w| w.contains("taken from lower down")), "{:?}", p.warnings);
    s.truncate(600).unwrap();
    s.start_inversion(&InversionOptions::default()).unwrap();
    s.run(&mut |_| true).unwrap();
    let rep = s.report(None, None).unwrap();
    assert!(rep.stopped.is_none() && rep.frames == 600, "{:?}", rep.stopped);
    let median = s.evaluate().unwrap().table3.unwrap().median;
    assert!(median < 3.0, "RMS median {median:.2} mm under a 15° nod and a 20° turn");
}
