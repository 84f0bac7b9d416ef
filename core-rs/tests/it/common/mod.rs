//! What the integration tests share: the shared data folder, and synthetic recordings made by the
//! model (markers on nodes moving with a known drive) or by hand (a few markers with a missing sample).
#![allow(dead_code)]

use facedyn_core::evaluation::SplitOptions;
use facedyn_core::io::{read_bytes, Format, Trajectory, Units};
use facedyn_core::preprocess::PrepareOptions;
use facedyn_core::{Face, ModelConfig, Study};
use std::path::PathBuf;

/// `../shared` beside the repository (or `$FACEDYN_SHARED`).
pub fn shared() -> PathBuf {
    std::env::var("FACEDYN_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared"))
}

/// A file of the shared folder, read with the format sniffed.
pub fn read_shared(rel: &str) -> (Format, Trajectory) {
    let bytes = std::fs::read(shared().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"));
    read_bytes(&bytes, None, &Default::default()).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

/// Markers on model nodes (mm), moving with the seed-11 random drive (jaw up to 0.1 rad); names
/// `N<node>`; the face is back at rest afterwards.
pub fn markers_on_nodes(face: &mut Face, nodes: &[u32], frames: usize) -> Trajectory {
    let (cmds, jaws) = facedyn_core::physics::probe::random_drive(frames, 11, 0.1, face.model.nc());
    let mut data = Vec::new();
    for (c, jaw) in cmds.iter().zip(&jaws) {
        face.step_frame(c, *jaw).unwrap();
        for &v in nodes {
            data.extend((face.state.x[v as usize] * 1000.0).to_array());
        }
    }
    face.reset();
    node_recording(nodes, data)
}

/// A recording of markers named `N<node>` on `nodes`, at 60 Hz, in mm: `data` is frames × nodes × 3.
pub fn node_recording(nodes: &[u32], data: Vec<f64>) -> Trajectory {
    Trajectory {
        names: nodes.iter().map(|v| format!("N{v}")).collect(),
        rate_hz: 60.0,
        units: Units::Mm,
        data,
        warnings: vec![],
        not_markers: vec![],
    }
}

/// A study of the default face on a recording of markers on `nodes` (`node_recording`'s), prepared
/// with the default test split, no head or jaw markers, frame 0 as the rest frame, each marker on its
/// node, the `held` ones held out.
pub fn split_node_study(t: Trajectory, nodes: &[u32], held: &[String]) -> Study {
    let mut s = Study::new(&ModelConfig::default()).unwrap();
    s.set_split(Some(SplitOptions::default())).unwrap();
    s.set_recording(Format::Csv, t);
    let o = PrepareOptions {
        head: Some(Vec::new()),
        jaw: Some(Vec::new()),
        reference_frame: Some(0),
        correspondences: nodes.iter().map(|v| (format!("N{v}"), *v)).filter(|c| !held.contains(&c.0)).collect(),
        held_out: held.to_vec(),
        ..Default::default()
    };
    s.prepare(&o).unwrap();
    s
}

/// A small recording made by hand: `markers` markers, `frames` frames at `rate_hz`, mm, the sample of
/// marker 1 at frame 2 missing (when there is one), names from `names` (cycled, numbered).
pub fn small(names: &[&str], frames: usize, rate_hz: f64) -> Trajectory {
    let m = names.len();
    let mut data = Vec::new();
    for f in 0..frames {
        for k in 0..m {
            for a in 0..3 {
                data.push(if (f, k) == (2, 1) {
                    f64::NAN
                } else {
                    100.0 * k as f64 + 10.0 * a as f64 + 0.123456789 * f as f64 - 250.0
                });
            }
        }
    }
    Trajectory {
        names: names.iter().map(|s| s.to_string()).collect(),
        rate_hz,
        units: Units::Mm,
        data,
        warnings: vec![],
        not_markers: vec![],
    }
}
