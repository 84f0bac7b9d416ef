//! The commands that print a model, a recording or an inversion. Those that touch a recording are
//! adapters over [`Study`]: import → prepare → (correspondences from the preparation) → invert →
//! evaluate.

use super::{
    core, inversion_options, load_config, prepare_options, print_json, read_profile, split_options, study_with, Fail,
};
use crate::args::{CalibrateArgs, Common, ExportArgs, InvertArgs, PrepareArgs, ReadArgs};
use facedyn_core::inversion::track::{Constraint, Solver};
use facedyn_core::{Face, Study};
use std::path::Path;
use std::time::Instant;

/// `info`.
pub fn info(c: &Common) -> Result<(), Fail> {
    let face = Face::new(&load_config(c)?).map_err(core)?;
    let info = face.model.info();
    if c.json {
        return print_json(&info);
    }
    println!(
        "nodes {} ({} per layer, {} mobile), springs {}, prisms {}, muscles {}, controls {}",
        info.nodes, info.nodes_per_layer, info.mobile_nodes, info.springs, info.prisms, info.muscles, info.controls
    );
    println!(
        "dt {:.3} ms, {} substeps per frame at {} Hz; factor nnz {}",
        info.dt_s * 1e3,
        info.substeps_per_frame,
        info.frame_rate_hz,
        info.factor_nnz
    );
    Ok(())
}

/// `anatomy`.
pub fn anatomy(c: &Common) -> Result<(), Fail> {
    let probes = facedyn_core::physics::probe::anatomy(&load_config(c)?).map_err(core)?;
    if c.json {
        return print_json(&probes);
    }
    for p in &probes {
        println!("{:8} max {:5.1} mm", p.name, p.max_mm);
        for (n, _, d) in &p.landmarks {
            println!("    {:12} dx {:6.2} dy {:6.2} dz {:6.2}", n, d[0], d[1], d[2]);
        }
    }
    Ok(())
}

/// `simulate`.
pub fn simulate(c: &Common, frames: usize, seed: u64) -> Result<(), Fail> {
    let mut face = Face::new(&load_config(c)?).map_err(core)?;
    let (cmds, jaws) =
        facedyn_core::physics::probe::random_drive(frames, seed, face.model.jaw.range[1], face.model.nc());
    for k in 0..frames {
        face.step_frame(&cmds[k], jaws[k]).map_err(core)?;
    }
    let pos: Vec<[f64; 3]> = face.state.x[..face.model.ns].iter().map(|p| p.to_array()).collect();
    let sum: f64 = pos.iter().map(|p| p[0] + p[1] + p[2]).sum();
    if c.json {
        println!("{}", serde_json::json!({"frames": frames, "seed": seed, "checksum": sum, "epidermis": pos}));
    } else {
        println!("frames {frames} seed {seed} checksum {sum:.15e}");
    }
    Ok(())
}

/// `experiment1`.
pub fn experiment1(c: &Common, a: &InvertArgs, frames: usize) -> Result<(), Fail> {
    // the paper's first analysis: Powell unconstrained; Gauss-Newton in the box
    // (the paper's unregularised cost: the synthetic data are exactly identifiable)
    let opt = crate::inversion_options_from(
        a,
        |s| if s == Solver::Powell { Constraint::None } else { Constraint::Bounds },
        facedyn_core::inversion::track::InversionOptions::new(Solver::GaussNewton, Constraint::Bounds),
    )?;
    if !(3..=36).contains(&frames) {
        return Err("--frames: 3 to 36".into());
    }
    let t0 = Instant::now();
    let r = facedyn_core::experiment::experiment1_frames(&opt, frames).map_err(core)?;
    let seconds = t0.elapsed().as_secs_f64();
    if c.json {
        let mut v = serde_json::to_value(&r).map_err(|e| e.to_string())?;
        v["seconds"] = serde_json::json!(seconds);
        return print_json(&v);
    }
    println!(
        "Experiment 1 ({:?}, constraint {:?}): {} frames, {:.1} evaluations per frame, {:.2} s",
        opt.solver, opt.constraint, r.frames, r.evals_per_frame, seconds
    );
    if let Some(s) = &r.stopped {
        println!("  stopped: {s}");
    }
    println!("Table I  Pearson r, synthetic vs inverted commands (paper)");
    for row in &r.table1 {
        println!("  {:8} {:6.3}  ({:5.2})", row.control, row.r, row.paper);
    }
    let t2 = &r.table2;
    println!(
        "Table II 3-D correlation of the replay: tracked mean {:.3} (paper 0.895), held-out mean {:.3} (paper 0.851)",
        t2.mean_tracked, t2.mean_held_out
    );
    let line = |v: &[(u32, f64)]| v.iter().map(|(id, rho)| format!(" {id}:{rho:.3}")).collect::<String>();
    println!("{}  | held out:\n{}", line(&t2.tracked), line(&t2.held_out));
    let t = &r.table3;
    println!(
        "Table III RMS (mm): min {:.4} q1 {:.4} median {:.4} q3 {:.4} max {:.4}; movement {:.3}",
        t.min, t.q1, t.median, t.q3, t.max, t.movement
    );
    println!("          paper: median 0.293 (positive 0.339), max 0.490 (0.663), movement 2.024");
    Ok(())
}

/// `import`.
pub fn import(c: &Common, r: &ReadArgs) -> Result<(), Fail> {
    let (study, f) = study_with(c, r)?;
    let t = study.recording().ok_or("no recording")?;
    if c.json {
        return print_json(&facedyn_core::io::summary_json(f, t));
    }
    println!(
        "{}: {}, {} markers, {} frames at {} Hz, {}, {} missing samples",
        r.file.display(),
        f.as_str(),
        t.markers(),
        t.frames(),
        t.rate_hz,
        t.units.as_str(),
        t.missing_samples()
    );
    if !t.not_markers.is_empty() {
        let list: Vec<String> = t.not_markers.iter().map(|n| format!("{} ({})", n.name, n.kind)).collect();
        println!("  not markers (shown, never tracked): {}", list.join(", "));
    }
    for w in &t.warnings {
        println!("  warning: {w}");
    }
    Ok(())
}

/// `prepare`.
pub fn prepare(c: &Common, r: &ReadArgs, a: &PrepareArgs, out: Option<&Path>) -> Result<(), Fail> {
    let (mut study, _) = study_with(c, r)?;
    let path = r.file.display().to_string();
    study.set_split(split_options(a)).map_err(|e| format!("--test-split: {e}"))?;
    study.prepare(&prepare_options(a)?).map_err(|e| format!("{path}: {e}"))?;
    if let Some(out) = out {
        let tr = facedyn_core::io::Trajectory {
            names: study.names().to_vec(),
            rate_hz: study.rate_hz(),
            units: facedyn_core::io::Units::Mm,
            data: study.targets().iter().flatten().flat_map(|p| (*p * 1e3).to_array()).collect(),
            warnings: vec![],
            not_markers: vec![],
        };
        std::fs::write(out, facedyn_core::io::csv::write(&tr)).map_err(|e| format!("{}: {e}", out.display()))?;
    }
    let p = study.prepared().ok_or("no preparation")?;
    if c.json {
        return print_json(&p.report_json());
    }
    println!("{path}: {} markers, {} frames at {} Hz after preparation", p.names.len(), p.frames, p.rate_hz);
    for s in &p.steps {
        println!("  {s}");
    }
    if !p.head_residual_mm.is_empty() {
        let h = &p.head_residual;
        println!(
            "  head-fit residual (mm): min {:.3}, median {:.3}, p95 {:.3}, max {:.3}",
            h.min, h.median, h.p95, h.max
        );
    }
    println!("  gaps: {}", p.gaps.len());
    for g in p.gaps.iter().take(20) {
        println!(
            "    {} from frame {} for {} frames{}",
            g.marker,
            g.first,
            g.length,
            if g.filled { " (filled)" } else { "" }
        );
    }
    for c in &p.correspondences {
        println!("  {:<16} node {:>3}  {:>6.2} mm  {:?}", c.name, c.node, c.distance_mm, c.role);
    }
    for w in &p.warnings {
        println!("  warning: {w}");
    }
    Ok(())
}

fn opt_f(x: Option<f64>, digits: usize) -> String {
    x.map(|v| format!("{v:.digits$}")).unwrap_or("-".into())
}

/// The take's report (`Study::report`, the one schema of the CLI, the batch and the page) as JSON, to
/// which the caller adds its calibration and exports.
pub fn invert_report(path: &str, study: &Study, secs: f64) -> Result<serde_json::Value, Fail> {
    let r = study.report(Some(path.to_string()), Some(secs)).map_err(core)?;
    serde_json::to_value(&r).map_err(|e| e.to_string())
}

/// What the preparation chose, for a user to check and correct (each line names the option).
fn print_setup(p: &facedyn_core::preprocess::Prepared) {
    let s = &p.setup;
    let from = |f: &str| if f == "data" { " (found in the data)" } else { "" };
    println!("  chosen (override with the option named):");
    if s.head.is_empty() {
        println!("    --head       none: no head-motion correction");
    } else {
        println!(
            "    --head       {}{}{}{}",
            s.head.join(","),
            from(s.head_from),
            match s.head_rule {
                Some("rigid body") => ", a rigid body",
                Some(_) => ", the set of least residual motion",
                None => "",
            },
            s.head_rigidity_mm.map(|r| format!(", distances within {r:.2} mm")).unwrap_or_default()
        );
    }
    println!("    --rest-frame {}{}", s.rest_frame, from(s.rest_from));
    println!(
        "    --jaw        {}{}",
        if s.jaw.is_empty() {
            if s.jaw_from == "none" {
                "none found in the data".to_string()
            } else {
                "none: the jaw at rest".to_string()
            }
        } else {
            s.jaw.join(",")
        },
        from(s.jaw_from)
    );
    if !s.jaw.is_empty() {
        let (a, pr, la, r) = (&p.jaw_deg, &p.jaw_protrusion_mm, &p.jaw_lateral_mm, &p.jaw_residual_mm);
        if p.jaw_dof == 3 {
            println!("    --jaw-dof    3: angle {:.1}…{:.1}°, protrusion {:.1}…{:.1} mm, lateral {:.1}…{:.1} mm; the markers {:.2} mm (median) from the rigid pose", a.min, a.max, pr.min, pr.max, la.min, la.max, r.median);
        } else {
            println!(
                "    --jaw-dof    1: angle {:.1}…{:.1}°; the markers {:.2} mm (median) from the hinge's pose",
                a.min, a.max, r.median
            );
        }
    }
    if let Some(a) = &s.axes {
        println!("    face axes    up ({:.2}, {:.2}, {:.2}), forward ({:.2}, {:.2}, {:.2}) in the file's axes (mirror residual {:.1} mm; up's sign from the {})", a.up[0], a.up[1], a.up[2], a.forward[0], a.forward[1], a.forward[2], a.mirror_residual_mm, if a.up_from == "lab-axis" { "lab's vertical axis" } else { "head markers' side" });
    }
    if !s.landmarks.is_empty() {
        println!(
            "    landmarks    {} ({})",
            s.landmarks.iter().map(|(m, n)| format!("{m}→{n}")).collect::<Vec<_>>().join(", "),
            s.landmarks_from
        );
    }
    let tracked: Vec<String> = p
        .correspondences
        .iter()
        .filter(|c| c.role == facedyn_core::preprocess::Role::Tracked)
        .map(|c| format!("{}:{} ({:.1} mm)", c.name, c.node, c.distance_mm))
        .collect();
    println!("    --track      {}", if tracked.is_empty() { "none".to_string() } else { tracked.join(",") });
}

/// `invert`.
pub fn invert(
    c: &Common,
    r: &ReadArgs,
    a: &PrepareArgs,
    ia: &InvertArgs,
    segments: usize,
    overlap: usize,
    calibrate: Option<(&CalibrateArgs, Option<&Path>)>,
    export: &ExportArgs,
) -> Result<(), Fail> {
    let choice = super::export::choice(export)?; // a bad choice is said before the inversion runs
    let (mut study, _) = study_with(c, r)?;
    let path = r.file.display().to_string();
    study.set_split(split_options(a)).map_err(|e| format!("--test-split: {e}"))?;
    study.set_profile(read_profile(a)?).map_err(|e| format!("--profile: {e}"))?;
    study.prepare(&prepare_options(a)?).map_err(|e| format!("{path}: {e}"))?;
    let opt = inversion_options(ia, |_| Constraint::Bounds)?;
    let calibration = match calibrate {
        Some((ca, out)) => Some(super::calibrate::calibrate_one(&mut study, ca, &opt, out, c.json)?),
        None => None,
    };
    study.start_inversion(&opt).map_err(core)?;
    let t0 = Instant::now();
    let json = c.json;
    let segments = if segments == 0 { std::thread::available_parallelism().map_or(1, |n| n.get()) } else { segments };
    if segments > 1 {
        let done = std::sync::atomic::AtomicUsize::new(0);
        study
            .run_segments(&opt, segments, overlap, &|n| {
                let d = done.fetch_add(n, std::sync::atomic::Ordering::Relaxed) + n;
                if !json && d % 500 == 0 {
                    eprintln!("  {d} frames solved ({segments} segments, warm-ups included)");
                }
                true
            })
            .map_err(core)?;
    } else {
        study
            .run(&mut |rep| {
                if !json && (rep.frame + 1) % 50 == 0 {
                    eprintln!(
                        "  frame {} RMS {:.3} mm, {} evals ({})",
                        rep.frame, rep.rms_mm, rep.evals, rep.termination
                    );
                }
                true
            })
            .map_err(core)?;
    }
    let secs = t0.elapsed().as_secs_f64();
    let mut report = invert_report(&path, &study, secs)?;
    if let Some(cal) = &calibration {
        report["calibration"] = cal.clone();
    }
    let written = super::export::write(&study, export, &choice)?;
    if !written.is_empty() {
        report["exports"] = serde_json::Value::Array(written.clone());
    }
    if json {
        return print_json(&report);
    }
    let ev = study.evaluate().map_err(core)?;
    let inv = study.inversion().ok_or("no inversion")?;
    let (done, total) = (inv.result.commands.len(), study.frames());
    let evals_per_frame = inv.result.evals as f64 / done.max(1) as f64;
    println!(
        "{path}: {done} of {total} frames inverted in {secs:.1} s ({:.1} frames/s), {evals_per_frame:.1} evals/frame",
        done as f64 / secs
    );
    print_setup(study.prepared().ok_or("no preparation")?);
    if inv.solves_jaw() {
        let [lo, hi] =
            report["jaw"]["deg"].as_array().map_or([0.0; 2], |a| [0, 1].map(|i| a[i].as_f64().unwrap_or(0.0)));
        println!("    jaw          solved by the inversion beside the commands (no jaw markers; --solve-jaw off keeps it at rest): {lo:.1} … {hi:.1}°");
    }
    if let Some(s) = &inv.result.stopped {
        println!("  stopped: {s}");
    }
    if let Some(t3) = &ev.table3 {
        println!(
            "  RMS (mm): min {:.3} q1 {:.3} median {:.3} q3 {:.3} max {:.3}; movement {:.2} mm",
            t3.min, t3.q1, t3.median, t3.q3, t3.max, t3.movement
        );
    }
    for (label, list) in [("tracked", &ev.tracked), ("held-out", &ev.held_out)] {
        for f in list.iter() {
            println!(
                "  {label:<9} {:<14} node {:>3}  rho {}  rms {} mm",
                f.marker,
                f.node,
                opt_f(f.rho, 3),
                opt_f(f.rms_mm, 2)
            );
        }
    }
    println!("  mean rho: tracked {}, held-out {}", opt_f(ev.mean_rho_tracked, 3), opt_f(ev.mean_rho_held_out, 3));
    for w in &written {
        let text = |k: &str| w[k].as_str().unwrap_or_default().to_string();
        println!(
            "  wrote {} ({}: {} points, {} frames at {} Hz)",
            text("file"),
            text("format"),
            w["points"],
            w["frames"],
            w["rate_hz"]
        );
    }
    Ok(())
}

/// `emg`: the EMG's commands drive the face; with `--markers`, the recording is inverted by a study and
/// both fits are compared (Table IV: r between the EMG and the inverted commands per control).
#[allow(clippy::too_many_arguments)]
pub fn emg(
    c: &Common,
    path: &Path,
    emg_rate: Option<f64>,
    cutoff: f64,
    markers: Option<&Path>,
    a: &PrepareArgs,
    ia: &InvertArgs,
) -> Result<(), Fail> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{shown}: {e}"))?;
    let cfg = load_config(c)?;
    let emg = facedyn_core::emg::read_csv(&text, emg_rate, &cfg.controls).map_err(|e| format!("{shown}: {e}"))?;
    let mut study = Study::new(&cfg).map_err(core)?;
    let rate = study.model().config.integrator.frame_rate_hz;
    let (cmds, env) =
        facedyn_core::emg::commands(&emg, rate, cutoff, &cfg.controls).map_err(|e| format!("{shown}: {e}"))?;
    let mut out = serde_json::json!({"file": shown, "emg_rate_hz": emg.rate_hz, "envelope": env});
    let mut frames_used = cmds.len();
    let mut jaw = vec![facedyn_core::JawPose::default(); cmds.len()];
    if let Some(mpath) = markers {
        let ms = mpath.display().to_string();
        let bytes = std::fs::read(mpath).map_err(|e| format!("{ms}: {e}"))?;
        study.import(&bytes, None, &Default::default()).map_err(|e| format!("{ms}: {e}"))?;
        study.prepare(&prepare_options(a)?).map_err(|e| format!("{ms}: {e}"))?;
        frames_used = study.frames().min(cmds.len());
        study.truncate(frames_used).map_err(core)?;
        jaw = study.jaw().to_vec();
        study.start_inversion(&inversion_options(ia, |_| Constraint::Bounds)?).map_err(core)?;
        study.run(&mut |_| true).map_err(core)?;
        let inverted = study.commands().to_vec();
        let n = inverted.len();
        let rows: Vec<serde_json::Value> = (0..cfg.controls.len())
            .map(|k| {
                let e: Vec<f64> = cmds[..n].iter().map(|u| u[k]).collect();
                let i: Vec<f64> = inverted.iter().map(|u| u[k]).collect();
                let rr = facedyn_core::math::metrics::pearson(&e, &i);
                serde_json::json!({"control": cfg.controls[k], "r": rr.is_finite().then_some(rr)})
            })
            .collect();
        out["table4"] = serde_json::json!(rows);
        let emg_fit = study.evaluate_commands(&cmds[..n], &[]).map_err(core)?;
        out["markers"] = serde_json::json!({"file": ms, "frames": n, "emg_driven": emg_fit, "inverted": study.evaluate().map_err(core)?});
    } else {
        out["table4"] = serde_json::Value::Null;
        out["markers"] = serde_json::Value::Null;
    }
    let model = study.model();
    let probe = [0u32, 17, 61, 291];
    let replayed =
        facedyn_core::inversion::track::replay_nodes(model, &model.rest_state(), &cmds[..frames_used], &jaw, &probe)
            .map_err(core)?;
    let range = |j: usize| -> f64 {
        replayed.iter().map(|f| f[j].distance(model.rest[probe[j] as usize]) * 1000.0).fold(0.0, f64::max)
    };
    out["forward"] = serde_json::json!({"frames": frames_used, "max_displacement_mm": {"upper_lip_0": range(0), "lower_lip_17": range(1), "right_corner_61": range(2), "left_corner_291": range(3)}});
    if c.json {
        return print_json(&out);
    }
    println!(
        "{shown}: {} channels at {} Hz → {} frames of commands (low-pass {} Hz)",
        emg.names.len(),
        emg.rate_hz,
        env.frames,
        env.cutoff_hz
    );
    println!("  forward: {}", out["forward"]);
    if let Some(rows) = out["table4"].as_array() {
        println!("  Table IV (r, EMG vs inverted commands):");
        for row in rows {
            println!("    {:<8} {}", row["control"].as_str().unwrap_or(""), opt_f(row["r"].as_f64(), 3));
        }
    }
    Ok(())
}
