//! The commands that judge and fit the model to a talker: `diagnose` (what limits a fit) and
//! `calibrate` (a profile of the talker's strength gains fitted on the training part).

use super::{
    core, inversion_options, load_config, prepare_options, print_json, read_profile, split_options, study_with, Fail,
};
use crate::args::{CalibrateArgs, Common, InvertArgs, PrepareArgs, ReadArgs};
use facedyn_core::inversion::track::{Constraint, InversionOptions};
use facedyn_core::study::{CalibrateOptions, Calibration};
use facedyn_core::Study;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A study of the file prepared with a test split (`--test-split`, default 0.3) and the profile asked
/// for, inverted in full.
fn split_study(c: &Common, r: &ReadArgs, a: &PrepareArgs, ia: &InvertArgs) -> Result<Study, Fail> {
    let (mut study, _) = study_with(c, r)?;
    let path = r.file.display().to_string();
    study.set_split(Some(split_options(a).unwrap_or_default())).map_err(|e| format!("--test-split: {e}"))?;
    study.set_profile(read_profile(a)?).map_err(|e| format!("--profile: {e}"))?;
    study.prepare(&prepare_options(a)?).map_err(|e| format!("{path}: {e}"))?;
    study.start_inversion(&inversion_options(ia, |_| Constraint::Bounds)?).map_err(core)?;
    study.run(&mut |_| true).map_err(core)?;
    Ok(study)
}

/// `diagnose`.
pub fn diagnose(c: &Common, r: &ReadArgs, a: &PrepareArgs, ia: &InvertArgs) -> Result<(), Fail> {
    let study = split_study(c, r, a, ia)?;
    let d = study.diagnose().map_err(core)?;
    if c.json {
        return print_json(
            &serde_json::json!({"file": r.file.display().to_string(), "diagnosis": d, "evaluation": study.evaluate().map_err(core)?}),
        );
    }
    let f = |x: Option<f64>| x.map_or("-".into(), |v| format!("{v:.2}"));
    println!("{}: what limits the fit (talker's mm)", r.file.display());
    println!(
        "  head set's non-rigidity {:.2} mm, jaw markers off the rigid mandible {:.2} mm (medians)",
        d.head_residual_mm, d.jaw_residual_mm
    );
    println!("  widest {} training frames: inverted {} mm; held still 1 s:", d.widest_frames.len(), f(d.widest_rms_mm));
    for rch in &d.reach {
        println!(
            "    commands ≤ {}: {} mm{}",
            rch.upper,
            f(rch.rms_mm),
            if rch.failed > 0 { format!(" ({} frames blew up)", rch.failed) } else { String::new() }
        );
    }
    println!(
        "  model on data slope per axis (pooled over the markers): x {} y {} z {}",
        f(d.slope_pooled[0]),
        f(d.slope_pooled[1]),
        f(d.slope_pooled[2])
    );
    println!(
        "  test part: {} mm; with a corrective linear in commands and jaw learned on the training part: {} mm",
        f(d.test_rms_mm),
        f(d.test_rms_corrected_mm)
    );
    let r = &d.muscle_reach;
    println!(
        "  what the muscles can add (test part): the jaw alone {} mm; its residual fitted by the muscles' directions pulling {} mm, of either sign {} mm",
        f(r.jaw_only_mm),
        f(r.pull_mm),
        f(r.any_sign_mm)
    );
    Ok(())
}

/// The options `--gain-rounds` and `--corrective-rounds` give.
fn calibrate_options(ca: &CalibrateArgs) -> CalibrateOptions {
    let d = CalibrateOptions::default();
    CalibrateOptions {
        gain_rounds: ca.gain_rounds.unwrap_or(d.gain_rounds),
        corrective: !ca.no_corrective,
        tissue: !ca.no_tissue,
    }
}

/// Progress on stderr (the JSON goes to stdout).
fn progress(json: bool) -> impl FnMut(&str, f64) -> bool {
    move |stage, f| {
        if !json {
            eprintln!("  calibrating: {stage} done ({:.0} %)", f * 100.0);
        }
        true
    }
}

/// The report's `calibration` section (`seconds` when the calibration was timed alone).
fn calibration_json(c: &Calibration, secs: Option<f64>) -> serde_json::Value {
    let mut v = serde_json::json!({"frames": c.frames, "rounds": c.rounds,
        "gains": c.profile.gains, "tissue": c.profile.tissue, "corrective": c.profile.corrective.as_ref().map(|f| serde_json::json!({"nodes": f.nodes.len(), "features": f.features, "ridge": f.ridge}))});
    if let Some(s) = secs {
        v["seconds"] = s.into();
    }
    v
}

/// `invert --calibrate`: the study's own training part calibrates it; the profile is kept with it (and
/// written to `out`). Returns the report's `calibration` section.
pub fn calibrate_one(
    study: &mut Study,
    ca: &CalibrateArgs,
    opt: &InversionOptions,
    out: Option<&Path>,
    json: bool,
) -> Result<serde_json::Value, Fail> {
    let t0 = Instant::now();
    let cal =
        facedyn_core::study::calibrate(std::slice::from_mut(study), opt, &calibrate_options(ca), &mut progress(json))
            .map_err(core)?;
    if let Some(p) = out {
        std::fs::write(p, cal.profile.to_json()).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    Ok(calibration_json(&cal, Some(t0.elapsed().as_secs_f64())))
}

/// Each file read and prepared (with the split asked for) for a calibration.
fn prepared_studies(c: &Common, files: &[PathBuf], a: &PrepareArgs) -> Result<Vec<Study>, Fail> {
    let (config, o) = (load_config(c)?, prepare_options(a)?);
    let mut studies = Vec::new();
    for f in files {
        let mut s = Study::new(&config).map_err(core)?;
        let bytes = std::fs::read(f).map_err(|e| format!("{}: {e}", f.display()))?;
        s.import(&bytes, None, &Default::default()).map_err(|e| format!("{}: {e}", f.display()))?;
        s.set_split(split_options(a)).map_err(|e| format!("--test-split: {e}"))?;
        s.prepare(&o).map_err(|e| format!("{}: {e}", f.display()))?;
        studies.push(s);
    }
    Ok(studies)
}

/// What a profile was fitted on: each file and its training frames.
fn fitted_on<'a>(takes: impl Iterator<Item = (&'a PathBuf, &'a Study)>) -> Vec<String> {
    takes.map(|(f, s)| format!("{}: frames {:?}", f.display(), s.training_frames())).collect()
}

/// The rounds of a calibration, one line each.
fn print_rounds(cal: &Calibration) {
    for r in &cal.rounds {
        println!(
            "  {:<12} training RMS {} mm{}",
            r.stage,
            r.train_rms_mm.map_or("-".into(), |x| format!("{x:.3}")),
            if r.kept { "" } else { " (not kept)" }
        );
    }
}

/// `calibrate`: one profile from every file's training part, or with `leave_one_out` one per file from
/// the others'.
pub fn calibrate(
    c: &Common,
    files: &[PathBuf],
    out: &Path,
    leave_one_out: bool,
    ca: &CalibrateArgs,
    a: &PrepareArgs,
    ia: &InvertArgs,
) -> Result<(), Fail> {
    if leave_one_out && files.len() < 2 {
        return Err("--leave-one-out: two files or more (each profile is fitted on the others)".into());
    }
    let paths = if leave_one_out { leave_one_out_paths(files, out)? } else { Vec::new() };
    let opt = inversion_options(ia, |_| Constraint::Bounds)?;
    let mut studies = prepared_studies(c, files, a)?;
    if leave_one_out {
        return write_leave_one_out(c, files, &paths, out, ca, &opt, &mut studies);
    }
    let t0 = Instant::now();
    let mut cal = facedyn_core::study::calibrate(&mut studies, &opt, &calibrate_options(ca), &mut progress(c.json))
        .map_err(core)?;
    cal.profile.fitted_on = fitted_on(files.iter().zip(&studies));
    std::fs::write(out, cal.profile.to_json()).map_err(|e| format!("{}: {e}", out.display()))?;
    let v = calibration_json(&cal, Some(t0.elapsed().as_secs_f64()));
    if c.json {
        return print_json(&v);
    }
    println!(
        "{}: profile of {} training frames from {} takes in {:.1} s",
        out.display(),
        cal.frames,
        files.len(),
        v["seconds"]
    );
    print_rounds(&cal);
    Ok(())
}

/// Where `calibrate --leave-one-out` writes each file's profile: `dir`/STEM.json, refused when two
/// files share a stem (one profile would overwrite the other).
fn leave_one_out_paths(files: &[PathBuf], dir: &Path) -> Result<Vec<PathBuf>, Fail> {
    let mut paths: Vec<PathBuf> = Vec::new();
    for f in files {
        let stem = f.file_stem().ok_or_else(|| format!("{}: no file name", f.display()))?;
        let p = dir.join(format!("{}.json", stem.to_string_lossy()));
        if paths.contains(&p) {
            return Err(format!(
                "{}: another file has the same name; its profile would overwrite this one's",
                f.display()
            ));
        }
        paths.push(p);
    }
    Ok(paths)
}

/// `calibrate --leave-one-out`: each file's profile from the other files' training parts, written to
/// `paths` in the folder `out`.
fn write_leave_one_out(
    c: &Common,
    files: &[PathBuf],
    paths: &[PathBuf],
    out: &Path,
    ca: &CalibrateArgs,
    opt: &InversionOptions,
    studies: &mut [Study],
) -> Result<(), Fail> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let t0 = Instant::now();
    let loo = facedyn_core::study::calibrate_leave_one_out(studies, opt, &calibrate_options(ca), &mut progress(c.json))
        .map_err(core)?;
    let secs = t0.elapsed().as_secs_f64();
    let mut profiles = Vec::new();
    for (k, mut cal) in loo.calibrations.into_iter().enumerate() {
        let others = files.iter().zip(studies.iter()).enumerate().filter(|&(i, _)| i != k).map(|(_, p)| p);
        cal.profile.fitted_on = fitted_on(others);
        std::fs::write(&paths[k], cal.profile.to_json()).map_err(|e| format!("{}: {e}", paths[k].display()))?;
        let mut v = calibration_json(&cal, None);
        v["left_out"] = files[k].display().to_string().into();
        v["out"] = paths[k].display().to_string().into();
        if !c.json {
            println!(
                "{}: profile for {} from the other files' {} training frames",
                paths[k].display(),
                files[k].display(),
                cal.frames
            );
            print_rounds(&cal);
        }
        profiles.push(v);
    }
    let (run, reused) = (loo.inversions_run, loo.inversions_reused);
    if c.json {
        return print_json(
            &serde_json::json!({"seconds": secs, "inversions_run": run, "inversions_reused": reused, "profiles": profiles}),
        );
    }
    println!("{} profiles in {secs:.1} s: {run} training inversions run, {reused} reused", files.len());
    Ok(())
}
