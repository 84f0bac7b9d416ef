//! The benchmarks and studies: forward speed, the integrator's step study, the inversion per solver.

use super::{core, load_config, print_json, Fail};
use crate::args::Common;
use facedyn_core::inversion::track::{Constraint, InversionOptions, Solver};
use facedyn_core::physics::config::ModelConfig;
use facedyn_core::{CoreError, Face};
use std::time::Instant;

/// `bench-forward`.
pub fn forward(c: &Common, frames: usize) -> Result<(), Fail> {
    let cfg = load_config(c)?;
    let base = bench_forward(&cfg, frames).map_err(core)?;
    let mut c2 = load_config(c)?;
    c2.mesh.refine_below_y_m = Some(DOUBLE_NODES_Y);
    let dbl = bench_forward(&c2, frames).map_err(core)?;
    // the whole face against the paper's muscles on the same tissue, measured in the same run
    let (mut face, mut paper) = (load_config(c)?, load_config(c)?);
    face.set_muscles(facedyn_core::MuscleSet::Face);
    paper.set_muscles(facedyn_core::MuscleSet::Paper);
    let (whole, lower) =
        (bench_forward(&face, frames).map_err(core)?.0, bench_forward(&paper, frames).map_err(core)?.0);
    // one core: the same frames on a thread outside rayon's pool, where the force pass's two parts run
    // one after the other, as in the wasm module (physics/force_pass.rs, `join2`)
    let one_core = on_one_core(|| bench_forward(&cfg, frames).map_err(core))?.0;
    let model = facedyn_core::Model::new(&cfg).map_err(core)?;
    let t0 = Instant::now();
    let profile = facedyn_core::physics::probe::profile_forward(&model, frames, || t0.elapsed().as_secs_f64() * 1e3)
        .map_err(core)?;
    let out = serde_json::json!({
        "native_ms_per_frame": base.0, "nodes": base.1,
        "native_ms_per_frame_2x": dbl.0, "nodes_2x": dbl.1,
        "node_ratio": dbl.1 as f64 / base.1 as f64,
        "scaling_2x_nodes": dbl.0 / base.0,
        "whole_face_ms_per_frame": whole, "paper_muscles_ms_per_frame": lower,
        "whole_face_over_paper": whole / lower,
        "one_core_ms_per_frame": one_core, "profile": profile,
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
/// model, the one Experiment 1 runs on) measured in the same run — on the CLI's pool (the force pass's
/// two parts at once) and, for Gauss-Newton, on one core too (a thread outside the pool, the parts one
/// after the other, as in the wasm module: what the wasm figures compare with).
pub fn inversion() -> Result<(), Fail> {
    let paper = ModelConfig::with_muscles(facedyn_core::MuscleSet::Paper);
    let fwd = bench_forward(&paper, 120).map_err(core)?.0;
    let fwd_one_core = on_one_core(|| bench_forward(&paper, 120).map_err(core))?.0;
    let mut out = serde_json::Map::new();
    for (name, solver) in [("gauss-newton", Solver::GaussNewton), ("powell", Solver::Powell)] {
        let opt = InversionOptions::new(solver, Constraint::Bounds);
        // the inversion alone (what over_forward compares): the study's frame loop on Experiment 1's
        // targets, without building the model, synthesising the recording or replaying for the tables.
        // Powell (~1,000 evaluations a frame) is timed on the whole experiment instead, which it
        // dominates (the rest is < 0.1 % of it): one run of it, not two, keeps the benchmark short
        let (ms_loop, ms_one_core) = if solver == Solver::Powell {
            (None, None)
        } else {
            (Some(experiment1_loop_ms(&paper, &opt)?), Some(on_one_core(|| experiment1_loop_ms(&paper, &opt))?))
        };
        let t0 = Instant::now();
        let r = facedyn_core::experiment::experiment1(&opt).map_err(core)?;
        let ms_all = t0.elapsed().as_secs_f64() * 1e3 / r.frames.max(1) as f64;
        let ms = ms_loop.unwrap_or(ms_all);
        out.insert(name.into(), serde_json::json!({
            "constraint": "bounds", "frames": r.frames, "evals_per_frame": r.evals_per_frame,
            "ms_per_frame": ms, "over_forward": ms / fwd, "experiment_ms_per_frame": ms_all, "rms_median_mm": r.table3.median,
            "rho_tracked": r.table2.mean_tracked, "rho_held_out": r.table2.mean_held_out, "stopped": r.stopped,
            "one_core_ms_per_frame": ms_one_core, "one_core_over_forward": ms_one_core.map(|m| m / fwd_one_core),
        }));
    }
    out.insert("forward_ms_per_frame".into(), serde_json::json!(fwd));
    out.insert("forward_one_core_ms_per_frame".into(), serde_json::json!(fwd_one_core));
    print_json(&serde_json::Value::Object(out))
}

/// Experiment 1's frame loop (the study's, on its targets) with `opt`: ms per data frame.
fn experiment1_loop_ms(paper: &ModelConfig, opt: &InversionOptions) -> Result<f64, Fail> {
    let mut study = facedyn_core::Study::new(paper).map_err(core)?;
    study.load_experiment1().map_err(core)?;
    study.start_inversion(opt).map_err(core)?;
    let t0 = Instant::now();
    study.run(&mut |_| true).map_err(core)?;
    Ok(t0.elapsed().as_secs_f64() * 1e3 / study.commands().len().max(1) as f64)
}

/// `f` on a thread outside rayon's pool: one core (physics/force_pass.rs, `join2`).
fn on_one_core<T: Send>(f: impl FnOnce() -> Result<T, Fail> + Send) -> Result<T, Fail> {
    std::thread::scope(|s| s.spawn(f).join()).map_err(|_| "a one-core benchmark's thread panicked".to_string())?
}

/// `bench-parallel`: the recording inverted sequentially, then in `segments` segments at once (one
/// thread each), on the default preparation and options. Reports the speed ratio and, per frame, the
/// RMS over the tracked and held-out nodes between the stitched commands' replay and the sequential
/// run; as the yardstick, the same figure for the sequential run resumed at the first segment boundary
/// (its Jacobian recomputed there, nothing else changed), over the next segment's length.
pub fn parallel(c: &Common, r: &crate::args::ReadArgs, segments: usize, overlap: usize) -> Result<(), Fail> {
    use facedyn_core::inversion::{segments as seg, track};
    let (mut study, _) = super::study_with(c, r)?;
    study.prepare(&Default::default()).map_err(core)?;
    let opt = InversionOptions::default();
    let k = if segments == 0 { std::thread::available_parallelism().map_or(1, |n| n.get()) } else { segments };
    let frames = study.frames();
    let nodes: Vec<u32> = study.tracked().iter().chain(study.held_out()).map(|p| p.1).collect();
    let tracked: Vec<(usize, u32)> = study.tracked().to_vec();
    let targets: Vec<Vec<glam::DVec3>> =
        study.targets().iter().map(|f| tracked.iter().map(|&(m, _)| f[m]).collect()).collect();
    let fit = |states: &[Vec<glam::DVec3>]| -> Vec<f64> {
        states
            .iter()
            .zip(&targets)
            .map(|(s, t)| {
                let d: Vec<f64> = t
                    .iter()
                    .enumerate()
                    .filter(|(_, m)| m.is_finite())
                    .map(|(i, m)| (s[i] - *m).length_squared())
                    .collect();
                (d.iter().sum::<f64>() / d.len().max(1) as f64).sqrt() * 1e3
            })
            .collect()
    };
    let rms_between = |a: &[glam::DVec3], b: &[glam::DVec3]| {
        (a.iter().zip(b).map(|(p, q)| (*p - *q).length_squared()).sum::<f64>() / a.len().max(1) as f64).sqrt() * 1e3
    };
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
    };

    study.start_inversion(&opt).map_err(core)?;
    let t0 = Instant::now();
    study.run(&mut |_| true).map_err(core)?;
    let t_seq = t0.elapsed().as_secs_f64();
    let seq_cmds = study.commands().to_vec();
    let jaw = study.jaw().to_vec();
    let model = study.model();
    let seq_states = track::replay_nodes(model, &model.rest_state(), &seq_cmds, &jaw, &nodes).map_err(core)?;

    study.start_inversion(&opt).map_err(core)?;
    let t0 = Instant::now();
    study.run_segments(&opt, k, overlap, &|_| true).map_err(core)?;
    let t_par = t0.elapsed().as_secs_f64();
    let par_cmds = study.commands().to_vec();
    let ev_par = study.evaluate().map_err(core)?;
    let model = study.model();
    let par_states = track::replay_nodes(model, &model.rest_state(), &par_cmds, &jaw, &nodes).map_err(core)?;
    let plan = seg::plan(frames, k, overlap).map_err(core)?;
    let nt = tracked.len();
    // over the frames after the first boundary (the first segment is the sequential run itself)
    let from = plan.get(1).map_or(frames, |s| s.start);
    let diff: Vec<f64> = seq_states[from..].iter().zip(&par_states[from..]).map(|(a, b)| rms_between(a, b)).collect();
    let (fit_seq, fit_par) = (
        fit(&seq_states.iter().map(|s| s[..nt].to_vec()).collect::<Vec<_>>()),
        fit(&par_states.iter().map(|s| s[..nt].to_vec()).collect::<Vec<_>>()),
    );
    let dfit: Vec<f64> = fit_seq[from..].iter().zip(&fit_par[from..]).map(|(a, b)| (a - b).abs()).collect();
    // the yardstick: the sequential run resumed at the first boundary
    let yard = plan
        .get(1)
        .map(|s| -> Result<(f64, f64), Fail> {
            let end = (s.start + (s.end - s.start)).min(frames);
            let mut inv = track::Inversion::resume(
                model,
                &model.rest_state(),
                &tracked.iter().map(|p| p.1).collect::<Vec<_>>(),
                &opt,
                &seq_cmds[..s.start],
                &targets[..s.start],
                &jaw,
            )
            .map_err(core)?;
            for f in s.start..end {
                inv.solve_frame(model, &targets[f], jaw[f]).map_err(core)?;
            }
            let st =
                track::replay_nodes(model, &model.rest_state(), &inv.result.commands, &jaw, &nodes).map_err(core)?;
            let d: Vec<f64> =
                (s.start..inv.result.commands.len()).map(|f| rms_between(&st[f], &seq_states[f])).collect();
            Ok((d.iter().copied().fold(0.0, f64::max), median(d)))
        })
        .transpose()?;
    let out = serde_json::json!({
        "file": r.file.display().to_string(), "frames": frames, "segments": plan.len(), "workers": plan.len(), "overlap_frames": overlap,
        "seconds_sequential": t_seq, "seconds_parallel": t_par, "over_sequential": t_par / t_seq,
        "frames_per_second": frames as f64 / t_par, "frames_per_second_sequential": frames as f64 / t_seq,
        "max_rms_difference_mm": diff.iter().copied().fold(0.0, f64::max), "median_rms_difference_mm": median(diff.clone()),
        "resumed_max_rms_difference_mm": yard.map(|y| y.0), "resumed_median_rms_difference_mm": yard.map(|y| y.1),
        "fit_rms_median_mm": {"sequential": median(fit_seq.clone()), "parallel": median(fit_par.clone())},
        "fit_difference_mm": {"mean": dfit.iter().sum::<f64>() / dfit.len().max(1) as f64, "max": dfit.iter().copied().fold(0.0, f64::max)},
        "mean_rho_tracked_parallel": ev_par.mean_rho_tracked,
    });
    print_json(&out)
}

/// Height below which the benchmark refines the mesh to get about twice the nodes (chosen so that
/// the refined mesh has 1.9–2.1× the default's nodes; printed as `node_ratio`).
pub const DOUBLE_NODES_Y: f64 = -0.02;

fn bench_forward(cfg: &ModelConfig, frames: usize) -> Result<(f64, usize), CoreError> {
    let mut face = Face::new(cfg)?;
    let (cmds, jaws) = facedyn_core::physics::probe::random_drive(frames, 7, face.model.jaw.range[1], face.model.nc());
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
