//! The command line, declared with clap: one meaning per flag. `--frames N` is always a count;
//! `--range FIRST:LAST` crops a recording; `--file-rate HZ` is the rate of a file without one (CSV),
//! `--rate HZ` the rate the recording is resampled to.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// facedyn: muscle-driven face animation from motion capture (Pitermann & Munhall 2001).
#[derive(Parser)]
#[command(name = "facedyn", version, about, disable_help_subcommand = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// `--json` and `--config`, shared by every command.
#[derive(Args, Clone)]
pub struct Common {
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Model config (JSON; `{"version": 1}` is the default face).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Muscle set: `face` (the whole face: brows, eyelids, nose, cheeks and the lower face), `paper`
    /// (exactly the paper's 16 muscles on 7 controls) or `face-bilateral` (the whole face, each control
    /// split into its right and left halves: 40). Replaces the config's controls and muscles.
    /// Default: the config's (the default face's).
    #[arg(long, value_name = "SET")]
    pub muscles: Option<String>,
    /// `bilateral`: the left and right muscles of every control driven apart (`_R` / `_L`; with the
    /// whole face, the same as `--muscles face-bilateral`); `symmetric` (default): one command for both.
    #[arg(long, value_name = "bilateral|symmetric", value_parser = ["bilateral", "symmetric"])]
    pub controls: Option<String>,
}

/// How a marker file is read.
#[derive(Args, Clone)]
pub struct ReadArgs {
    /// The marker file (C3D, TRC, NDI export or float file, CSV).
    pub file: PathBuf,
    /// Format: auto (sniffed from the content), c3d, trc, ndi, ndi-float, csv.
    #[arg(long, default_value = "auto")]
    pub format: String,
    /// Frame rate of a file that has none (a CSV without a time column), Hz.
    #[arg(long, allow_negative_numbers = true, value_name = "HZ")]
    pub file_rate: Option<f64>,
}

/// What the preparation does (every field of `PrepareOptions`; a JSON file gives the rest).
#[derive(Args, Clone, Default)]
pub struct PrepareArgs {
    /// `PrepareOptions` as JSON; the flags below override its fields.
    #[arg(long, value_name = "FILE.json")]
    pub options: Option<PathBuf>,
    /// Head markers (≥ 3) for head-motion correction; `none` for no correction (default: found in the
    /// data, the largest rigid set of the upper face).
    #[arg(long, value_delimiter = ',', value_name = "A,B,C")]
    pub head: Vec<String>,
    /// Jaw markers for the jaw angle; `none` keeps the jaw at rest (default: found in the data).
    #[arg(long, value_delimiter = ',', value_name = "A,B")]
    pub jaw: Vec<String>,
    /// The jaw's degrees of freedom from its markers: 3 (rotation, protrusion, lateral shift; rotation
    /// only with fewer than 3 jaw markers) or 1 (rotation only, the paper's hinge). Default 3.
    #[arg(long, value_name = "1|3")]
    pub jaw_dof: Option<u8>,
    /// Markers compared but not fitted.
    #[arg(long, value_delimiter = ',', value_name = "A,B")]
    pub held_out: Vec<String>,
    /// Correspondences MARKER:NODE (then only these are tracked).
    #[arg(long, value_delimiter = ',', value_name = "M:NODE,…")]
    pub track: Vec<String>,
    /// Rate to resample to (Hz; default the model's).
    #[arg(long, allow_negative_numbers = true, value_name = "HZ")]
    pub rate: Option<f64>,
    /// Fill gaps up to N frames.
    #[arg(long, value_name = "N")]
    pub fill_gaps: Option<usize>,
    /// Zero-phase low-pass cutoff (Hz).
    #[arg(long, allow_negative_numbers = true, value_name = "HZ")]
    pub lowpass: Option<f64>,
    /// Frames kept, 0-based and inclusive, in the file's frames.
    #[arg(long, value_name = "FIRST:LAST")]
    pub range: Option<String>,
    /// The rest (reference) frame, 0-based (default: the most neutral frame, found in the data).
    #[arg(long, visible_alias = "rest-frame", value_name = "N")]
    pub reference_frame: Option<usize>,
    /// Scale of the motion about the rest frame.
    #[arg(long, allow_negative_numbers = true, value_name = "X")]
    pub amplitude: Option<f64>,
    /// Adapt the model to the talker (a thin-plate-spline warp of the default face onto the tracked
    /// markers at rest; the motion used unscaled).
    #[arg(long)]
    pub adapt: bool,
    /// The warp's smoothing (m).
    #[arg(long, allow_negative_numbers = true, value_name = "M")]
    pub adapt_smoothing: Option<f64>,
    /// Playback time scale (2 = twice as slow).
    #[arg(long, allow_negative_numbers = true, value_name = "X")]
    pub time_scale: Option<f64>,
    /// Judge the fit on time it has not seen: the last F of the frames (e.g. 0.3) are a test part, 1 s
    /// after the training part; the setup is chosen from the training part and the report gives
    /// `evaluation.train` and `evaluation.test` with the data-only floors. Each part needs ≥ 2 s.
    #[arg(long, allow_negative_numbers = true, value_name = "F")]
    pub test_split: Option<f64>,
    /// A talker's profile (`facedyn calibrate … --out talker.json`): the tissue's stiffness and the
    /// strength gains fitted to the talker, applied to the face before the inversion.
    #[arg(long, value_name = "FILE.json")]
    pub profile: Option<PathBuf>,
}

/// The resynthesised face written as motion data other tools open.
#[derive(Args, Clone, Default)]
pub struct ExportArgs {
    /// Write the resynthesised nodes as C3D (POINT group, mm, frames 1-based).
    #[arg(long, value_name = "FILE.c3d")]
    pub export_c3d: Option<PathBuf>,
    /// Write the resynthesised nodes as TRC (OpenSim's marker format, mm).
    #[arg(long, value_name = "FILE.trc")]
    pub export_trc: Option<PathBuf>,
    /// Which nodes: `markers` (default: the nodes matched to the recording's markers, under their
    /// names), `all` (every skin node, `N<id>`), or a region: `lips`, `jaw`, `cheeks`, `brows`.
    #[arg(long, default_value = "markers", value_name = "markers|all|REGION")]
    pub export_nodes: String,
    /// The exports' frame rate (Hz; default the recording's, the inverted frames resampled to it).
    #[arg(long, allow_negative_numbers = true, value_name = "HZ")]
    pub export_rate: Option<f64>,
}

/// The resynthesised face of every file of a batch, as motion data.
#[derive(Args, Clone, Default)]
pub struct BatchExportArgs {
    /// Also write `<name>.face.c3d` and/or `<name>.face.trc`: the resynthesised nodes (mm, the model's
    /// frame, the recording's rate), as `invert --export-c3d / --export-trc` writes them.
    #[arg(long = "export", value_delimiter = ',', value_name = "c3d,trc", value_parser = ["c3d", "trc"])]
    pub formats: Vec<String>,
    /// Which nodes: `markers` (default), `all` or a region (as `invert --export-nodes`).
    #[arg(long = "export-nodes", default_value = "markers", value_name = "markers|all|REGION")]
    pub nodes: String,
}

/// What a calibration fits (`CalibrateOptions`).
#[derive(Args, Clone, Default)]
pub struct CalibrateArgs {
    /// Rounds of strength gains (0 … 5; default 2).
    #[arg(long, value_name = "N")]
    pub gain_rounds: Option<usize>,
    /// No corrective: the physics alone (default: a corrective linear in the commands and the jaw is
    /// learned on the training residuals and added to the animation after the inversion).
    #[arg(long)]
    pub no_corrective: bool,
    /// No tissue stage: the default face's tissue stiffness (default: the muscle layer and the volume
    /// modulus softened step by step while the training RMS falls).
    #[arg(long)]
    pub no_tissue: bool,
}

/// How the inversion runs (every field of `InversionOptions`; a JSON file gives the rest).
#[derive(Args, Clone, Default)]
pub struct InvertArgs {
    /// `InversionOptions` as JSON; the flags below override its fields.
    #[arg(long, value_name = "FILE.json")]
    pub inversion_options: Option<PathBuf>,
    /// powell or gauss-newton (default).
    #[arg(long)]
    pub solver: Option<String>,
    /// none, positive or bounds (default bounds; Experiment 1 with Powell: none).
    #[arg(long)]
    pub constraint: Option<String>,
    /// Weight of Σ u² (m²).
    #[arg(long, allow_negative_numbers = true, value_name = "W")]
    pub w_size: Option<f64>,
    /// Weight of Σ (u − u_prev)² (m²).
    #[arg(long, allow_negative_numbers = true, value_name = "W")]
    pub w_change: Option<f64>,
    /// Weight of Σ (u − 2 u_prev + u_prev2)² (m²): smooth commands.
    #[arg(long, allow_negative_numbers = true, value_name = "W")]
    pub w_accel: Option<f64>,
    /// Evaluation budget per frame.
    #[arg(long, value_name = "N")]
    pub max_evals: Option<usize>,
    /// Powell's sweep tolerance.
    #[arg(long, allow_negative_numbers = true, value_name = "X")]
    pub ftol: Option<f64>,
    /// Powell's line-search tolerance.
    #[arg(long, allow_negative_numbers = true, value_name = "X")]
    pub line_tol: Option<f64>,
    /// Gauss-Newton's RMS stop (mm).
    #[arg(long, allow_negative_numbers = true, value_name = "MM")]
    pub tol_rms: Option<f64>,
    /// Gauss-Newton: rejected steps before the Jacobian is recomputed.
    #[arg(long, value_name = "N")]
    pub rejects: Option<usize>,
    /// Gauss-Newton: stop a frame when the next step's predicted relative decrease is below this (0 = off; default 0 for recordings, 0.1 for Experiment 1).
    #[arg(long, allow_negative_numbers = true, value_name = "X")]
    pub min_predicted_decrease: Option<f64>,
    /// Gauss-Newton: no Broyden update from rejected steps.
    #[arg(long)]
    pub no_broyden_on_reject: bool,
    /// Gauss-Newton: each frame's first step from a residual predicted by the last frames' motion instead of a simulated seed (13–29 % fewer simulations on real takes, the test RMS within 1.2 %; not for a calibration or exact targets such as Experiment 1).
    #[arg(long)]
    pub predict_first_step: bool,
    /// Solve the jaw's angle per frame beside the commands: `auto` (default: when the recording has no
    /// jaw markers), `on`, `off`.
    #[arg(long, value_name = "auto|on|off")]
    pub solve_jaw: Option<String>,
}

#[derive(Subcommand)]
pub enum Command {
    /// Node, spring, prism, muscle counts; step; factor size.
    Info(Common),
    /// Landmark motion (mm) per control held at full command for 0.5 s.
    Anatomy(Common),
    /// A deterministic random drive; a checksum and the epidermis.
    Simulate {
        #[command(flatten)]
        common: Common,
        /// Frames to simulate.
        #[arg(long, default_value_t = 60)]
        frames: usize,
        /// Seed of the drive.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Median ms per 60 Hz frame (the default and a ~2×-node mesh; two cores and one) and its time by phase.
    BenchForward {
        #[command(flatten)]
        common: Common,
        /// Frames timed.
        #[arg(long, default_value_t = 120)]
        frames: usize,
    },
    /// Integrator step study (deviation from a 96-substep reference).
    StudyDt(Common),
    /// The paper's Experiment 1: Tables I–III beside the paper's.
    Experiment1 {
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        invert: InvertArgs,
        /// Frames of the triangle wave inverted (3 … 36).
        #[arg(long, default_value_t = 36)]
        frames: usize,
    },
    /// Experiment 1 per solver: evaluations, ms per frame, over_forward (JSON).
    BenchInversion,
    /// One recording inverted sequentially and in segments at once: speed, and how far the stitched
    /// run is from the sequential one (JSON).
    BenchParallel {
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        read: ReadArgs,
        /// Segments (0: one per core).
        #[arg(long, default_value_t = 0)]
        segments: usize,
        /// Warm-up frames per segment.
        #[arg(long, default_value_t = facedyn_core::inversion::segments::DEFAULT_OVERLAP)]
        overlap: usize,
    },
    /// A marker file's summary.
    Import {
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// Head motion, gaps, resampling, registration, correspondences, jaw.
    Prepare {
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        read: ReadArgs,
        #[command(flatten)]
        prepare: PrepareArgs,
        /// Write the prepared targets (mm) as CSV.
        #[arg(long, value_name = "FILE.csv")]
        out: Option<PathBuf>,
    },
    /// Prepare, invert every frame, replay: frames/s, Table III, ρ per marker.
    Invert {
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        read: ReadArgs,
        #[command(flatten)]
        prepare: PrepareArgs,
        #[command(flatten)]
        invert: InvertArgs,
        /// Cut the recording into N segments inverted at once, one thread each, and stitch them
        /// (1: the sequential run; 0: one per core). Bounds: 0 … 256.
        #[arg(long, default_value_t = 1, value_name = "N", value_parser = clap::value_parser!(u16).range(0..=256))]
        segments: u16,
        /// Frames each segment is warmed up over before its first kept frame (default 60, 1 s at 60 Hz).
        #[arg(long, default_value_t = facedyn_core::inversion::segments::DEFAULT_OVERLAP, value_name = "FRAMES")]
        overlap: usize,
        /// Calibrate the face to this talker on the take's training part (`--test-split`, else every
        /// frame) before inverting it in full; `--profile-out` keeps the profile.
        #[arg(long)]
        calibrate: bool,
        #[command(flatten)]
        calibration: CalibrateArgs,
        /// Where `--calibrate` writes the profile.
        #[arg(long, value_name = "talker.json")]
        profile_out: Option<PathBuf>,
        #[command(flatten)]
        export: ExportArgs,
    },
    /// A talker's profile fitted to the training part of one or more takes (every frame without
    /// `--test-split`): the tissue's stiffness, strength gains, then a corrective linear in the commands
    /// and the jaw
    Calibrate {
        #[command(flatten)]
        common: Common,
        /// The talker's recordings.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Where the profile is written (JSON); with `--leave-one-out`, a folder for the profiles.
        #[arg(long, value_name = "talker.json")]
        out: PathBuf,
        /// One profile per file, fitted to the other files (leave one take out: what a take the profile
        /// was not fitted on gets), written to the folder `--out` as FILE-STEM.json; the inversions the
        /// calibrations share run once, and each profile is the one `calibrate` of the others gives
        #[arg(long)]
        leave_one_out: bool,
        #[command(flatten)]
        calibrate: CalibrateArgs,
        #[command(flatten)]
        prepare: PrepareArgs,
        #[command(flatten)]
        invert: InvertArgs,
    },
    /// What limits the fit of one recording: the preparation's noise, the model's static reach with the
    /// command bound raised, the model's gain per axis, a linear corrective's share (a test split, default 0.3)
    Diagnose {
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        read: ReadArgs,
        #[command(flatten)]
        prepare: PrepareArgs,
        #[command(flatten)]
        invert: InvertArgs,
    },
    /// Every recording of folders or files → commands, report and stimulus link each, and a summary.
    Batch {
        #[command(flatten)]
        common: Common,
        /// Recordings or folders (searched recursively).
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// Output folder.
        #[arg(long, value_name = "OUT")]
        out: PathBuf,
        /// Files inverted at once (default: all cores).
        #[arg(long, value_name = "N")]
        jobs: Option<usize>,
        /// Redo files whose report exists.
        #[arg(long)]
        force: bool,
        /// Print a Slurm array-job script instead of running.
        #[arg(long)]
        slurm: bool,
        /// Only merge the finished files' reports into the summary.
        #[arg(long)]
        summary_only: bool,
        #[command(flatten)]
        prepare: PrepareArgs,
        #[command(flatten)]
        invert: InvertArgs,
        #[command(flatten)]
        export: BatchExportArgs,
    },
    /// EMG → commands (rectify, low-pass, resample); forward; Table IV with --markers.
    Emg {
        #[command(flatten)]
        common: Common,
        /// The EMG CSV (one column per control, optional time column).
        file: PathBuf,
        /// EMG rate when the CSV has no time column (Hz).
        #[arg(long, allow_negative_numbers = true, value_name = "HZ")]
        emg_rate: Option<f64>,
        /// Envelope low-pass cutoff (Hz).
        #[arg(long, allow_negative_numbers = true, default_value_t = 6.0, value_name = "HZ")]
        cutoff: f64,
        /// A marker recording of the same utterance: inverted and compared (Table IV).
        #[arg(long, value_name = "FILE")]
        markers: Option<PathBuf>,
        #[command(flatten)]
        prepare: PrepareArgs,
        #[command(flatten)]
        invert: InvertArgs,
    },
}
