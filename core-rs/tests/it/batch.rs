//! `facedyn batch`: a folder of recordings with a corrupt one completes the others and reports it; an
//! interrupted batch resumes without redoing finished files; `--slurm` prints a script bash accepts.
use crate::common;
use std::path::{Path, PathBuf};
use std::process::Command;

fn corpus(dir: &Path) {
    let (_, t) = common::read_shared("data/animface/JawMoCap.trc");
    let m = t.markers();
    let mut short = t.clone();
    short.data.truncate(90 * 3 * m);
    std::fs::create_dir_all(dir.join("session2")).unwrap();
    std::fs::write(dir.join("a.trc"), facedyn_core::io::trc::write(&short, "a.trc")).unwrap();
    short.data.truncate(60 * 3 * m);
    std::fs::write(dir.join("session2/b.trc"), facedyn_core::io::trc::write(&short, "b.trc")).unwrap();
    std::fs::write(dir.join("session2/broken.c3d"), b"this is not a C3D file at all").unwrap();
    std::fs::write(dir.join("notes.md"), b"not a recording").unwrap();
}

fn facedyn(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_facedyn")).args(args).output().unwrap();
    (out.status.success(), format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr)))
}

fn summary(out: &Path) -> Vec<serde_json::Value> {
    serde_json::from_str::<Vec<serde_json::Value>>(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// The summary's status of the file named `n` ("" when it has no row).
fn status_of(rows: &[serde_json::Value], n: &str) -> String {
    rows.iter().find(|r| r["name"] == n).map(|r| r["status"].as_str().unwrap_or("").to_string()).unwrap_or_default()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("facedyn-batch-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn a_corrupt_file_is_reported_and_the_others_complete_then_a_rerun_resumes() {
    let dir = tmp("corpus");
    corpus(&dir);
    let out = dir.join("out");
    let (ok, log) = facedyn(&[
        "batch",
        dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--jobs",
        "2",
        "--head",
        "ForeHead_M,ForeHead_L,ForeHead_R,NoseTop",
        "--held-out",
        "Mouth_DownR",
        "--export",
        "c3d",
        "--export-nodes",
        "lips",
    ]);
    assert!(ok, "{log}");
    let rows = summary(&out);
    let status = |n: &str| status_of(&rows, n);
    assert_eq!(rows.len(), 3, "{rows:?}");
    assert!(status("broken").starts_with("error:") && status("broken").contains("C3D"), "{}", status("broken"));
    for n in ["a", "b"] {
        assert_eq!(status(n), "ok");
        for ext in ["commands.csv", "report.json", "link.txt"] {
            assert!(out.join(format!("{n}.{ext}")).is_file(), "{n}.{ext} missing");
        }
    }
    let a = rows.iter().find(|r| r["name"] == "a").unwrap();
    assert_eq!(a["frames"], 90);
    assert!(a["rms_median_mm"].as_f64().unwrap() < 5.0 && a["mean_rho_held_out"].as_f64().is_some());
    let commands = std::fs::read_to_string(out.join("a.commands.csv")).unwrap();
    assert_eq!(commands.lines().count(), 91);
    // the resynthesised lips as C3D: every inverted frame, at the take's rate, nodes by id
    let face = facedyn_core::io::c3d::read(&std::fs::read(out.join("a.face.c3d")).unwrap()).unwrap();
    assert_eq!((face.frames(), face.rate_hz), (90, 60.0));
    assert!(face.markers() > 10 && face.names.iter().all(|n| n.starts_with('N')), "{:?}", face.names);
    assert!(!out.join("a.face.trc").exists());
    let link = std::fs::read_to_string(out.join("a.link.txt")).unwrap();
    assert!(link.starts_with("#s=1."));
    // the page's decoder reads it (tests/unit/native-link.test.ts, after this)
    std::fs::write(Path::new(env!("CARGO_MANIFEST_DIR")).join("target/native-link.txt"), &link).unwrap();
    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4);
    // an interrupted batch: b's report never written (it was being inverted); a stays as it is
    std::fs::remove_file(out.join("b.report.json")).unwrap();
    let before = std::fs::metadata(out.join("a.commands.csv")).unwrap().modified().unwrap();
    let (ok, log) = facedyn(&[
        "batch",
        dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--head",
        "ForeHead_M,ForeHead_L,ForeHead_R,NoseTop",
        "--held-out",
        "Mouth_DownR",
    ]);
    assert!(ok, "{log}");
    let rows = summary(&out);
    let status = |n: &str| status_of(&rows, n);
    assert_eq!((status("a").as_str(), status("b").as_str()), ("ok (kept)", "ok"));
    assert_eq!(
        std::fs::metadata(out.join("a.commands.csv")).unwrap().modified().unwrap(),
        before,
        "a finished file was redone"
    );
    assert!(
        std::fs::read_dir(&out).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().ends_with(".tmp")),
        "a half-written file is left"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_slurm_script_is_an_array_job_that_bash_accepts() {
    let dir = tmp("slurm");
    corpus(&dir);
    let out = dir.join("out");
    let (ok, script) = facedyn(&[
        "batch",
        dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--slurm",
        "--solver",
        "powell",
        "--held-out",
        "Mouth_DownR",
    ]);
    assert!(ok, "{script}");
    assert!(script.contains("#SBATCH --array=0-2"), "{script}");
    assert!(script.contains("'--solver' 'powell'") && script.contains("'--held-out' 'Mouth_DownR'"), "{script}");
    assert!(script.contains("--summary-only"), "no merge step");
    let path = dir.join("job.sh");
    std::fs::write(&path, &script).unwrap();
    let check = Command::new("bash").arg("-n").arg(&path).output().unwrap();
    assert!(check.status.success(), "bash -n: {}", String::from_utf8_lossy(&check.stderr));
    assert!(!out.exists(), "--slurm must not run anything");
    let (ok, e) = facedyn(&["batch", dir.join("nothing").to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(!ok && e.contains("no such file"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
