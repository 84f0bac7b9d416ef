//! What the muscles can add to the jaw (`Study::muscle_reach`), on two synthetic talkers: the default
//! face's own motion under known commands (its muscles' directions pull it there) and the same motion
//! turned the other way about rest (only a push would take it there): the pulling fit tells them apart,
//! the fit of either sign does not (measured: the own motion 2.21 mm from rest, 0.67 pulling, 0.45 of
//! either sign; turned, 2.09 pulling and 0.45).
use crate::common;
use facedyn_core::{Face, ModelConfig, Study};

const FRAMES: usize = 420;

/// The face driven by smooth commands in [0.05, 0.55], every 23rd epidermal node a marker (mm), its
/// motion about rest multiplied by `sign`.
fn study(sign: f64) -> Study {
    let mut face = Face::new(&ModelConfig::default()).unwrap();
    let nodes: Vec<u32> = (0..face.model.ns as u32).step_by(23).collect();
    let nc = face.model.nc();
    let rest: Vec<glam::DVec3> = nodes.iter().map(|&v| face.state.x[v as usize] * 1000.0).collect();
    let mut data = Vec::new();
    for f in 0..FRAMES {
        let t = f as f64 / 60.0;
        let u: Vec<f64> = (0..nc).map(|c| 0.3 - 0.25 * (t * (0.9 + 0.11 * c as f64) + 0.5 * c as f64).cos()).collect();
        face.step_frame(&u, 0.0).unwrap();
        for (&v, r) in nodes.iter().zip(&rest) {
            data.extend((*r + (face.state.x[v as usize] * 1000.0 - *r) * sign).to_array());
        }
    }
    common::split_node_study(common::node_recording(&nodes, data), &nodes, &[])
}

#[test]
fn the_muscles_reach_tells_a_pull_from_a_push() {
    let own = study(1.0).muscle_reach().unwrap();
    let turned = study(-1.0).muscle_reach().unwrap();
    println!("own motion {own:?}\nturned {turned:?}");
    let [alone, pull, any] = [own.jaw_only_mm, own.pull_mm, own.any_sign_mm].map(Option::unwrap);
    assert!(alone > 0.5, "the talker moves: {alone:.3} mm from rest");
    assert!(pull < 0.4 * alone && any <= pull + 1e-9, "the face's own motion: {own:?}");
    let [t_alone, t_pull, t_any] = [turned.jaw_only_mm, turned.pull_mm, turned.any_sign_mm].map(Option::unwrap);
    assert!((t_alone - alone).abs() < 1e-6 * alone, "the same distance from rest: {t_alone} against {alone}");
    assert!(t_pull > 0.8 * t_alone, "pulling cannot turn the motion: {turned:?}");
    assert!(t_any < 0.3 * t_alone, "either sign can: {turned:?}");
    assert_eq!(own.frames, turned.frames);
    assert!(own.frames[0] > FRAMES / 2, "judged on the test part: {:?}", own.frames);
}

#[test]
fn the_muscles_reach_needs_tracked_markers() {
    let s = Study::new(&ModelConfig::default()).unwrap();
    let e = s.muscle_reach().unwrap_err().to_string();
    assert!(e.contains("prepare"), "{e}");
}
