//! The resynthesised face as motion data: `facedyn invert --export-c3d / --export-trc` on JawMoCap read
//! back by the project's readers (same points, rate, labels and frames), the C3D's header and parameter
//! section as the specification lays them out, the points where the face put the markers, and bad
//! choices refused with a message.
use crate::common;
use facedyn_core::io::{c3d, csv, trc, Trajectory};
use facedyn_core::study::NodeChoice;
use facedyn_core::{ModelConfig, MuscleSet, Study};
use std::path::PathBuf;
use std::process::Command;

fn facedyn(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_facedyn")).args(args).output().unwrap();
    (out.status.success(), format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr)))
}

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("facedyn-export-{}-{name}", std::process::id()))
}

fn u16_at(b: &[u8], word: usize) -> u16 {
    u16::from_le_bytes([b[2 * (word - 1)], b[2 * word - 1]])
}

/// The RMS (mm) between two trajectories' common markers over the frames both have.
fn rms_between(a: &Trajectory, b: &Trajectory, names: &[String]) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for name in names {
        let (ka, kb) =
            (a.names.iter().position(|x| x == name).unwrap(), b.names.iter().position(|x| x == name).unwrap());
        for f in 0..a.frames().min(b.frames()) {
            for ax in 0..3 {
                let (x, y) = (a.data[(f * a.markers() + ka) * 3 + ax], b.data[(f * b.markers() + kb) * 3 + ax]);
                if x.is_finite() && y.is_finite() {
                    s += (x - y).powi(2);
                    n += 1;
                }
            }
        }
    }
    (s / n.max(1) as f64 * 3.0).sqrt()
}

#[test]
fn jawmocap_exported_as_c3d_and_trc_reads_back_with_the_same_points() {
    let take = common::shared().join("data/animface/JawMoCap.trc");
    let take = take.to_str().unwrap();
    let (c3d_path, trc_path, csv_path) = (tmp("j.c3d"), tmp("j.trc"), tmp("targets.csv"));
    let (ok, out) = facedyn(&[
        "invert",
        take,
        "--range",
        "0:299",
        "--export-c3d",
        c3d_path.to_str().unwrap(),
        "--export-trc",
        trc_path.to_str().unwrap(),
        "--json",
    ]);
    assert!(ok, "{out}");
    let report: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(report["exports"].as_array().unwrap().len(), 2);
    let bytes = std::fs::read(&c3d_path).unwrap();
    let c = c3d::read(&bytes).unwrap();
    let t = trc::read(&std::fs::read_to_string(&trc_path).unwrap()).unwrap();
    // the markers matched to nodes, under their names, at the recording's rate, every inverted frame
    let matched: Vec<String> = report["evaluation"]["tracked"]
        .as_array()
        .unwrap()
        .iter()
        .chain(report["evaluation"]["held_out"].as_array().unwrap())
        .map(|f| f["marker"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(c.names, matched);
    assert_eq!(t.names, matched);
    assert_eq!((c.frames(), t.frames(), c.rate_hz, t.rate_hz), (300, 300, 60.0, 60.0));
    assert_eq!(c.missing_samples() + t.missing_samples(), 0);
    let worst = c.data.iter().zip(&t.data).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(worst <= 0.001, "the C3D and the TRC differ by {worst} mm");
    // the C3D's header: parameters from block 2, the point count, frames 1 … 300, float data (scale < 0),
    // the data's block where POINT:DATA_START says, the rate; the parameter section's own header
    assert_eq!((bytes[0], bytes[1]), (2, 0x50));
    assert_eq!((u16_at(&bytes, 2) as usize, u16_at(&bytes, 3)), (matched.len(), 0));
    assert_eq!((u16_at(&bytes, 4), u16_at(&bytes, 5)), (1, 300));
    assert!(f32::from_le_bytes(bytes[12..16].try_into().unwrap()) < 0.0);
    assert_eq!(f32::from_le_bytes(bytes[20..24].try_into().unwrap()), 60.0);
    let (param_blocks, data_block) = (bytes[512 + 2] as usize, u16_at(&bytes, 9) as usize);
    assert_eq!((bytes[513], bytes[515]), (0x50, 84), "parameter section: 0x50 and the Intel processor");
    assert_eq!(data_block, 2 + param_blocks);
    assert_eq!(bytes.len() % 512, 0);
    assert_eq!(bytes.len(), (data_block - 1) * 512 + (300 * matched.len() * 16).div_ceil(512) * 512);
    // the points are where the face put the markers: within a few mm of the prepared targets (the fit's
    // own error), in the same frame and units
    let (ok, out) = facedyn(&["prepare", take, "--range", "0:299", "--out", csv_path.to_str().unwrap()]);
    assert!(ok, "{out}");
    let targets = csv::read(&std::fs::read_to_string(&csv_path).unwrap(), &Default::default()).unwrap();
    let tracked: Vec<String> = matched[..report["evaluation"]["tracked"].as_array().unwrap().len()].to_vec();
    let rms = rms_between(&c, &targets, &tracked);
    assert!(rms > 0.1 && rms < 4.0, "exported tracked markers {rms:.2} mm RMS from the targets");
    for p in [c3d_path, trc_path, csv_path] {
        let _ = std::fs::remove_file(p);
    }
}

#[test]
fn a_region_all_nodes_and_another_rate_export_and_bad_choices_are_refused() {
    let mut s = Study::new(&ModelConfig::with_muscles(MuscleSet::Paper)).unwrap();
    let e = s.resynthesised(&NodeChoice::All, None).unwrap_err().to_string();
    assert!(e.contains("no frame is inverted"), "{e}");
    s.load_experiment1().unwrap();
    s.start_inversion(&Default::default()).unwrap();
    for _ in 0..12 {
        s.step().unwrap();
    }
    let lips = s.resynthesised(&NodeChoice::parse("lips").unwrap(), None).unwrap();
    let all = s.resynthesised(&NodeChoice::All, None).unwrap();
    assert_eq!((lips.frames(), all.frames(), all.markers()), (12, 12, s.model().ns));
    assert!(lips.markers() > 10 && lips.markers() < all.markers() && lips.names[0].starts_with('N'));
    // the same node, the same numbers, in mm
    let k = all.names.iter().position(|n| *n == lips.names[0]).unwrap();
    assert_eq!(lips.data[..3], all.data[k * 3..k * 3 + 3]);
    // resampled to 100 Hz: (12 − 1) / 60 s → 19 frames, the first the same
    let fast = s.resynthesised(&NodeChoice::All, Some(100.0)).unwrap();
    assert_eq!((fast.frames(), fast.rate_hz), (19, 100.0));
    assert_eq!(fast.data[..3], all.data[..3]);
    let back = c3d::read(&c3d::write(&lips).unwrap()).unwrap();
    assert_eq!((back.names.clone(), back.frames()), (lips.names.clone(), 12));
    for (msg, e) in [
        ("choose markers, all, or a region", NodeChoice::parse("nose").unwrap_err().to_string()),
        ("must be positive", s.resynthesised(&NodeChoice::All, Some(0.0)).unwrap_err().to_string()),
        (
            "nothing to write",
            c3d::write(&Trajectory { names: vec![], data: vec![], ..lips.clone() }).unwrap_err().to_string(),
        ),
    ] {
        assert!(e.contains(msg), "{e}");
    }
}
