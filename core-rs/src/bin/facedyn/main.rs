//! `facedyn`: the command-line face of the core, for batch work and benchmarks. Every command that
//! touches a recording drives [`facedyn_core::Study`], the same type the wasm `Engine` drives. Text by
//! default, one JSON object with `--json`; errors on stderr with exit code 2.

mod args;
mod batch;
mod bench;
mod calibrate;
mod commands;
mod export;

use args::{Cli, Command, Common, InvertArgs, PrepareArgs, ReadArgs};
use clap::Parser;
use facedyn_core::inversion::track::{Constraint, InversionOptions, Solver};
use facedyn_core::io::{csv::CsvOptions, Format};
use facedyn_core::preprocess::PrepareOptions;
use facedyn_core::{ModelConfig, Study};
use std::process::ExitCode;

/// A CLI error: the message printed after `facedyn: `.
pub type Fail = String;

pub fn core(e: facedyn_core::CoreError) -> Fail {
    e.to_string()
}

fn read_json<T: serde::de::DeserializeOwned>(path: &std::path::Path) -> Result<T, Fail> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    facedyn_core::error::from_json_path(&text).map_err(|(at, why)| format!("{}: at `{at}`: {why}", path.display()))
}

pub fn load_config(c: &Common) -> Result<ModelConfig, Fail> {
    let mut cfg = match &c.config {
        None => ModelConfig::default(),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
            ModelConfig::from_json(&text).map_err(|e| format!("{}: {e}", p.display()))?
        }
    };
    if let Some(m) = &c.muscles {
        let set = facedyn_core::MuscleSet::parse(m).map_err(|e| format!("--muscles: {e}"))?;
        cfg.set_muscles(set);
    }
    if c.controls.as_deref() == Some("bilateral") {
        if cfg.muscles.iter().any(|d| d.side.is_some()) {
            return Err("--controls bilateral: the muscles are already one-sided".into());
        }
        // any config's controls split into their right and left halves (the whole face's is the
        // `face-bilateral` set, which links and the page know)
        let (controls, muscles) = facedyn_core::physics::config::bilateral(&cfg.controls, &cfg.muscles);
        (cfg.controls, cfg.muscles) = (controls, muscles);
    }
    Ok(cfg)
}

/// A study on the configured model with the file imported.
pub fn study_with(c: &Common, r: &ReadArgs) -> Result<(Study, Format), Fail> {
    let mut study = Study::new(&load_config(c)?).map_err(core)?;
    let bytes = std::fs::read(&r.file).map_err(|e| format!("{}: {e}", r.file.display()))?;
    let format = Format::parse(&r.format).map_err(|e| format!("--format: {e}"))?;
    let csv = CsvOptions { rate_hz: r.file_rate, units: None };
    let (f, _) = study.import(&bytes, format, &csv).map_err(|e| format!("{}: {e}", r.file.display()))?;
    Ok((study, f))
}

/// The profile `--profile` names, read and checked.
pub fn read_profile(a: &PrepareArgs) -> Result<Option<facedyn_core::calibrate::Profile>, Fail> {
    let Some(p) = &a.profile else { return Ok(None) };
    let text = std::fs::read_to_string(p).map_err(|e| format!("--profile {}: {e}", p.display()))?;
    facedyn_core::calibrate::Profile::from_json(&text)
        .map(Some)
        .map_err(|e| format!("--profile {}: {e}", p.display()).into())
}

/// The test split `--test-split` asks for, if any.
pub fn split_options(a: &PrepareArgs) -> Option<facedyn_core::evaluation::SplitOptions> {
    a.test_split.map(facedyn_core::evaluation::SplitOptions::with_fraction)
}

pub fn prepare_options(a: &PrepareArgs) -> Result<PrepareOptions, Fail> {
    let mut o: PrepareOptions = match &a.options {
        Some(p) => read_json(p)?,
        None => Default::default(),
    };
    // `--head none` / `--jaw none`: no head correction, the jaw at rest (absent: found in the data)
    for (v, field) in [(&a.head, &mut o.head), (&a.jaw, &mut o.jaw)] {
        if !v.is_empty() {
            *field = Some(if v.len() == 1 && v[0] == "none" { Vec::new() } else { v.clone() });
        }
    }
    if let Some(d) = a.jaw_dof {
        o.jaw_dof = d;
    }
    if !a.held_out.is_empty() {
        o.held_out = a.held_out.clone();
    }
    for pair in &a.track {
        let (m, n) = pair.rsplit_once(':').ok_or_else(|| format!("--track: `{pair}` should be MARKER:NODE"))?;
        let node: u32 = n.parse().map_err(|_| format!("--track: node `{n}` is not a whole number"))?;
        o.correspondences.push((m.to_string(), node));
    }
    if let Some(r) = &a.range {
        let (x, y) = r.split_once(':').ok_or_else(|| format!("--range: `{r}` should be FIRST:LAST"))?;
        let p = |s: &str| s.parse::<usize>().map_err(|_| format!("--range: `{s}` is not a whole number"));
        o.frame_range = Some([p(x)?, p(y)?]);
    }
    o.rate_hz = a.rate.or(o.rate_hz);
    o.fill_gaps = a.fill_gaps.unwrap_or(o.fill_gaps);
    o.lowpass_hz = a.lowpass.or(o.lowpass_hz);
    o.reference_frame = a.reference_frame.or(o.reference_frame);
    o.amplitude = a.amplitude.unwrap_or(o.amplitude);
    o.time_scale = a.time_scale.unwrap_or(o.time_scale);
    o.adapt |= a.adapt;
    o.adapt_smoothing_m = a.adapt_smoothing.unwrap_or(o.adapt_smoothing_m);
    o.validate().map_err(core)?;
    Ok(o)
}

/// Inversion options from the flags; `constraint` is the default constraint for the chosen solver.
pub fn inversion_options(a: &InvertArgs, constraint: impl Fn(Solver) -> Constraint) -> Result<InversionOptions, Fail> {
    inversion_options_from(a, constraint, InversionOptions::default())
}

/// As [`inversion_options`], from `base` when no options file is given (Experiment 1: the paper's cost).
pub fn inversion_options_from(
    a: &InvertArgs,
    constraint: impl Fn(Solver) -> Constraint,
    base: InversionOptions,
) -> Result<InversionOptions, Fail> {
    let mut o: InversionOptions = match &a.inversion_options {
        Some(p) => read_json(p)?,
        None => base,
    };
    if let Some(s) = &a.solver {
        o.solver = Solver::parse(s).map_err(|e| format!("--solver: {e}"))?;
        o.constraint = constraint(o.solver);
    }
    if let Some(c) = &a.constraint {
        o.constraint = Constraint::parse(c).map_err(|e| format!("--constraint: {e}"))?;
    }
    o.w_size = a.w_size.unwrap_or(o.w_size);
    o.w_change = a.w_change.unwrap_or(o.w_change);
    o.w_accel = a.w_accel.unwrap_or(o.w_accel);
    o.max_evals_per_frame = a.max_evals.or(o.max_evals_per_frame);
    o.powell_ftol = a.ftol.unwrap_or(o.powell_ftol);
    o.powell_line_tol = a.line_tol.unwrap_or(o.powell_line_tol);
    o.tol_rms_mm = a.tol_rms.unwrap_or(o.tol_rms_mm);
    o.rejects_before_refresh = a.rejects.unwrap_or(o.rejects_before_refresh);
    o.min_predicted_decrease = a.min_predicted_decrease.unwrap_or(o.min_predicted_decrease);
    if a.no_broyden_on_reject {
        o.broyden_on_reject = false;
    }
    if a.predict_first_step {
        o.predict_first_step = true;
    }
    match a.solve_jaw.as_deref() {
        None => {}
        Some("auto") => o.solve_jaw = None,
        Some("on") => o.solve_jaw = Some(true),
        Some("off") => o.solve_jaw = Some(false),
        Some(v) => return Err(format!("--solve-jaw: `{v}` is not auto, on or off")),
    }
    o.validate().map_err(core)?;
    Ok(o)
}

pub fn print_json(v: &impl serde::Serialize) -> Result<(), Fail> {
    println!("{}", serde_json::to_string(v).map_err(|e| e.to_string())?);
    Ok(())
}

fn run(cli: Cli) -> Result<(), Fail> {
    match cli.command {
        Command::Info(c) => commands::info(&c),
        Command::Diagnose { common, read, prepare, invert } => calibrate::diagnose(&common, &read, &prepare, &invert),
        Command::Anatomy(c) => commands::anatomy(&c),
        Command::Simulate { common, frames, seed } => commands::simulate(&common, frames, seed),
        Command::BenchForward { common, frames } => bench::forward(&common, frames),
        Command::StudyDt(c) => bench::study_dt(&c),
        Command::Experiment1 { common, invert, frames } => commands::experiment1(&common, &invert, frames),
        Command::BenchInversion => bench::inversion(),
        Command::BenchParallel { common, read, segments, overlap } => {
            bench::parallel(&common, &read, segments, overlap)
        }
        Command::Import { common, read } => commands::import(&common, &read),
        Command::Prepare { common, read, prepare, out } => commands::prepare(&common, &read, &prepare, out.as_deref()),
        Command::Invert {
            common,
            read,
            prepare,
            invert,
            segments,
            overlap,
            calibrate,
            calibration,
            profile_out,
            export,
        } => {
            let cal = calibrate.then_some((&calibration, profile_out.as_deref()));
            commands::invert(&common, &read, &prepare, &invert, segments as usize, overlap, cal, &export)
        }
        Command::Calibrate { common, files, out, leave_one_out, calibrate, prepare, invert } => {
            calibrate::calibrate(&common, &files, &out, leave_one_out, &calibrate, &prepare, &invert)
        }
        Command::Batch { common, inputs, out, jobs, force, slurm, summary_only, prepare, invert, export } => {
            batch::batch(&common, &inputs, &out, jobs, force, slurm, summary_only, &prepare, &invert, &export)
        }
        Command::Emg { common, file, emg_rate, cutoff, markers, prepare, invert } => {
            commands::emg(&common, &file, emg_rate, cutoff, markers.as_deref(), &prepare, &invert)
        }
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    // every command runs on a worker of rayon's pool (one thread per core), so that a single
    // simulation's force pass splits over two cores (`integrator.rs`); a batch builds its own pool
    let result = match rayon::ThreadPoolBuilder::new().build() {
        Ok(pool) => pool.install(|| run(cli)),
        Err(_) => run(cli),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("facedyn: {e}");
            ExitCode::from(2)
        }
    }
}
