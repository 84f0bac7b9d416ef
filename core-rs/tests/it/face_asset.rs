//! The default face asset (our extraction from @mediapipe/face_mesh) against the shared reference OBJ.
use crate::common::shared;
use facedyn_core::math::mesh::canonical_face_json;

#[test]
fn asset_matches_the_reference_obj() {
    let path = shared().join("data/face-mesh-reference/canonical_face_468v_852f_open_mouth_eyes.obj");
    let obj = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let asset: serde_json::Value = serde_json::from_str(canonical_face_json()).unwrap();
    let verts = asset["vertices"].as_array().unwrap();
    let tris = asset["triangles"].as_array().unwrap();
    let mut v = Vec::new();
    let mut f = Vec::new();
    for line in obj.lines() {
        let p: Vec<&str> = line.split_whitespace().collect();
        match p.first() {
            Some(&"v") => v.push([p[1], p[2], p[3]].map(|s| s.parse::<f64>().unwrap() / 100.0)),
            Some(&"f") => f.push([p[1], p[2], p[3]].map(|s| s.split('/').next().unwrap().parse::<u32>().unwrap() - 1)),
            _ => {}
        }
    }
    assert_eq!(v.len(), 468);
    assert_eq!(verts.len(), 468);
    assert_eq!(f.len(), 852);
    assert_eq!(tris.len(), 852);
    for (k, (a, b)) in verts.iter().zip(&v).enumerate() {
        for c in 0..3 {
            let x = a[c].as_f64().unwrap();
            assert!((x - b[c]).abs() < 1e-7, "vertex {k} coord {c}: {x} vs {}", b[c]);
        }
    }
    for (k, (a, b)) in tris.iter().zip(&f).enumerate() {
        let a: Vec<u32> = a.as_array().unwrap().iter().map(|x| x.as_u64().unwrap() as u32).collect();
        assert_eq!(a, b.to_vec(), "triangle {k}");
    }
    assert!(asset["license"].as_str().unwrap().contains("Apache-2.0"));
}
