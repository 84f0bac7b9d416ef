//! The forward model at rest, under each control and with the jaw: what issue #2 asks the face to do.
use facedyn_core::physics::probe::hold_control;
use facedyn_core::{Face, ModelConfig, MuscleSet};
use glam::DVec3;

fn face() -> Face {
    Face::new(&ModelConfig::default()).unwrap()
}

/// Displacement (mm) of landmark `id` after holding control `c` at full activation for 0.5 s.
fn probe(face: &mut Face, c: usize) -> Vec<DVec3> {
    hold_control(face, c, 1.0, 30).unwrap().into_iter().map(|d| d * 1000.0).collect()
}

#[test]
fn rest_does_not_drift() {
    let mut f = face();
    for _ in 0..120 {
        f.step_frame(&vec![0.0; f.model.nc()], 0.0).unwrap();
    }
    let drift = f.state.x.iter().zip(&f.model.rest).map(|(a, b)| (*a - *b).length()).fold(0.0, f64::max);
    assert!(drift * 1000.0 < 0.01, "max drift over 2 s: {} mm", drift * 1000.0);
}

#[test]
fn each_control_moves_its_region_the_anatomical_way() {
    let mut f = face();
    let (cr, cl, ul, ulr, ll, llr, chin) = (61usize, 291usize, 0usize, 40usize, 17usize, 181usize, 152usize);
    let mag = |d: DVec3| d.length();
    let in_range = |name: &str, d: f64| assert!((3.0..=20.0).contains(&d), "{name}: {d:.2} mm is outside 3-20 mm");

    // LLS raises the upper lip
    let d = probe(&mut f, 0);
    assert!(d[ulr].y > 1.0, "LLS upper lip dy {}", d[ulr].y);
    in_range("LLS upper lip", mag(d[ulr]));
    // LAO + ZYG raise the corners and pull them outward (right corner toward −x, left toward +x)
    let d = probe(&mut f, 1);
    assert!(d[cr].y > 1.0 && d[cl].y > 1.0, "LAO/ZYG corners dy {} {}", d[cr].y, d[cl].y);
    assert!(d[cr].x < 0.0 && d[cl].x > 0.0, "LAO/ZYG corners dx {} {}", d[cr].x, d[cl].x);
    in_range("LAO/ZYG corner", mag(d[cr]));
    // DAO lowers the corners
    let d = probe(&mut f, 2);
    assert!(d[cr].y < -1.0 && d[cl].y < -1.0, "DAO corners dy {} {}", d[cr].y, d[cl].y);
    in_range("DAO corner", mag(d[cr]));
    // DLI lowers the lower lip
    let d = probe(&mut f, 3);
    assert!(d[llr].y < -1.0 && d[ll].y < -1.0, "DLI lower lip dy {} {}", d[llr].y, d[ll].y);
    in_range("DLI lower lip", mag(d[llr]));
    // MENT raises and protrudes the lower lip and the chin
    let d = probe(&mut f, 4);
    assert!(d[ll].y > 0.5 && d[ll].z > 0.0, "MENT lower lip {:?}", d[ll]);
    assert!(d[chin].y > 0.5 && d[chin].z > 0.0, "MENT chin {:?}", d[chin]);
    in_range("MENT chin", mag(d[199]));
    // OOS / OOI narrow the mouth (corners move toward the midline) and protrude the lips
    for (c, lip, name) in [(5usize, ul, "OOS"), (6usize, ll, "OOI")] {
        let d = probe(&mut f, c);
        assert!(d[cr].x > 1.0 && d[cl].x < -1.0, "{name} corners dx {} {}", d[cr].x, d[cl].x);
        assert!(d[lip].z > 0.5, "{name} lip protrusion dz {}", d[lip].z);
        in_range(&format!("{name} corner"), mag(d[cr]));
    }
}

#[test]
fn left_and_right_mirror_each_other() {
    let mut f = face();
    let mirror = f.model.surface.mirror_map();
    for c in 0..f.model.nc() {
        let d = probe(&mut f, c);
        let max = d.iter().map(|v| v.length()).fold(0.0, f64::max);
        for v in 0..f.model.ns {
            let a = d[v];
            let b = d[mirror[v] as usize] * DVec3::new(-1.0, 1.0, 1.0);
            assert!((a - b).length() <= 0.05 * max, "control {c} vertex {v}: {a:?} vs mirrored {b:?}");
        }
    }
}

#[test]
fn jaw_opening_lowers_chin_and_lip_without_inverting_prisms() {
    let mut f = face();
    let theta = 10f64.to_radians();
    for k in 1..=60 {
        f.step_frame(&vec![0.0; f.model.nc()], theta * (k as f64 / 20.0).min(1.0)).unwrap();
    }
    let d = |id: usize| (f.state.x[id] - f.model.rest[id]) * 1000.0;
    // 10 degrees about a condylar axis ~11 cm from the chin: ~15-20 mm down at the chin
    assert!(d(152).y < -10.0 && d(152).y > -25.0, "chin dy {}", d(152).y);
    assert!(d(17).y < -5.0, "lower lip dy {}", d(17).y);
    assert!(d(0).y.abs() < 2.0, "upper lip should stay: dy {}", d(0).y);
    // the tissue follows: the lower lip's epidermis moves with the mandible
    let skull17 = f.state.x[2 * f.model.ns + 17] - f.model.rest[2 * f.model.ns + 17];
    assert!((d(17) / 1000.0 - skull17).length() < 0.5 * skull17.length(), "lower lip lags its bone");
    for (k, p) in f.model.prisms.iter().enumerate() {
        let v = facedyn_core::physics::model::prism_volume(&p.map(|n| f.state.x[n as usize]));
        assert!(v > 0.0, "prism {k} inverted (volume {v:e})");
    }
}

fn control(f: &Face, name: &str) -> usize {
    f.model.control_names().iter().position(|n| n == name).unwrap_or_else(|| panic!("no control {name}"))
}

/// The whole face's upper-face and other controls, held at full command for 0.5 s (issue #11's
/// figures): each moves its region the anatomical way, by the amounts the issue asks, the same on both
/// sides (the right side is x < 0: toward the midline is +x there).
#[test]
fn the_whole_face_controls_move_their_regions_the_anatomical_way() {
    let mut f = face();
    assert!(f.model.nc() >= 12, "{} controls", f.model.nc());
    let mut at = |name: &str| {
        let c = control(&f, name);
        probe(&mut f, c)
    };
    let sym = |name: &str, d: &[DVec3], r: usize, l: usize| {
        let (a, b) = (d[r].length(), d[l].length());
        assert!((a - b).abs() <= 0.1 * a.max(b), "{name}: right {a:.2} mm, left {b:.2} mm");
    };
    // the brows rise (frontalis): the lateral belly the brows, the medial one the inner brows
    let d = at("FROlat");
    assert!(d[105].y >= 8.0 && d[334].y >= 8.0, "FROlat brows dy {:.2} {:.2}", d[105].y, d[334].y);
    sym("FROlat", &d, 105, 334);
    let d = at("FROmed");
    assert!(d[107].y >= 6.0 && d[107].y > d[105].y, "FROmed inner brow dy {:.2}, brow {:.2}", d[107].y, d[105].y);
    // the frown draws the inner brows toward the midline and down
    let d = at("CORR+PROC");
    assert!(d[107].x >= 2.5 && d[336].x <= -2.5, "CORR+PROC inner brows dx {:.2} {:.2}", d[107].x, d[336].x);
    assert!(d[107].y < -1.0, "CORR+PROC inner brow dy {:.2}", d[107].y);
    sym("CORR+PROC", &d, 107, 336);
    // the orbital orbicularis lowers the brows; the palpebral one lowers the upper lids; the levator lifts them
    let d = at("OOCo");
    assert!(d[105].y < -0.5, "OOCo brow dy {:.2}", d[105].y);
    let d = at("OOCp");
    assert!(d[159].y <= -6.0 && d[386].y <= -6.0, "OOCp upper lids dy {:.2} {:.2}", d[159].y, d[386].y);
    assert!(d[145].y > 0.0, "OOCp lower lid dy {:.2}", d[145].y);
    sym("OOCp", &d, 159, 386);
    let d = at("LPS");
    assert!(d[159].y >= 1.0, "LPS upper lid dy {:.2}", d[159].y);
    // the nose: LLSAN raises the wings, the nasalis draws them down and back
    let d = at("LLSAN");
    assert!(d[129].y >= 2.0 && d[358].y >= 2.0, "LLSAN nose wings dy {:.2} {:.2}", d[129].y, d[358].y);
    sym("LLSAN", &d, 129, 358);
    let d = at("NAS");
    assert!(d[129].y < -0.3 && d[129].z < -1.0, "NAS nose wing {:?}", d[129]);
    // the cheeks rise (zygomaticus minor)
    let d = at("ZYGmin");
    assert!(d[205].y >= 6.0 && d[425].y >= 6.0, "ZYGmin cheeks dy {:.2} {:.2}", d[205].y, d[425].y);
    sym("ZYGmin", &d, 205, 425);
    // the mouth corners: out (risorius), back (buccinator), down (platysma), in (incisivus)
    let d = at("RIS");
    assert!(d[61].x < -1.0 && d[291].x > 1.0, "RIS corners dx {:.2} {:.2}", d[61].x, d[291].x);
    let d = at("BUC");
    assert!(d[61].z < -2.0, "BUC corner dz {:.2}", d[61].z);
    let d = at("PLAT");
    assert!(d[61].y < -1.0, "PLAT corner dy {:.2}", d[61].y);
    let d = at("INC");
    assert!(d[61].x > 2.0 && d[291].x < -2.0, "INC corners dx {:.2} {:.2}", d[61].x, d[291].x);
}

/// A blink (the palpebral orbicularis at full command for 0.25 s, then released for 0.5 s) closes the
/// eye — the lid fissure at the pupil's line (159 ↔ 145, 386 ↔ 374) shut to ≤ 10 % of its rest height —
/// and opens it again to ≥ 90 %; no node of the face is ever inside an eyeball.
#[test]
fn a_blink_closes_the_eye_and_reopens_it_with_no_node_inside_the_eyeball() {
    let mut f = face();
    assert_eq!(f.model.eyes.len(), 2);
    let c = control(&f, "OOCp");
    let fissure = |f: &Face, up: usize, down: usize| (f.state.x[up].y - f.state.x[down].y) * 1000.0;
    let rest = [fissure(&f, 159, 145), fissure(&f, 386, 374)];
    assert!(rest[0] > 5.0, "the eye is open at rest: {:.2} mm", rest[0]);
    let mut u = vec![0.0; f.model.nc()];
    let mut least = [f64::INFINITY; 2];
    for k in 0..45 {
        u[c] = if k < 15 { 1.0 } else { 0.0 };
        f.step_frame(&u, 0.0).unwrap();
        for (s, (up, down)) in [(159, 145), (386, 374)].into_iter().enumerate() {
            least[s] = least[s].min(fissure(&f, up, down));
        }
        for e in &f.model.eyes {
            let inside = (0..f.model.n_mobile()).find(|&n| f.state.x[n].distance(e.center) < e.radius);
            assert!(inside.is_none(), "frame {k}: node {:?} is inside the eyeball", inside);
        }
    }
    for s in 0..2 {
        assert!(least[s] <= 0.1 * rest[s], "side {s}: the fissure only closed to {:.2} of {:.2} mm", least[s], rest[s]);
    }
    let open = [fissure(&f, 159, 145), fissure(&f, 386, 374)];
    assert!(open[0] >= 0.9 * rest[0] && open[1] >= 0.9 * rest[1], "reopened to {open:.2?} of {rest:.2?} mm");
}

/// `integrator.implicit_muscle_damping`: with the linear muscles' force-velocity damping implicit, a
/// linear control held at full command comes to rest (it chattered at the Nyquist rate when explicit),
/// still moves its region, and the steady state is reached without the step exploding; the flag is off
/// by default and refused by name when it is not a boolean.
#[test]
fn implicit_muscle_damping_brings_a_held_linear_control_to_rest() {
    assert!(!ModelConfig::default().integrator.implicit_muscle_damping);
    // it covers the linear muscles on the fascia: the paper's set's and the whole face's upper face
    // (the whole face's lower-face muscles insert into the skin and stay explicit)
    let paper = ModelConfig::with_muscles(MuscleSet::Paper);
    let cases = [
        (&paper, "LLS"),
        (&paper, "DAO"),
        (&paper, "DLI"),
        (&paper, "MENT"),
        (&ModelConfig::default(), "FROmed"),
        (&ModelConfig::default(), "FROlat"),
        (&ModelConfig::default(), "NAS"),
        (&ModelConfig::default(), "LLSAN"),
    ];
    for (base, name) in cases {
        let mut cfg = base.clone();
        cfg.integrator.implicit_muscle_damping = true;
        let (mut on, mut off) = (Face::new(&cfg).unwrap(), Face::new(base).unwrap());
        let c = control(&on, name);
        let speed = |f: &mut Face| {
            hold_control(f, c, 1.0, 30).unwrap();
            f.state.v[..f.model.n_mobile()].iter().map(|v| v.length()).fold(0.0, f64::max)
        };
        let (s_on, s_off) = (speed(&mut on), speed(&mut off));
        let moved = (0..on.model.ns).map(|v| (on.state.x[v] - on.model.rest[v]).length()).fold(0.0, f64::max) * 1000.0;
        assert!(
            s_on < 0.01,
            "{name}: the fastest node still moves at {s_on:.4} m/s after 0.5 s (explicit: {s_off:.3})"
        );
        assert!(moved > 2.0, "{name}: moves its region only {moved:.2} mm");
    }
    let err = ModelConfig::from_json(r#"{"version": 1, "integrator": {"implicit_muscle_damping": 1}}"#)
        .unwrap_err()
        .to_string();
    assert!(err.contains("integrator.implicit_muscle_damping"), "{err}");
}

/// Issue #10 item 4, what the whole face reaches of a real face's range: its lower-face linear muscles
/// insert into the skin, so full LLS raises the upper lip (landmarks 40 / 270) and full DLI lowers the
/// lower lip (181 / 405) by ≥ 8 mm each (on the fascia alone, the paper's set: 4.6 and 5.4 mm), the
/// same on both sides, inverting no more of the tissue's prisms than the fascia insertion does (both
/// invert a few at full command, where the explicit muscle damping drags the fascia: 6 against 8 under
/// LLS, 4 against 8 under DLI, measured 2026-12-16).
#[test]
fn the_whole_faces_lip_muscles_reach_a_real_lips_range() {
    let inverted = |f: &Face| {
        f.model
            .prisms
            .iter()
            .filter(|p| facedyn_core::physics::model::prism_volume(&p.map(|n| f.state.x[n as usize])) <= 0.0)
            .count()
    };
    // both on the whole face's integrator (`MuscleSet::implicit_factor`), so that only the insertion differs
    let paper =
        ModelConfig { integrator: ModelConfig::default().integrator, ..ModelConfig::with_muscles(MuscleSet::Paper) };
    let (mut f, mut p) = (face(), Face::new(&paper).unwrap());
    for (name, nodes, sign) in [("LLS", [40usize, 270], 1.0), ("DLI", [181, 405], -1.0)] {
        let (cf, cp) = (control(&f, name), control(&p, name));
        let d = probe(&mut f, cf);
        let (r, l) = (sign * d[nodes[0]].y, sign * d[nodes[1]].y);
        assert!(r >= 8.0 && l >= 8.0, "{name}: {r:.2} / {l:.2} mm");
        assert!((r - l).abs() <= 0.1 * r, "{name}: right {r:.2}, left {l:.2} mm");
        // the paper's set keeps its insertions on the fascia
        let dp = probe(&mut p, cp);
        assert!(
            sign * dp[nodes[0]].y < 8.0,
            "the paper's {name} moved like the whole face's: {:.2} mm",
            dp[nodes[0]].y
        );
        assert!(
            inverted(&f) <= inverted(&p),
            "{name}: {} prisms inverted in the skin, {} on the fascia",
            inverted(&f),
            inverted(&p)
        );
    }
}

/// Issue #10 item 4, the rest of a real face's range (model 0.4.0: LAO and ZYG at 3.5× the paper's
/// forces, OOS 1.75×, OOI 3×, on `implicit_factor` 1.5 with the sphincters' damping implicit): full
/// LAO+ZYG moves the mouth corners (61 / 291) ≥ 10 mm, up and out together; one orbicularis protrudes
/// the lips (0 / 40 / 17 / 181) ≥ 6 mm and one draws the corners in ≥ 8 mm; both sides alike. Measured
/// 2026-12-18: 11.1 mm (9.2 up, 3.7 out), 6.6 (OOS) and 8.0 (OOI), 8.2 (OOI). With the paper's set's
/// forces: 4.9, 4.4 and 6.9 mm.
#[test]
fn the_whole_face_reaches_a_real_smile_pucker_and_narrowing() {
    let mut f = face();
    let (cr, cl) = (61usize, 291usize);
    let c = control(&f, "LAO+ZYG");
    let d = probe(&mut f, c);
    let (r, l) = (d[cr].length(), d[cl].length());
    assert!(r >= 10.0 && (r - l).abs() <= 0.1 * r, "smile: corners {r:.2} / {l:.2} mm");
    assert!(
        d[cr].y > 0.5 * r && d[cr].x < -2.0 && d[cl].x > 2.0,
        "smile: the corners go up and out, {:?} {:?}",
        d[cr],
        d[cl]
    );
    let (mut protrusion, mut narrowing) = (0.0f64, 0.0f64);
    for name in ["OOS", "OOI"] {
        let c = control(&f, name);
        let d = probe(&mut f, c);
        protrusion = [0usize, 40, 270, 17, 181, 405].iter().map(|&v| d[v].z).fold(protrusion, f64::max);
        // the right corner moves toward +x (the midline), the left toward −x
        assert!(
            (d[cr].x + d[cl].x).abs() <= 0.1 * d[cr].x.abs().max(1.0),
            "{name}: corners {:.2} / {:.2} mm",
            d[cr].x,
            -d[cl].x
        );
        narrowing = narrowing.max(d[cr].x.min(-d[cl].x));
    }
    assert!(protrusion >= 6.0, "the lips protrude {protrusion:.2} mm");
    assert!(narrowing >= 8.0, "the corners are drawn in {narrowing:.2} mm");
}

/// The paper's set keeps model 0.3.0's integrator (Experiment 1 keeps its figures); the whole face
/// has the one its forces need.
#[test]
fn each_muscle_set_carries_the_integrator_its_forces_need() {
    let (face, paper) = (ModelConfig::default(), ModelConfig::with_muscles(MuscleSet::Paper));
    assert_eq!((face.integrator.implicit_factor, face.integrator.implicit_sphincter_damping), (1.5, true));
    assert_eq!((paper.integrator.implicit_factor, paper.integrator.implicit_sphincter_damping), (0.5, false));
    assert_eq!(ModelConfig::with_muscles(MuscleSet::Face), face);
}
