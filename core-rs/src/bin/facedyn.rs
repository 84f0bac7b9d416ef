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
  import FILE [--format auto|c3d|trc|ndi|ndi-float|csv] [--rate HZ] [--json]
                                          marker file summary (format sniffed from the content)
  prepare FILE [--head A,B,C] [--jaw A,B] [--held-out A,B] [--track A:node,B:node] [--rate HZ]
          [--fill-gaps N] [--lowpass HZ] [--frames FIRST:LAST] [--amplitude X] [--time-scale X]
          [--options FILE.json] [--out FILE.csv] [--json]
                                          head motion, gaps, resampling, registration, correspondences
  invert FILE [prepare options] [--solver S] [--constraint C] [--w-size W] [--w-change W] [--json]
                                          prepare, invert every frame, replay, per-marker correlations
  emg EMG.csv [--emg-rate HZ] [--cutoff HZ] [--markers FILE [prepare options]] [--json]
                                          EMG → commands (rectify, low-pass, resample); forward; Table IV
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

fn read_marker_file(a: &Args, cmd: &str) -> Result<(String, facedyn_core::io::Format, facedyn_core::io::Trajectory), String> {
    let Some(path) = a.rest.first().filter(|p| !p.starts_with("--")).cloned() else {
        return Err(format!("{cmd}: give a file: facedyn {cmd} FILE [options]"));
    };
    let bytes = std::fs::read(&path).map_err(|e| format!("{path}: {e}"))?;
    let format = facedyn_core::io::Format::parse(&a.value("--format").unwrap_or_else(|| "auto".into())).map_err(|e| format!("--format: {e}"))?;
    let csv = facedyn_core::io::csv::CsvOptions { rate_hz: a.value("--file-rate").map(|v| v.parse::<f64>().map_err(|_| format!("--file-rate: not a number: {v}"))).transpose()?, units: None };
    let (f, t) = facedyn_core::io::read_bytes(&bytes, format, &csv).map_err(|e| format!("{path}: {e}"))?;
    Ok((path, f, t))
}

fn names(a: &Args, flag: &str) -> Vec<String> {
    a.value(flag).map(|v| v.split(',').map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect()).unwrap_or_default()
}

fn prepare_options(a: &Args) -> Result<facedyn_core::io::prepare::PrepareOptions, String> {
    let mut o: facedyn_core::io::prepare::PrepareOptions = match a.value("--options") {
        Some(p) => {
            let text = std::fs::read_to_string(&p).map_err(|e| format!("{p}: {e}"))?;
            let de = &mut serde_json::Deserializer::from_str(&text);
            serde_path_to_error::deserialize(de).map_err(|e| format!("{p}: at `{}`: {}", e.path(), e.inner()))?
        }
        None => Default::default(),
    };
    for (flag, field) in [("--head", &mut o.head), ("--jaw", &mut o.jaw), ("--held-out", &mut o.held_out)] {
        let v = names(a, flag);
        if !v.is_empty() {
            *field = v;
        }
    }
    for pair in names(a, "--track") {
        let (m, n) = pair.rsplit_once(':').ok_or_else(|| format!("--track: `{pair}` should be MARKER:NODE"))?;
        let node: u32 = n.parse().map_err(|_| format!("--track: node `{n}` is not a whole number"))?;
        o.correspondences.push((m.to_string(), node));
    }
    if let Some(v) = a.value("--rate") {
        o.rate_hz = Some(v.parse().map_err(|_| format!("--rate: not a number: {v}"))?);
    }
    if let Some(v) = a.value("--fill-gaps") {
        o.fill_gaps = v.parse().map_err(|_| format!("--fill-gaps: not a whole number: {v}"))?;
    }
    if let Some(v) = a.value("--lowpass") {
        o.lowpass_hz = Some(v.parse().map_err(|_| format!("--lowpass: not a number: {v}"))?);
    }
    if let Some(v) = a.value("--frames") {
        let (x, y) = v.split_once(':').ok_or_else(|| format!("--frames: `{v}` should be FIRST:LAST"))?;
        let p = |s: &str| s.parse::<usize>().map_err(|_| format!("--frames: `{s}` is not a whole number"));
        o.frame_range = Some([p(x)?, p(y)?]);
    }
    o.amplitude = a.number("--amplitude", o.amplitude)?;
    o.time_scale = a.number("--time-scale", o.time_scale)?;
    Ok(o)
}

fn parse_solver(a: &Args) -> Result<facedyn_core::inversion::track::Solver, String> {
    use facedyn_core::inversion::track::Solver;
    match a.value("--solver").as_deref() {
        None | Some("gauss-newton") | Some("gn") => Ok(Solver::GaussNewton),
        Some("powell") => Ok(Solver::Powell),
        Some(o) => Err(format!("--solver: expected powell or gauss-newton, got `{o}`")),
    }
}

fn parse_constraint(a: &Args, default: facedyn_core::inversion::track::Constraint) -> Result<facedyn_core::inversion::track::Constraint, String> {
    use facedyn_core::inversion::track::Constraint;
    match a.value("--constraint").as_deref() {
        None => Ok(default),
        Some("bounds") => Ok(Constraint::Bounds),
        Some("positive") => Ok(Constraint::Positive),
        Some("none") => Ok(Constraint::None),
        Some(o) => Err(format!("--constraint: expected none, positive or bounds, got `{o}`")),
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
            let solver = parse_solver(&a)?;
            let constraint = parse_constraint(&a, if solver == Solver::Powell { Constraint::None } else { Constraint::Bounds })?;
            let mut opt = InversionOptions::new(solver, constraint);
            opt.w_size = a.number("--w-size", 0.0)?;
            opt.w_change = a.number("--w-change", 0.0)?;
            opt.powell_ftol = a.number("--ftol", opt.powell_ftol)?;
            opt.powell_line_tol = a.number("--line-tol", opt.powell_line_tol)?;
            opt.tol_rms_mm = a.number("--tol-rms", opt.tol_rms_mm)?;
            opt.broyden_on_reject = !a.flag("--no-broyden-on-reject");
            opt.rejects_before_refresh = a.number("--rejects", opt.rejects_before_refresh as f64)? as usize;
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
            let (path, fmt, t) = read_marker_file(&a, "import")?;
            let out = facedyn_core::io::summary_json(fmt, &t);
            if json {
                println!("{out}");
            } else {
                println!("{path}: {}, {} markers, {} frames at {} Hz, {}, {} missing samples", fmt.as_str(), t.markers(), t.frames(), t.rate_hz, t.units.as_str(), t.missing_samples());
                for w in &t.warnings {
                    println!("  warning: {w}");
                }
            }
        }
        "prepare" => {
            let (path, _fmt, t) = read_marker_file(&a, "prepare")?;
            let opts = prepare_options(&a)?;
            let face = Face::new(&load_config(&a)?).map_err(core)?;
            let p = facedyn_core::io::prepare::prepare(&t, &face.model, &opts).map_err(|e| format!("{path}: {e}"))?;
            if let Some(out) = a.value("--out") {
                let tr = facedyn_core::io::Trajectory { names: p.names.clone(), rate_hz: p.rate_hz, units: facedyn_core::io::Units::Mm, data: p.data.iter().map(|v| v * 1e3).collect(), warnings: vec![] };
                std::fs::write(&out, facedyn_core::io::csv::write(&tr)).map_err(|e| format!("{out}: {e}"))?;
            }
            let v = p.report_json();
            if json {
                println!("{v}");
            } else {
                println!("{path}: {} markers, {} frames at {} Hz after preparation", p.names.len(), p.frames, p.rate_hz);
                for s in &p.steps {
                    println!("  {s}");
                }
                if !p.head_residual_mm.is_empty() {
                    let h = &p.head_residual;
                    println!("  head-fit residual (mm): min {:.3}, median {:.3}, p95 {:.3}, max {:.3}", h.min, h.median, h.p95, h.max);
                }
                println!("  gaps: {}", p.gaps.len());
                for g in p.gaps.iter().take(20) {
                    println!("    {} from frame {} for {} frames{}", g.marker, g.first, g.length, if g.filled { " (filled)" } else { "" });
                }
                for c in &p.correspondences {
                    println!("  {:<16} node {:>3}  {:>6.2} mm  {:?}", c.name, c.node, c.distance_mm, c.role);
                }
                for w in &p.warnings {
                    println!("  warning: {w}");
                }
            }
        }
        "invert" => {
            use facedyn_core::inversion::track::{invert, InversionOptions, Targets};
            use facedyn_core::io::prepare::Role;
            let (path, _fmt, t) = read_marker_file(&a, "invert")?;
            let opts = prepare_options(&a)?;
            let face = Face::new(&load_config(&a)?).map_err(core)?;
            let model = &face.model;
            let p = facedyn_core::io::prepare::prepare(&t, model, &opts).map_err(|e| format!("{path}: {e}"))?;
            let solver = parse_solver(&a)?;
            let constraint = parse_constraint(&a, facedyn_core::inversion::track::Constraint::Bounds)?;
            let mut io = InversionOptions::new(solver, constraint);
            io.w_size = a.number("--w-size", 0.0)?;
            io.w_change = a.number("--w-change", 0.0)?;
            let tracked = p.pairs(Role::Tracked);
            let held = p.pairs(Role::HeldOut);
            let traj: Vec<Vec<glam::DVec3>> = (0..p.frames).map(|f| p.frame(f)).collect();
            let pos = facedyn_core::pipeline::targets(&traj, &tracked);
            let nodes: Vec<u32> = tracked.iter().map(|c| c.1).collect();
            let t0 = Instant::now();
            let r = invert(model, &model.rest_state(), &Targets { nodes: &nodes, positions: &pos, jaw: &p.jaw }, &io, &mut |rep| {
                if !json && (rep.frame + 1) % 50 == 0 {
                    eprintln!("  frame {} RMS {:.3} mm, {} evals", rep.frame + 1, rep.rms_mm, rep.evals);
                }
                true
            })
            .map_err(core)?;
            let secs = t0.elapsed().as_secs_f64();
            let rms: Vec<f64> = r.reports.iter().map(|x| x.rms_mm).collect();
            let ev = facedyn_core::pipeline::evaluate(model, &traj, &p.names, &p.jaw, &r.commands, &rms, &tracked, &held).map_err(core)?;
            let n = r.commands.len().max(1);
            let out = serde_json::json!({"file": path, "frames": r.commands.len(), "total_frames": p.frames, "seconds": secs,
                "frames_per_second": r.commands.len() as f64 / secs, "evals_per_frame": r.evals as f64 / n as f64, "stopped": r.stopped,
                "evaluation": ev, "preparation": {"steps": p.steps, "registration": p.registration, "head_residual": p.head_residual, "jaw_deg": p.jaw_deg, "warnings": p.warnings}});
            if json {
                println!("{out}");
            } else {
                println!("{path}: {} of {} frames inverted in {secs:.1} s ({:.1} frames/s), {:.1} evals/frame", r.commands.len(), p.frames, r.commands.len() as f64 / secs, r.evals as f64 / n as f64);
                if let Some(s) = &r.stopped {
                    println!("  stopped: {s}");
                }
                if let Some(t3) = &ev.table3 {
                    println!("  RMS (mm): min {:.3} q1 {:.3} median {:.3} q3 {:.3} max {:.3}; movement {:.2} mm", t3.min, t3.q1, t3.median, t3.q3, t3.max, t3.movement);
                }
                for (label, list) in [("tracked", &ev.tracked), ("held-out", &ev.held_out)] {
                    for f in list.iter() {
                        println!("  {label:<9} {:<14} node {:>3}  rho {}  rms {}", f.marker, f.node, f.rho.map(|x| format!("{x:.3}")).unwrap_or("-".into()), f.rms_mm.map(|x| format!("{x:.2} mm")).unwrap_or("-".into()));
                    }
                }
                println!("  mean rho: tracked {}, held-out {}", ev.mean_rho_tracked.map(|x| format!("{x:.3}")).unwrap_or("-".into()), ev.mean_rho_held_out.map(|x| format!("{x:.3}")).unwrap_or("-".into()));
            }
        }
        "emg" => {
            use facedyn_core::inversion::track::{invert, replay_nodes, InversionOptions, Targets};
            use facedyn_core::io::prepare::Role;
            let Some(path) = a.rest.first().filter(|p| !p.starts_with("--")).cloned() else {
                return Err("emg: give an EMG CSV: facedyn emg EMG.csv [--emg-rate HZ] [--cutoff HZ] [--markers FILE ...] [--json]".into());
            };
            let text = std::fs::read_to_string(&path).map_err(|e| format!("{path}: {e}"))?;
            let emg_rate = a.value("--emg-rate").map(|v| v.parse::<f64>().map_err(|_| format!("--emg-rate: not a number: {v}"))).transpose()?;
            let emg = facedyn_core::emg::read_csv(&text, emg_rate).map_err(|e| format!("{path}: {e}"))?;
            let face = Face::new(&load_config(&a)?).map_err(core)?;
            let model = &face.model;
            let rate = model.config.integrator.frame_rate_hz;
            let (cmds, env) = facedyn_core::emg::commands(&emg, rate, a.number("--cutoff", 6.0)?).map_err(|e| format!("{path}: {e}"))?;
            let mut out = serde_json::json!({"file": path, "emg_rate_hz": emg.rate_hz, "envelope": env});
            // forward: the face driven by the EMG commands
            let mut frames_used = cmds.len();
            let mut markers_report = serde_json::Value::Null;
            let mut table4 = serde_json::Value::Null;
            let mut jaw = vec![0.0; cmds.len()];
            if let Some(mpath) = a.value("--markers") {
                let bytes = std::fs::read(&mpath).map_err(|e| format!("{mpath}: {e}"))?;
                let (_, t) = facedyn_core::io::read_bytes(&bytes, None, &Default::default()).map_err(|e| format!("{mpath}: {e}"))?;
                let p = facedyn_core::io::prepare::prepare(&t, model, &prepare_options(&a)?).map_err(|e| format!("{mpath}: {e}"))?;
                frames_used = p.frames.min(cmds.len());
                jaw = p.jaw[..frames_used].to_vec();
                let tracked = p.pairs(Role::Tracked);
                let held = p.pairs(Role::HeldOut);
                let traj: Vec<Vec<glam::DVec3>> = (0..frames_used).map(|f| p.frame(f)).collect();
                let pos = facedyn_core::pipeline::targets(&traj, &tracked);
                let nodes: Vec<u32> = tracked.iter().map(|c| c.1).collect();
                let io = InversionOptions::new(parse_solver(&a)?, parse_constraint(&a, facedyn_core::inversion::track::Constraint::Bounds)?);
                let r = invert(model, &model.rest_state(), &Targets { nodes: &nodes, positions: &pos, jaw: &jaw }, &io, &mut |_| true).map_err(core)?;
                let n = r.commands.len();
                let rows: Vec<serde_json::Value> = (0..NC)
                    .map(|c| {
                        let e: Vec<f64> = cmds[..n].iter().map(|u| u[c]).collect();
                        let i: Vec<f64> = r.commands.iter().map(|u| u[c]).collect();
                        let rr = facedyn_core::metrics::pearson(&e, &i);
                        serde_json::json!({"control": facedyn_core::CONTROL_NAMES[c], "r": if rr.is_finite() { serde_json::json!(rr) } else { serde_json::Value::Null }})
                    })
                    .collect();
                table4 = serde_json::json!(rows);
                let rms: Vec<f64> = vec![];
                let emg_fit = facedyn_core::pipeline::evaluate(model, &traj, &p.names, &jaw, &cmds[..n], &rms, &tracked, &held).map_err(core)?;
                let inv_fit = facedyn_core::pipeline::evaluate(model, &traj, &p.names, &jaw, &r.commands, &r.reports.iter().map(|x| x.rms_mm).collect::<Vec<_>>(), &tracked, &held).map_err(core)?;
                markers_report = serde_json::json!({"file": mpath, "frames": n, "emg_driven": emg_fit, "inverted": inv_fit});
            }
            let probe = [0u32, 17, 61, 291];
            let replayed = replay_nodes(model, &model.rest_state(), &cmds[..frames_used], &jaw, &probe).map_err(core)?;
            let range = |j: usize| -> f64 { replayed.iter().map(|f| f[j].distance(model.rest[probe[j] as usize]) * 1000.0).fold(0.0, f64::max) };
            out["forward"] = serde_json::json!({"frames": frames_used, "max_displacement_mm": {"upper_lip_0": range(0), "lower_lip_17": range(1), "right_corner_61": range(2), "left_corner_291": range(3)}});
            out["table4"] = table4.clone();
            out["markers"] = markers_report;
            if json {
                println!("{out}");
            } else {
                println!("{path}: {} channels at {} Hz → {} frames of commands (low-pass {} Hz)", emg.names.len(), emg.rate_hz, env.frames, env.cutoff_hz);
                println!("  forward: {}", out["forward"]);
                if let Some(rows) = table4.as_array() {
                    println!("  Table IV (r, EMG vs inverted commands):");
                    for row in rows {
                        println!("    {:<8} {}", row["control"].as_str().unwrap_or(""), row["r"].as_f64().map(|x| format!("{x:.3}")).unwrap_or("-".into()));
                    }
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
