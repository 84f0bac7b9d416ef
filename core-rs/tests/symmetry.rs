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
