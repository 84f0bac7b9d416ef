//! The canonical face is mirror-symmetric; so must be the model built on it.
use facedyn_core::{Face, ModelConfig};
use glam::DVec3;

#[test]
fn rest_geometry_is_mirror_symmetric() {
    let face = Face::new(&ModelConfig::default()).unwrap();
    let m = &face.model;
    let mirror = m.surface.mirror_map();
    let flip = DVec3::new(-1.0, 1.0, 1.0);
    let mut worst = (0.0f64, 0usize);
    for layer in 0..3 {
        for v in 0..m.ns {
            let a = m.rest[layer * m.ns + v];
            let b = m.rest[layer * m.ns + mirror[v] as usize] * flip;
            let d = (a - b).length();
            if d > worst.0 {
                worst = (d, layer * m.ns + v);
            }
        }
    }
    assert!(worst.0 < 1e-9, "node {} is {} m off its mirror image", worst.1, worst.0);
    for mu in &m.muscles {
        let other = if mu.name.ends_with("_R") { mu.name.replace("_R", "_L") } else { mu.name.replace("_L", "_R") };
        let o = m.muscles.iter().find(|x| x.name == other).unwrap();
        assert!((mu.l_opt - o.l_opt).abs() < 1e-9, "{} {} {}", mu.name, mu.l_opt, o.l_opt);
        for (za, zb) in mu.zones.iter().zip(&o.zones) {
            assert_eq!(za.nodes.len(), zb.nodes.len(), "{} zone sizes", mu.name);
        }
    }
}

/// The bilateral set (every control split into its right and left halves): equal halves are the whole
/// face exactly; one half moves its side and leaves the other nearly still.
#[test]
fn bilateral_controls_drive_each_side_apart_and_together_are_the_whole_face() {
    use facedyn_core::MuscleSet;
    let mut sym = Face::new(&ModelConfig::with_muscles(MuscleSet::Face)).unwrap();
    let mut bi = Face::new(&ModelConfig::with_muscles(MuscleSet::FaceBilateral)).unwrap();
    let nc = sym.model.nc();
    assert_eq!(bi.model.nc(), 2 * nc);
    assert_eq!(bi.model.control_names()[2], "LAO+ZYG_R");
    assert_eq!(bi.model.control_names()[3], "LAO+ZYG_L");
    assert_eq!(bi.model.muscles.len(), sym.model.muscles.len());
    assert_eq!(ModelConfig::with_muscles(MuscleSet::FaceBilateral).muscle_set(), Some(MuscleSet::FaceBilateral));
    let (cmds, jaws) = facedyn_core::physics::probe::random_drive(30, 11, sym.model.jaw.range[1], nc);
    for k in 0..30 {
        sym.step_frame(&cmds[k], jaws[k]).unwrap();
        let both: Vec<f64> = cmds[k].iter().flat_map(|&c| [c, c]).collect();
        bi.step_frame(&both, jaws[k]).unwrap();
    }
    assert!(sym.state.x == bi.state.x, "equal halves differ from the whole face");

    // LAO+ZYG on the right only: the right corner (61) rises, the left (291) hardly
    let mut one = Face::new(&ModelConfig::with_muscles(MuscleSet::FaceBilateral)).unwrap();
    let rest = one.state.x.clone();
    let mut u = vec![0.0; 2 * nc];
    u[2] = 1.0;
    for _ in 0..30 {
        one.step_frame(&u, 0.0).unwrap();
    }
    let rise = |v: usize| (one.state.x[v] - rest[v]).length() * 1000.0;
    let (right, left) = (rise(61), rise(291));
    assert!(right > 2.0, "the right corner moved {right:.2} mm");
    assert!(left < 0.15 * right, "the left corner moved {left:.2} mm with the right's {right:.2} mm");
}
