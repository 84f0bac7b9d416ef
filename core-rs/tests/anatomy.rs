//! The forward model at rest, under each control and with the jaw: what issue #2 asks the face to do.
use facedyn_core::probe::hold_control;
use facedyn_core::{Face, ModelConfig};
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
        let v = facedyn_core::model::prism_volume(&p.map(|n| f.state.x[n as usize]));
        assert!(v > 0.0, "prism {k} inverted (volume {v:e})");
    }
}
