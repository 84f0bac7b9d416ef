//! `facedyn`: the command-line face of the core, for batch work and benchmarks.
//!
//! Subcommands: `info`, `anatomy`, `simulate`, `bench-forward`, `study-dt`. Each prints text, or one
//! JSON object with `--json`. Errors go to stderr with exit code 2.

use facedyn_core::config::ModelConfig;
use facedyn_core::{CoreError, Face, NC};
use std::process::ExitCode;
use std::time::Instant;

const USAGE: &str = "usage: facedyn <command> [options]
commands:
  info [--json] [--config FILE]          model counts and settings
  anatomy [--json] [--config FILE]       landmark motion (mm) per control at full activation
  simulate --frames N [--seed S] [--json] random commands and jaw; prints a checksum and sample positions
  bench-forward [--frames N] [--json]     median ms per 60 Hz frame, default and ~2x-node meshes
                                          (the 2x mesh is {\"mesh\":{\"refine_below_y_m\":-0.02}})
  experiment1 [--solver powell|gauss-newton] [--constraint none|positive|bounds] [--w-size W] [--w-change W] [--json]
                                          PM Experiment 1: Tables I-III beside the paper's
  bench-inversion                         Experiment 1 per solver: evals, ms per frame, over_forward (JSON)
  import FILE [--format auto|trc] [--json] marker file summary (TRC so far)
  study-dt [--json] [--config FILE]       integrator step study (deviation from a 96-substep reference)";

struct Args {
    rest: Vec<String>,
}
impl Args {
    fn flag(&self, name: &str) -> bool {
        self.rest.iter().any(|a| a == name)
    }
    fn value(&self, name: &str) -> Option<String> {
        self.rest.iter().position(|a| a == name).and_then(|i| self.rest.get(i + 1).cloned())
    }
    fn number(&self, name: &str, default: f64) -> Result<f64, String> {
        match self.value(name) {
            None => Ok(default),
            Some(v) => v.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| format!("{name}: not a number: {v}")),
        }
    }
}

fn load_config(a: &Args) -> Result<ModelConfig, String> {
    match a.value("--config") {
        None => Ok(ModelConfig::default()),
        Some(p) => {
            let text = std::fs::read_to_string(&p).map_err(|e| format!("{p}: {e}"))?;
            ModelConfig::from_json(&text).map_err(|e| format!("{p}: {e}"))
        }
    }
}

fn core(e: CoreError) -> String {
    e.to_string()
}

fn run() -> Result<(), String> {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let Some(cmd) = argv.first().cloned() else { return Err(USAGE.into()) };
    let a = Args { rest: argv[1..].to_vec() };
    let json = a.flag("--json");
    match cmd.as_str() {
        "info" => {
            let face = Face::new(&load_config(&a)?).map_err(core)?;
            let info = face.model.info();
            if json {
                println!("{}", serde_json::to_string(&info).map_err(|e| e.to_string())?);
            } else {
                println!("nodes {} ({} per layer, {} mobile), springs {}, prisms {}, muscles {}, controls {}", info.nodes, info.nodes_per_layer, info.mobile_nodes, info.springs, info.prisms, info.muscles, info.controls);
                println!("dt {:.3} ms, {} substeps per frame at {} Hz; factor nnz {}", info.dt_s * 1e3, info.substeps_per_frame, info.frame_rate_hz, info.factor_nnz);
            }
        }
        "anatomy" => {
            let probes = facedyn_core::probe::anatomy(&load_config(&a)?).map_err(core)?;
            if json {
                println!("{}", serde_json::to_string(&probes).map_err(|e| e.to_string())?);
            } else {
                for p in &probes {
                    println!("{:8} max {:5.1} mm", p.name, p.max_mm);
                    for (n, _, d) in &p.landmarks {
                        println!("    {:12} dx {:6.2} dy {:6.2} dz {:6.2}", n, d[0], d[1], d[2]);
                    }
                }
            }
        }
        "simulate" => {
            let frames = a.number("--frames", 60.0)? as usize;
            let seed = a.number("--seed", 1.0)? as u64;
            let mut face = Face::new(&load_config(&a)?).map_err(core)?;
            let (cmds, jaws) = facedyn_core::probe::random_drive(frames, seed, face.model.jaw.range[1]);
            for k in 0..frames {
                face.step_frame(&cmds[k], jaws[k]).map_err(core)?;
            }
            let ns = face.model.ns;
            let pos: Vec<[f64; 3]> = face.state.x[..ns].iter().map(|p| p.to_array()).collect();
            let sum: f64 = pos.iter().map(|p| p[0] + p[1] + p[2]).sum();
            if json {
                println!("{}", serde_json::json!({"frames": frames, "seed": seed, "checksum": sum, "epidermis": pos}));
            } else {
                println!("frames {frames} seed {seed} checksum {sum:.15e}");
            }
        }
        "bench-forward" => {
            let frames = a.number("--frames", 120.0)? as usize;
            let base = bench_forward(&ModelConfig::default(), frames).map_err(core)?;
            let mut c2 = ModelConfig::default();
            c2.mesh.refine_below_y_m = Some(DOUBLE_NODES_Y);
            let dbl = bench_forward(&c2, frames).map_err(core)?;
            let out = serde_json::json!({
                "native_ms_per_frame": base.0, "nodes": base.1,
                "native_ms_per_frame_2x": dbl.0, "nodes_2x": dbl.1,
                "node_ratio": dbl.1 as f64 / base.1 as f64,
                "scaling_2x_nodes": dbl.0 / base.0,
            });
            if json {
                println!("{out}");
            } else {
                println!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
            }
        }
        "study-dt" => {
            let rows = study_dt(&load_config(&a)?).map_err(core)?;
            if json {
                println!("{}", serde_json::to_string(&rows).map_err(|e| e.to_string())?);
            } else {
                println!("| substeps | h (ms) | max dev (mm) | rms dev (mm) | ms/frame |");
                for r in rows {
                    println!("| {} | {:.2} | {:.4} | {:.4} | {:.2} |", r.0, r.1, r.2, r.3, r.4);
                }
            }
        }
        "experiment1" => {
            use facedyn_core::inversion::track::{Constraint, InversionOptions, Solver};
            let solver = match a.value("--solver").as_deref() {
                None | Some("gauss-newton") => Solver::GaussNewton,
                Some("powell") => Solver::Powell,
                Some(o) => return Err(format!("--solver: expected powell or gauss-newton, got `{o}`")),
            };
            let constraint = match a.value("--constraint").as_deref() {
                None => if solver == Solver::Powell { Constraint::None } else { Constraint::Bounds },
                Some("none") => Constraint::None,
                Some("positive") => Constraint::Positive,
                Some("bounds") => Constraint::Bounds,
                Some(o) => return Err(format!("--constraint: expected none, positive or bounds, got `{o}`")),
            };
            let mut opt = InversionOptions::new(solver, constraint);
            opt.w_size = a.number("--w-size", 0.0)?;
            opt.w_change = a.number("--w-change", 0.0)?;
            opt.powell_ftol = a.number("--ftol", opt.powell_ftol)?;
            opt.powell_line_tol = a.number("--line-tol", opt.powell_line_tol)?;
            if let Some(m) = a.value("--max-evals") {
                opt.max_evals_per_frame = m.parse().map_err(|_| format!("--max-evals: not a count: {m}"))?;
            }
            if opt.w_size < 0.0 || opt.w_change < 0.0 {
                return Err("--w-size and --w-change must be >= 0".into());
            }
            let t0 = Instant::now();
            let frames = a.number("--frames", 36.0)?;
            if !(3.0..=36.0).contains(&frames) {
                return Err("--frames: 3 to 36".into());
            }
            let r = facedyn_core::experiment::experiment1_frames(&opt, frames as usize).map_err(core)?;
            let seconds = t0.elapsed().as_secs_f64();
            if json {
                let mut v = serde_json::to_value(&r).map_err(|e| e.to_string())?;
                v["seconds"] = serde_json::json!(seconds);
                println!("{v}");
            } else {
                println!("Experiment 1 ({:?}, constraint {:?}): {} frames, {:.1} evaluations per frame, {:.2} s", solver, constraint, r.frames, r.evals_per_frame, seconds);
                if let Some(s) = &r.stopped {
                    println!("  stopped: {s}");
                }
                println!("Table I  Pearson r, synthetic vs inverted commands (paper)");
                for row in &r.table1 {
                    println!("  {:8} {:6.3}  ({:5.2})", row.control, row.r, row.paper);
                }
                println!("Table II 3-D correlation of the replay: tracked mean {:.3} (paper 0.895), held-out mean {:.3} (paper 0.851)", r.table2.mean_used, r.table2.mean_unused);
                for (id, rho) in &r.table2.used {
                    print!(" {id}:{rho:.3}");
                }
                println!("  | held out:");
                for (id, rho) in &r.table2.unused {
                    print!(" {id}:{rho:.3}");
                }
                println!();
                let t = &r.table3;
                println!("Table III RMS (mm): min {:.4} q1 {:.4} median {:.4} q3 {:.4} max {:.4}; movement {:.3}", t.min, t.q1, t.median, t.q3, t.max, t.movement);
                println!("          paper: median 0.293 (positive 0.339), max 0.490 (0.663), movement 2.024");
            }
        }
        "bench-inversion" => {
            // Experiment 1 with each solver, and the forward cost of one frame measured in the same run
            use facedyn_core::inversion::track::{Constraint, InversionOptions, Solver};
            let fwd = bench_forward(&ModelConfig::default(), 120).map_err(core)?.0;
            let mut out = serde_json::Map::new();
            for (name, solver, constraint) in [("gauss-newton", Solver::GaussNewton, Constraint::Bounds), ("powell", Solver::Powell, Constraint::Bounds)] {
                let t0 = Instant::now();
                let r = facedyn_core::experiment::experiment1(&InversionOptions::new(solver, constraint)).map_err(core)?;
                let ms = t0.elapsed().as_secs_f64() * 1e3 / r.frames.max(1) as f64;
                out.insert(name.into(), serde_json::json!({
                    "constraint": "bounds", "frames": r.frames, "evals_per_frame": r.evals_per_frame,
                    "ms_per_frame": ms, "over_forward": ms / fwd, "rms_median_mm": r.table3.median,
                    "rho_used": r.table2.mean_used, "rho_unused": r.table2.mean_unused, "stopped": r.stopped,
                }));
            }
            out.insert("forward_ms_per_frame".into(), serde_json::json!(fwd));
            println!("{}", serde_json::Value::Object(out));
        }
        "import" => {
            let Some(path) = a.rest.first().filter(|p| !p.starts_with("--")).cloned() else {
                return Err("import: give a file: facedyn import FILE [--format auto|trc] [--json]".into());
            };
            let bytes = std::fs::read(&path).map_err(|e| format!("{path}: {e}"))?;
            if bytes.is_empty() {
                return Err(format!("{path}: the file is empty (0 bytes)"));
            }
            let format = a.value("--format").unwrap_or_else(|| "auto".into());
            let is_trc = match format.as_str() {
                "trc" => true,
                "auto" => bytes.starts_with(b"PathFileType") || bytes.get(..200).is_some_and(|h| String::from_utf8_lossy(h).trim_start().starts_with("PathFileType")),
                "c3d" | "ndi" | "csv" => return Err(format!("{path}: the {format} importer is not written yet (issue #4); TRC is supported")),
                o => return Err(format!("--format: expected auto, trc, c3d, ndi or csv, got `{o}`")),
            };
            if !is_trc {
                return Err(format!("{path}: not recognised as TRC (it does not start with `PathFileType`); C3D, NDI and CSV importers are not written yet (issue #4)"));
            }
            let text = String::from_utf8(bytes).map_err(|e| format!("{path}: not UTF-8 text at byte {}", e.utf8_error().valid_up_to()))?;
            let t = facedyn_core::io::trc::read(&text).map_err(|e| format!("{path}: {e}"))?;
            let out = serde_json::json!({"format": "trc", "markers": t.markers(), "frames": t.frames(), "rate_hz": t.rate_hz,
                "units": t.units.as_str(), "missing_samples": t.missing_samples(), "names": t.names, "warnings": t.warnings});
            if json {
                println!("{out}");
            } else {
                println!("{path}: TRC, {} markers, {} frames at {} Hz, {}, {} missing samples", t.markers(), t.frames(), t.rate_hz, t.units.as_str(), t.missing_samples());
                for w in &t.warnings {
                    println!("  warning: {w}");
                }
            }
        }
        "help" | "--help" | "-h" => println!("{USAGE}"),
        other => return Err(format!("unknown command `{other}`\n{USAGE}")),
    }
    Ok(())
}

/// Height below which the benchmark refines the mesh to get about twice the nodes (chosen so that
/// the refined mesh has 1.9–2.1× the default's nodes; printed as `node_ratio`).
pub const DOUBLE_NODES_Y: f64 = -0.02;

fn bench_forward(cfg: &ModelConfig, frames: usize) -> Result<(f64, usize), CoreError> {
    let mut face = Face::new(cfg)?;
    let (cmds, jaws) = facedyn_core::probe::random_drive(frames, 7, face.model.jaw.range[1]);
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

fn study_dt(base: &ModelConfig) -> Result<Vec<(u32, f64, f64, f64, f64)>, CoreError> {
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
            face.step_frame(&[on; NC], jaw)?;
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

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("facedyn: {e}");
            ExitCode::from(2)
        }
    }
}
