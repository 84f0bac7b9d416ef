//! `--export-c3d` / `--export-trc`: the resynthesised face written as motion data (the nodes chosen by
//! `--export-nodes`, mm in the model's frame, at the recording's rate unless `--export-rate` says
//! another), each file written whole or not at all.

use super::{core, Fail};
use crate::args::{BatchExportArgs, ExportArgs};
use facedyn_core::io::{c3d, trc};
use facedyn_core::study::NodeChoice;
use facedyn_core::Study;
use std::path::{Path, PathBuf};

/// The node choice of `--export-nodes`, checked before anything runs.
pub fn choice(a: &ExportArgs) -> Result<NodeChoice, Fail> {
    NodeChoice::parse(&a.export_nodes).map_err(|e| format!("--export-nodes: {e}").into())
}

/// A batch's exports of the file `name` into `out`: `<name>.face.c3d` / `<name>.face.trc`.
pub fn for_batch(a: &BatchExportArgs, out: &Path, name: &str) -> ExportArgs {
    let path = |ext: &str| -> Option<PathBuf> {
        a.formats.iter().any(|f| f == ext).then(|| out.join(format!("{name}.face.{ext}")))
    };
    ExportArgs { export_c3d: path("c3d"), export_trc: path("trc"), export_nodes: a.nodes.clone(), export_rate: None }
}

/// Writes the files asked for; one JSON entry per file written (file, format, points, frames, rate_hz).
pub fn write(study: &Study, a: &ExportArgs, choice: &NodeChoice) -> Result<Vec<serde_json::Value>, Fail> {
    if a.export_c3d.is_none() && a.export_trc.is_none() {
        return Ok(Vec::new());
    }
    let rate = a.export_rate.or_else(|| study.recording().map(|r| r.rate_hz));
    let t = study.resynthesised(choice, rate).map_err(core)?;
    let mut written = Vec::new();
    let mut entry = |path: &Path, format: &str, bytes: Vec<u8>| -> Result<(), Fail> {
        write_whole(path, &bytes)?;
        written.push(serde_json::json!({"file": path.display().to_string(), "format": format,
            "points": t.markers(), "frames": t.frames(), "rate_hz": t.rate_hz}));
        Ok(())
    };
    if let Some(path) = &a.export_c3d {
        entry(path, "C3D", c3d::write(&t).map_err(|e| format!("--export-c3d: {e}"))?)?;
    }
    if let Some(path) = &a.export_trc {
        let name = path.file_name().map_or("face.trc".into(), |n| n.to_string_lossy().to_string());
        entry(path, "TRC", trc::write(&t, &name).into_bytes())?;
    }
    Ok(written)
}

/// Writes `bytes` beside `path` and renames it into place: a failed write leaves any earlier file whole.
fn write_whole(path: &Path, bytes: &[u8]) -> Result<(), Fail> {
    let tmp = path.with_extension(format!("{}.tmp", path.extension().and_then(|e| e.to_str()).unwrap_or("")));
    std::fs::write(&tmp, bytes).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()).into())
}
