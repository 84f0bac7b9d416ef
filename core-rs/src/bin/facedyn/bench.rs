//! The benchmarks and studies: forward speed, the integrator's step study, the inversion per solver.

use super::{core, load_config, print_json, Fail};
use crate::args::Common;
use facedyn_core::config::ModelConfig;
use facedyn_core::inversion::track::{Constraint, InversionOptions, Solver};
use facedyn_core::{CoreError, Face};
use std::time::Instant;

/// `bench-forward`.
pub fn forward(c: &Common, frames: usize) -> Result<(), Fail> {
    let base = bench_forward(&load_config(c)?, frames).map_err(core)?;
    let mut c2 = load_config(c)?;
    c2.mesh.refine_below_y_m = Some(DOUBLE_NODES_Y);
    let dbl = bench_forward(&c2, frames).map_err(core)?;
    // the whole face against the paper's muscles on the same tissue, measured in the same run
    let (mut face, mut paper) = (load_config(c)?, load_config(c)?);
    face.set_muscles(facedyn_core::MuscleSet::Face);
    paper.set_muscles(facedyn_core::MuscleSet::Paper);
    let (whole, lower) = (bench_forward(&face, frames).map_err(core)?.0, bench_forward(&paper, frames).map_err(core)?.0);
    let out = serde_json::json!({
        "native_ms_per_frame": base.0, "nodes": base.1,
        "native_ms_per_frame_2x": dbl.0, "nodes_2x": dbl.1,
        "node_ratio": dbl.1 as f64 / base.1 as f64,
        "scaling_2x_nodes": dbl.0 / base.0,
        "whole_face_ms_per_frame": whole, "paper_muscles_ms_per_frame": lower,
        "whole_face_over_paper": whole / lower,
    });
    if c.json {
        println!("{out}");
    } else {
        println!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
    }
    Ok(())
}

/// `study-dt`.
pub fn study_dt(c: &Common) -> Result<(), Fail> {
    let rows = study(&load_config(c)?).map_err(core)?;
    if c.json {
        return print_json(&rows);
    }
    println!("| substeps | h (ms) | max dev (mm) | rms dev (mm) | ms/frame |");
    for r in rows {
        println!("| {} | {:.2} | {:.4} | {:.4} | {:.2} |", r.0, r.1, r.2, r.3, r.4);
    }
    Ok(())
}

/// `bench-inversion`: Experiment 1 with each solver, and the forward cost of one frame (of the paper's
/// model, the one Experiment 1 runs on) measured in the same run.
pub fn inversion() -> Result<(), Fail> {
    let fwd = bench_forward(&ModelConfig::with_muscles(facedyn_core::MuscleSet::Paper), 120).map_err(core)?.0;
    let mut out = serde_json::Map::new();
    for (name, solver) in [("gauss-newton", Solver::GaussNewton), ("powell", Solver::Powell)] {
        let t0 = Instant::now();
        let r = facedyn_core::experiment::experiment1(&InversionOptions::new(solver, Constraint::Bounds)).map_err(core)?;
        let ms = t0.elapsed().as_secs_f64() * 1e3 / r.frames.max(1) as f64;
        out.insert(name.into(), serde_json::json!({
            "constraint": "bounds", "frames": r.frames, "evals_per_frame": r.evals_per_frame,
            "ms_per_frame": ms, "over_forward": ms / fwd, "rms_median_mm": r.table3.median,
            "rho_tracked": r.table2.mean_tracked, "rho_held_out": r.table2.mean_held_out, "stopped": r.stopped,
        }));
    }
    out.insert("forward_ms_per_frame".into(), serde_json::json!(fwd));
    print_json(&serde_json::Value::Object(out))
}

/// Height below which the benchmark refines the mesh to get about twice the nodes (chosen so that
/// the refined mesh has 1.9–2.1× the default's nodes; printed as `node_ratio`).
pub const DOUBLE_NODES_Y: f64 = -0.02;

fn bench_forward(cfg: &ModelConfig, frames: usize) -> Result<(f64, usize), CoreError> {
    let mut face = Face::new(cfg)?;
    let (cmds, jaws) = facedyn_core::probe::random_drive(frames, 7, face.model.jaw.range[1], face.model.nc());
    // warm-up (caches, branch predictors), then time every frame from rest
    for k in 0..frames.min(20) {
        face.step_frame(&cmds[k], jaws[k])?;
    }
    face.reset();
    let mut times = Vec::with_capacity(frames);
    for k in 0..frames {
        let t0 = Instant::now();
        face.step_frame(&cmds[k], jaws[k])?;
        times.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    Ok((times[times.len() / 2], face.model.rest.len()))
}

fn study(base: &ModelConfig) -> Result<Vec<(u32, f64, f64, f64, f64)>, CoreError> {
    let drive = |substeps: u32| -> Result<(Vec<Vec<glam::DVec3>>, f64), CoreError> {
        let mut cfg = base.clone();
        cfg.integrator.substeps_per_frame = substeps;
        let mut face = Face::new(&cfg)?;
        let mut traj = Vec::new();
        let t0 = Instant::now();
        for k in 0..120 {
            let on = if k < 60 { 1.0 } else { 0.0 };
            // jaw: opens to 10° over 0.5 s, holds, closes over 0.5 s
            let ramp = (k as f64 / 30.0).min(1.0).min(((120 - k) as f64 / 30.0).max(0.0));
            let jaw = 10f64.to_radians() * ramp;
            face.step_frame(&vec![on; face.model.nc()], jaw)?;
            traj.push(face.state.x[..face.model.n_mobile()].to_vec());
        }
        Ok((traj, t0.elapsed().as_secs_f64() * 1e3 / 120.0))
    };
    let (reference, _) = drive(96)?;
    let mut rows = Vec::new();
    for s in [2u32, 3, 4, 6, 8, 12, 24] {
        let (t, ms) = drive(s)?;
        let mut max: f64 = 0.0;
        let mut sq = 0.0;
        let mut n = 0.0;
        for (fr, rf) in t.iter().zip(&reference) {
            for (p, q) in fr.iter().zip(rf) {
                let d = (*p - *q).length() * 1000.0;
                max = max.max(d);
                sq += d * d;
                n += 1.0;
            }
        }
        rows.push((s, 1000.0 / 60.0 / s as f64, max, (sq / n).sqrt(), ms));
    }
    Ok(rows)
}

