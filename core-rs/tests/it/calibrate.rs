//! Calibration on a synthetic talker: the default face driven by known commands, its markers displaced
//! by a known field linear in those commands (what this face's muscles cannot do); calibrated on the
//! training part, the test part fits better, and the held-out markers take no part in the fit.
use crate::common;
use facedyn_core::calibrate::profile::TissueScales;
use facedyn_core::calibrate::Profile;
use facedyn_core::inversion::track::InversionOptions;
use facedyn_core::io::Trajectory;
use facedyn_core::study::{calibrate, calibrate_leave_one_out, CalibrateOptions, TISSUE_PATH};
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
    let share = ev.corrective.clone().unwrap();
    // the profile's physics alone (its tissue and gains, no corrective) gives the same commands
    let physics = Profile { corrective: None, ..cal.profile.clone() };
    s.set_profile(Some(physics)).unwrap();
    let physics_only = test_rms(&mut s);
    s.set_profile(Some(cal.profile.clone())).unwrap();
    assert_eq!(
        share.without_test_rms_mm.map(|x| (x * 1e9).round()),
        Some((physics_only * 1e9).round()),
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

/// A talker made by the model with a softer tissue under the skin (the tissue stage's second step),
/// driven by known commands, markers on every 23rd node; and one made by the default face.
fn tissue_talker(tissue: Option<TissueScales>) -> (Study, Vec<u32>) {
    let base = ModelConfig::default();
    let cfg = Profile { tissue, ..Profile::neutral(&base.controls) }.apply(&base).unwrap();
    let mut face = Face::new(&cfg).unwrap();
    let nodes: Vec<u32> = (0..face.model.ns as u32).step_by(23).collect();
    let nc = face.model.nc();
    let mut data = Vec::new();
    for f in 0..420 {
        let t = f as f64 / 60.0;
        let u: Vec<f64> = (0..nc).map(|c| 0.3 - 0.25 * (t * (0.9 + 0.11 * c as f64) + 0.5 * c as f64).cos()).collect();
        face.step_frame(&u, 0.0).unwrap();
        data.extend(nodes.iter().flat_map(|&v| (face.state.x[v as usize] * 1000.0).to_array()));
    }
    (common::split_node_study(common::node_recording(&nodes, data), &nodes, &[]), nodes)
}

#[test]
fn the_tissue_stage_finds_a_softer_talker_and_leaves_the_default_face_as_it_is() {
    let only_tissue = CalibrateOptions { gain_rounds: 0, corrective: false, tissue: true };
    let (a, b) = TISSUE_PATH[1];
    let soft = TissueScales { muscle_layer: a, volume: b };
    let (mut s, _) = tissue_talker(Some(soft));
    let before = test_rms(&mut s);
    let cal =
        calibrate(std::slice::from_mut(&mut s), &InversionOptions::default(), &only_tissue, &mut |_, _| true).unwrap();
    let after = test_rms(&mut s);
    println!("soft talker: test RMS {before:.4} mm on the default face, {after:.4} calibrated; {:?}", cal.rounds);
    assert_eq!(cal.profile.tissue, Some(soft), "the talker's tissue: {:?}", cal.rounds);
    assert!(after < 0.5 * before, "test RMS {after:.4} mm calibrated against {before:.4} mm");
    let (mut d, _) = tissue_talker(None);
    let cal =
        calibrate(std::slice::from_mut(&mut d), &InversionOptions::default(), &only_tissue, &mut |_, _| true).unwrap();
    println!("default talker: {:?}", cal.rounds);
    assert_eq!(cal.profile.tissue, None, "the default face's own motion needs no other tissue: {:?}", cal.rounds);
}

#[test]
fn several_takes_calibrate_to_the_same_bits_one_after_the_other_and_at_once() {
    // two takes (the talker with other markers held out): outside a pool their training parts are
    // inverted one after the other, on rayon's pool at once (the CLI's `calibrate` of several takes)
    let (t, nodes) = talker();
    let held = |ks: [usize; 3]| ks.iter().map(|&k| format!("N{}", nodes[k])).collect::<Vec<_>>();
    let takes = || {
        vec![
            common::split_node_study(t.clone(), &nodes, &held([3, 7, 11])),
            common::split_node_study(t.clone(), &nodes, &held([2, 5, 9])),
        ]
    };
    let (o, opt) = (CalibrateOptions { gain_rounds: 0, corrective: true, tissue: false }, InversionOptions::default());
    let mut a = takes();
    let one = calibrate(&mut a, &opt, &o, &mut |_, _| true).unwrap();
    let mut b = takes();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let both = pool.install(|| calibrate(&mut b, &opt, &o, &mut |_, _| true)).unwrap();
    assert!(one.profile.corrective.is_some());
    assert_eq!(one.profile, both.profile);
    assert_eq!(format!("{:?}", one.rounds), format!("{:?}", both.rounds));
}

#[test]
fn each_takes_profile_from_the_others_is_the_one_their_own_calibration_gives() {
    // three takes (the talker, other markers held out in each), left out one at a time: each profile is
    // the bits of a calibration of the other two alone, and each take's inversion on the default face
    // runs once for the two calibrations it is in
    let (t, nodes) = talker();
    let held = |ks: [usize; 3]| ks.iter().map(|&k| format!("N{}", nodes[k])).collect::<Vec<_>>();
    let takes = || {
        Vec::from([[3, 7, 11], [2, 5, 9], [1, 4, 8]].map(|ks| common::split_node_study(t.clone(), &nodes, &held(ks))))
    };
    let (o, opt) = (CalibrateOptions { gain_rounds: 0, corrective: true, tissue: false }, InversionOptions::default());
    let mut all = takes();
    let loo = calibrate_leave_one_out(&mut all, &opt, &o, &mut |_, _| true).unwrap();
    assert_eq!(loo.calibrations.len(), 3);
    for k in 0..3 {
        let mut others: Vec<Study> = takes().into_iter().enumerate().filter(|&(i, _)| i != k).map(|(_, s)| s).collect();
        let own = calibrate(&mut others, &opt, &o, &mut |_, _| true).unwrap();
        assert!(own.profile.corrective.is_some());
        assert_eq!(loo.calibrations[k].profile, own.profile, "take {k} left out");
        assert_eq!(format!("{:?}", loo.calibrations[k].rounds), format!("{:?}", own.rounds), "take {k} left out");
    }
    assert_eq!((loo.inversions_run, loo.inversions_reused), (3, 3), "each take's default-face inversion once");
    assert!(all.iter().all(|s| s.profile().is_none()), "the studies keep the profiles they had");
    let err = calibrate_leave_one_out(&mut all[..1], &opt, &o, &mut |_, _| true).unwrap_err().to_string();
    assert!(err.contains("two takes"), "{err}");
}

#[test]
fn one_take_calibrates_to_the_same_bits_with_its_tissue_trials_at_once() {
    // on rayon's pool with a thread to spare, the default face's inversions and the tissue's trials
    // run at once on forks of the take (`prefetch`; the default talker: the second trial is made and
    // not needed); outside it one after the other
    let only_tissue = CalibrateOptions { gain_rounds: 0, corrective: false, tissue: true };
    let opt = InversionOptions::default();
    let (mut s, _) = tissue_talker(None);
    let alone = calibrate(std::slice::from_mut(&mut s), &opt, &only_tissue, &mut |_, _| true).unwrap();
    let (mut t, _) = tissue_talker(None);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let at_once =
        pool.install(|| calibrate(std::slice::from_mut(&mut t), &opt, &only_tissue, &mut |_, _| true)).unwrap();
    assert_eq!(alone.profile.tissue, None, "{:?}", alone.rounds);
    assert_eq!(alone.profile, at_once.profile);
    assert_eq!(format!("{:?}", alone.rounds), format!("{:?}", at_once.rounds));
    assert_eq!(s.profile(), t.profile(), "each take left with the profile fitted");
}
