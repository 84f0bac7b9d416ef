//! `facedyn batch`: a corpus in one command. Every recording found (any supported format, recursively)
//! is inverted by a `Study` on its own thread (rayon; `--jobs`, default all cores) and leaves
//! `OUT/<name>.commands.csv`, `<name>.link.txt`, with `--export c3d,trc` `<name>.face.c3d` / `.face.trc`,
//! and, written last, `<name>.report.json`; then
//! `OUT/summary.csv` and `summary.json` (one row per file, bad files included with their error).
//! Every file is written to a temporary name and renamed, so an interrupted batch (Ctrl-C) leaves each
//! finished file complete and none half-written; a file whose report exists is skipped unless `--force`,
//! so running the batch again resumes it. `--slurm` prints an array-job script for a cluster instead.

use super::commands::invert_report;
use super::{core, inversion_options, load_config, prepare_options, read_profile, split_options, Fail};
use crate::args::{BatchExportArgs, Common, InvertArgs, PrepareArgs};
use facedyn_core::calibrate::Profile;
use facedyn_core::evaluation::SplitOptions;
use facedyn_core::inversion::track::{Constraint, InversionOptions};
use facedyn_core::io::csv::CsvOptions;
use facedyn_core::preprocess::PrepareOptions;
use facedyn_core::{ModelConfig, Study};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

const EXTENSIONS: [&str; 8] = ["c3d", "trc", "csv", "tsv", "txt", "dat", "ndf", "n3d"];

/// One file's row of the summary.
#[derive(serde::Serialize, serde::Deserialize, Clone, Debug)]
pub struct Row {
    file: String,
    name: String,
    status: String,
    frames: Option<usize>,
    rms_median_mm: Option<f64>,
    mean_rho_tracked: Option<f64>,
    mean_rho_held_out: Option<f64>,
    frames_per_second: Option<f64>,
}

impl Row {
    /// A file with no result.
    fn failed(file: &Path, name: &str, status: String) -> Row {
        Row {
            file: file.display().to_string(),
            name: name.into(),
            status,
            frames: None,
            rms_median_mm: None,
            mean_rho_tracked: None,
            mean_rho_held_out: None,
            frames_per_second: None,
        }
    }
}

/// The recordings under `inputs` (files as given; folders searched recursively, `out` excluded),
/// sorted, with a unique output name each.
pub fn discover(inputs: &[PathBuf], out: &Path) -> Result<Vec<(PathBuf, String)>, Fail> {
    let mut files = Vec::new();
    fn walk(dir: &Path, out: &Path, files: &mut Vec<PathBuf>) -> Result<(), Fail> {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(|e| format!("{}: {e}", dir.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        entries.sort();
        for p in entries {
            let hidden = p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with('.'));
            if hidden || p == out {
                continue;
            }
            if p.is_dir() {
                walk(&p, out, files)?;
            } else if p
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
            {
                files.push(p);
            }
        }
        Ok(())
    }
    for i in inputs {
        if i.is_dir() {
            walk(i, out, &mut files)?;
        } else if i.is_file() {
            files.push(i.clone());
        } else {
            return Err(format!("{}: no such file or folder", i.display()));
        }
    }
    let mut named = Vec::new();
    let mut used = std::collections::BTreeSet::new();
    for f in files {
        let stem = f
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("recording")
            .replace(|c: char| !(c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.'), "_");
        let mut name = stem.clone();
        let mut k = 2;
        while !used.insert(name.clone()) {
            name = format!("{stem}-{k}");
            k += 1;
        }
        named.push((f, name));
    }
    Ok(named)
}

/// Writes `text` to `path` through a temporary file and a rename: never half-written.
fn write_atomic(path: &Path, text: &str) -> Result<(), Fail> {
    let tmp = path.with_extension(format!("{}.tmp", path.extension().and_then(|e| e.to_str()).unwrap_or("")));
    std::fs::write(&tmp, text).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))
}

fn row_from_report(file: &Path, name: &str, v: &serde_json::Value) -> Row {
    let ev = &v["evaluation"];
    Row {
        file: file.display().to_string(),
        name: name.into(),
        status: v["stopped"].as_str().map(|s| format!("stopped: {s}")).unwrap_or_else(|| "ok".into()),
        frames: v["frames"].as_u64().map(|x| x as usize),
        rms_median_mm: ev["table3"]["median"].as_f64(),
        mean_rho_tracked: ev["mean_rho_tracked"].as_f64(),
        mean_rho_held_out: ev["mean_rho_held_out"].as_f64(),
        frames_per_second: v["frames_per_second"].as_f64(),
    }
}

/// Inverts one recording into `out`; the report is written last.
fn one(
    file: &Path,
    name: &str,
    out: &Path,
    config: &ModelConfig,
    o: &PrepareOptions,
    split: Option<SplitOptions>,
    profile: Option<&Profile>,
    io: &InversionOptions,
    export: &BatchExportArgs,
    frames_done: &AtomicU64,
) -> Result<serde_json::Value, Fail> {
    let mut study = Study::new(config).map_err(core)?;
    study.set_split(split).map_err(core)?;
    study.set_profile(profile.cloned()).map_err(core)?;
    let bytes = std::fs::read(file).map_err(|e| e.to_string())?;
    study.import(&bytes, None, &CsvOptions::default()).map_err(core)?;
    study.prepare(o).map_err(core)?;
    study.start_inversion(io).map_err(core)?;
    let t0 = Instant::now();
    study
        .run(&mut |_| {
            frames_done.fetch_add(1, Ordering::Relaxed);
            true
        })
        .map_err(core)?;
    let secs = t0.elapsed().as_secs_f64();
    let (cmds, jaw, rate) =
        (study.commands().to_vec(), study.jaw()[..study.commands().len()].to_vec(), study.rate_hz());
    // the jaw's translation (a 3-DOF jaw) in two more columns, only when it moves
    let shift = study.jaw_translates();
    let mut csv = format!(
        "frame,time_s,{},jaw_deg{}\n",
        study.model().control_names().join(","),
        if shift { ",jaw_protrusion_mm,jaw_lateral_mm" } else { "" }
    );
    for (k, u) in cmds.iter().enumerate() {
        let extra =
            if shift { format!(",{},{}", jaw[k].protrusion * 1e3, jaw[k].lateral * 1e3) } else { String::new() };
        csv.push_str(&format!(
            "{k},{},{},{}{extra}\n",
            k as f64 / rate,
            u.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(","),
            jaw[k].angle.to_degrees()
        ));
    }
    write_atomic(&out.join(format!("{name}.commands.csv")), &csv)?;
    let source = file.file_name().and_then(|n| n.to_str()).unwrap_or("");
    if let Some(link) = study.stimulus_link(o, source).map_err(core)? {
        write_atomic(&out.join(format!("{name}.link.txt")), &format!("#{link}\n"))?;
    }
    let mut report = invert_report(&file.display().to_string(), &study, secs)?;
    let exports = super::export::for_batch(export, out, name);
    let written = super::export::write(&study, &exports, &super::export::choice(&exports)?)?;
    if !written.is_empty() {
        report["exports"] = serde_json::Value::Array(written);
    }
    write_atomic(&out.join(format!("{name}.report.json")), &report.to_string())?;
    Ok(report)
}

fn csv_cell(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Writes `summary.csv` and `summary.json`.
pub fn write_summary(out: &Path, rows: &[Row]) -> Result<(), Fail> {
    let f = |x: Option<f64>| x.map(|v| format!("{v}")).unwrap_or_default();
    let mut csv =
        String::from("file,name,status,frames,rms_median_mm,mean_rho_tracked,mean_rho_held_out,frames_per_second\n");
    for r in rows {
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{}\n",
            csv_cell(&r.file),
            csv_cell(&r.name),
            csv_cell(&r.status),
            r.frames.map(|x| x.to_string()).unwrap_or_default(),
            f(r.rms_median_mm),
            f(r.mean_rho_tracked),
            f(r.mean_rho_held_out),
            f(r.frames_per_second)
        ));
    }
    write_atomic(&out.join("summary.csv"), &csv)?;
    write_atomic(&out.join("summary.json"), &serde_json::to_string_pretty(rows).map_err(|e| e.to_string())?)
}

fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// The Slurm array-job script: one task per file, the same options, outputs into `out`; each task then
/// merges the summaries of what is finished (under a lock), so the last one leaves the whole summary.
pub fn slurm_script(files: &[(PathBuf, String)], out: &Path, options: &[String]) -> String {
    let exe = std::env::current_exe().map(|p| p.display().to_string()).unwrap_or_else(|_| "facedyn".into());
    let abs = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf()).display().to_string();
    let list: Vec<String> = files.iter().map(|(f, _)| format!("  {}", shell_quote(&abs(f)))).collect();
    let opts: String = options.iter().map(|o| format!(" {}", shell_quote(o))).collect();
    let outq = shell_quote(&abs(out));
    format!(
        "#!/bin/bash\n\
         # facedyn batch on a Slurm cluster: one array task per recording. Submit with: sbatch THIS_FILE\n\
         #SBATCH --job-name=facedyn\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --mem=2G\n\
         #SBATCH --time=04:00:00\n\
         #SBATCH --output={out}/slurm-%A_%a.log\n\
         set -euo pipefail\n\
         FILES=(\n{files}\n)\n\
         mkdir -p {outq}\n\
         {exe} batch \"${{FILES[$SLURM_ARRAY_TASK_ID]}}\" --out {outq} --jobs 1{opts}\n\
         # merge: every finished file's report into one summary (the last task writes the complete one)\n\
         flock {outq}/.summary.lock {exe} batch \"${{FILES[@]}}\" --out {outq} --summary-only\n",
        last = files.len().saturating_sub(1),
        out = abs(out),
        files = list.join("\n"),
        exe = shell_quote(&exe),
    )
}

/// The options again as command-line flags (for the cluster's tasks).
pub fn as_flags(c: &Common, a: &PrepareArgs, ia: &InvertArgs) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    let mut put = |flag: &str, value: Option<String>| {
        if let Some(x) = value {
            v.push(format!("--{flag}"));
            v.push(x);
        }
    };
    let list = |l: &Vec<String>| (!l.is_empty()).then(|| l.join(","));
    let path = |p: &Option<PathBuf>| {
        p.as_ref().map(|p| std::fs::canonicalize(p).unwrap_or_else(|_| p.clone()).display().to_string())
    };
    put("config", path(&c.config));
    put("options", path(&a.options));
    put("head", list(&a.head));
    put("jaw", list(&a.jaw));
    put("held-out", list(&a.held_out));
    put("track", list(&a.track));
    put("rate", a.rate.map(|x| x.to_string()));
    put("fill-gaps", a.fill_gaps.map(|x| x.to_string()));
    put("lowpass", a.lowpass.map(|x| x.to_string()));
    put("range", a.range.clone());
    put("reference-frame", a.reference_frame.map(|x| x.to_string()));
    put("amplitude", a.amplitude.map(|x| x.to_string()));
    put("time-scale", a.time_scale.map(|x| x.to_string()));
    put("test-split", a.test_split.map(|x| x.to_string()));
    put("profile", path(&a.profile));
    put("adapt-smoothing", a.adapt_smoothing.map(|x| x.to_string()));
    put("inversion-options", path(&ia.inversion_options));
    put("solver", ia.solver.clone());
    put("constraint", ia.constraint.clone());
    put("w-size", ia.w_size.map(|x| x.to_string()));
    put("w-change", ia.w_change.map(|x| x.to_string()));
    put("w-accel", ia.w_accel.map(|x| x.to_string()));
    put("max-evals", ia.max_evals.map(|x| x.to_string()));
    put("ftol", ia.ftol.map(|x| x.to_string()));
    put("line-tol", ia.line_tol.map(|x| x.to_string()));
    put("tol-rms", ia.tol_rms.map(|x| x.to_string()));
    put("rejects", ia.rejects.map(|x| x.to_string()));
    put("min-predicted-decrease", ia.min_predicted_decrease.map(|x| x.to_string()));
    put("solve-jaw", ia.solve_jaw.clone());
    if a.adapt {
        v.push("--adapt".into());
    }
    if ia.no_broyden_on_reject {
        v.push("--no-broyden-on-reject".into());
    }
    if ia.predict_first_step {
        v.push("--predict-first-step".into());
    }
    v
}

/// `batch`.
#[allow(clippy::too_many_arguments)]
pub fn batch(
    c: &Common,
    inputs: &[PathBuf],
    out: &Path,
    jobs: Option<usize>,
    force: bool,
    slurm: bool,
    summary_only: bool,
    a: &PrepareArgs,
    ia: &InvertArgs,
    export: &BatchExportArgs,
) -> Result<(), Fail> {
    let files = discover(inputs, out)?;
    if files.is_empty() {
        return Err("batch: no recording found (c3d, trc, csv, tsv, txt, dat, ndf, n3d)".into());
    }
    // the options are read and checked once, before any work
    let (config, o, io) = (load_config(c)?, prepare_options(a)?, inversion_options(ia, |_| Constraint::Bounds)?);
    let split = split_options(a);
    let profile = read_profile(a)?;
    if let Some(s) = &split {
        s.validate().map_err(|e| format!("--test-split: {e}"))?;
    }
    super::export::choice(&super::export::for_batch(export, out, ""))?;
    if slurm {
        let mut flags = as_flags(c, a, ia);
        if !export.formats.is_empty() {
            flags.extend(["--export".into(), export.formats.join(","), "--export-nodes".into(), export.nodes.clone()]);
        }
        print!("{}", slurm_script(&files, out, &flags));
        return Ok(());
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).max(1);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build().map_err(|e| e.to_string())?;
    let bar = if std::io::stderr().is_terminal() && !c.json {
        ProgressBar::new(files.len() as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} files · {msg} · ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let plain = !std::io::stderr().is_terminal() && !c.json;
    let frames_done = AtomicU64::new(0);
    let t0 = Instant::now();
    let done = AtomicU64::new(0);
    let rows: Vec<Row> = pool.install(|| {
        files
            .par_iter()
            .map(|(file, name)| {
                let report_path = out.join(format!("{name}.report.json"));
                let kept = if force {
                    None
                } else {
                    std::fs::read_to_string(&report_path)
                        .ok()
                        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
                };
                let row = match kept {
                    Some(v) => Row {
                        status: format!("{} (kept)", row_from_report(file, name, &v).status),
                        ..row_from_report(file, name, &v)
                    },
                    None if summary_only => Row::failed(file, name, "not done".into()),
                    None => match one(file, name, out, &config, &o, split, profile.as_ref(), &io, export, &frames_done)
                    {
                        Ok(v) => row_from_report(file, name, &v),
                        Err(e) => Row::failed(file, name, format!("error: {e}")),
                    },
                };
                let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                bar.inc(1);
                bar.set_message(format!("{} frames", frames_done.load(Ordering::Relaxed)));
                if plain {
                    eprintln!("[{k}/{}] {}: {}", files.len(), row.name, row.status);
                }
                row
            })
            .collect()
    });
    bar.finish_and_clear();
    write_summary(out, &rows)?;
    let seconds = t0.elapsed().as_secs_f64();
    let failed = rows.iter().filter(|r| r.status.starts_with("error")).count();
    if c.json {
        println!(
            "{}",
            serde_json::json!({"files": rows.len(), "failed": failed, "jobs": jobs, "seconds": seconds, "out": out.display().to_string(), "rows": rows})
        );
    } else {
        println!(
            "{} files ({failed} failed) in {seconds:.1} s on {jobs} threads → {}",
            rows.len(),
            out.join("summary.csv").display()
        );
    }
    Ok(())
}
