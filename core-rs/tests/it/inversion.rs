//! Issue #3: the inversion on the paper's Experiment 1, and a diverging inversion.
use facedyn_core::experiment::{experiment1, TRACKED};
use facedyn_core::inversion::track::{invert, Constraint, InversionOptions, Solver, Targets};
use facedyn_core::{Model, ModelConfig, MuscleSet};

#[test]
fn experiment1_with_gauss_newton_reaches_the_targets() {
    let r = experiment1(&InversionOptions::new(Solver::GaussNewton, Constraint::Bounds)).unwrap();
    assert_eq!(r.frames, 36, "{:?}", r.stopped);
    assert!(r.table2.mean_tracked >= 0.95, "tracked mean rho {}", r.table2.mean_tracked);
    assert!(r.table2.mean_held_out >= 0.95, "held-out mean rho {}", r.table2.mean_held_out);
    assert!(r.table3.median <= 0.1, "RMS median {} mm", r.table3.median);
    assert!(r.commands.iter().flatten().all(|u| (0.0..=1.0).contains(u)), "bounds violated");
}

#[test]
fn the_predicted_decrease_stop_saves_evaluations_at_the_same_fit() {
    // Gauss-Newton's stop on a step the linear model says gains < 10 % (on by default for the paper's
    // cost): fewer simulations per frame than running every frame to stagnation, and than the 1 % it
    // stopped at before (4.89 evaluations per frame), the fit no worse
    let on = InversionOptions::new(Solver::GaussNewton, Constraint::Bounds);
    assert_eq!(on.min_predicted_decrease, 0.1);
    let one_percent = experiment1(&InversionOptions { min_predicted_decrease: 0.01, ..on.clone() }).unwrap();
    let off = InversionOptions { min_predicted_decrease: 0.0, ..on.clone() };
    let (a, b) = (experiment1(&on).unwrap(), experiment1(&off).unwrap());
    assert!(
        a.evals_per_frame <= 5.0 && a.evals_per_frame < 0.8 * b.evals_per_frame,
        "{} vs {} evaluations per frame",
        a.evals_per_frame,
        b.evals_per_frame
    );
    assert!(a.table2.mean_tracked >= 0.99 && a.table2.mean_held_out >= 0.99, "{:?}", a.table2.mean_tracked);
    // the worst frame is one draw from a chaotic spread (the last frames, the commands falling from the
    // bound): 0.127 mm with the stop and 0.178 without on glibc's `log`, 0.363 and 0.137 on the libm
    // both builds now share (a 1-ulp difference in the forward); 0.5 still catches a stop that ends
    // frames early (its median would leave 0.001 first)
    assert!(a.table3.median <= 0.001 && a.table3.max <= 0.5, "RMS median {} max {} mm", a.table3.median, a.table3.max);
    assert!(
        a.evals_per_frame < 0.9 * one_percent.evals_per_frame && a.table3.median <= one_percent.table3.median,
        "{} evaluations per frame, median {} mm against {} and {} at 1 %",
        a.evals_per_frame,
        a.table3.median,
        one_percent.evals_per_frame,
        one_percent.table3.median
    );
    assert!(InversionOptions::from_json(r#"{"min_predicted_decrease":0.6}"#)
        .unwrap_err()
        .to_string()
        .contains("options.min_predicted_decrease"));
    assert_eq!(InversionOptions::default().min_predicted_decrease, 0.0, "off for recordings");
}

#[test]
fn a_diverging_inversion_stops_with_a_report_and_no_nan() {
    // targets 4 cm in front of the face cannot be reached: the unconstrained commands run away
    let model = Model::new(&ModelConfig::default()).unwrap();
    let rest = model.rest_state();
    let frames = 10;
    let positions: Vec<Vec<glam::DVec3>> = (0..frames)
        .map(|k| {
            TRACKED
                .iter()
                .map(|&n| model.rest[n as usize] + glam::DVec3::new(0.0, 0.0, 0.004 * (k + 1) as f64))
                .collect()
        })
        .collect();
    let jaw = vec![facedyn_core::JawPose::default(); frames];
    let targets = Targets { nodes: &TRACKED, positions: &positions, jaw: &jaw };
    let mut opt = InversionOptions::new(Solver::GaussNewton, Constraint::None);
    opt.divergence_rms_mm = 5.0;
    let r = invert(&model, &rest, &targets, &opt, &mut |_| true).unwrap();
    let msg = r.stopped.expect("the run must stop").to_string();
    assert!(msg.contains("diverged at frame"), "{msg}");
    assert!(r.commands.len() < frames);
    assert!(r.commands.iter().flatten().all(|u| u.is_finite()));
    assert!(r.reports.iter().all(|f| f.rms_mm.is_finite() && f.rms_mm <= 5.0));
}

#[test]
fn missing_markers_drop_out_and_cancel_keeps_what_is_done() {
    let model = Model::new(&ModelConfig::default()).unwrap();
    let rest = model.rest_state();
    let mut positions: Vec<Vec<glam::DVec3>> =
        (0..4).map(|_| TRACKED.iter().map(|&n| model.rest[n as usize]).collect()).collect();
    positions[1][3] = glam::DVec3::NAN;
    let jaw = vec![facedyn_core::JawPose::default(); 4];
    let targets = Targets { nodes: &TRACKED, positions: &positions, jaw: &jaw };
    let opt = InversionOptions::new(Solver::GaussNewton, Constraint::Bounds);
    let mut seen = 0;
    let r = invert(&model, &rest, &targets, &opt, &mut |_| {
        seen += 1;
        seen < 3
    })
    .unwrap();
    assert_eq!(r.commands.len(), 3);
    assert_eq!(r.stopped.unwrap().to_string(), "cancelled after 3 frames");
    // at rest targets the answer is rest
    assert!(r.commands.iter().flatten().all(|u| u.abs() < 1e-6), "{:?}", r.commands);
}

#[test]
fn powell_follows_the_first_nine_frames_of_experiment1() {
    // the rising ramp, the top of the triangle (commands on the box's bound) and the start of the fall,
    // where NR's line tolerance (2e-4) let Powell drift off the true commands (0.013 then 0.061 mm)
    let r = facedyn_core::experiment::experiment1_frames(&InversionOptions::new(Solver::Powell, Constraint::Bounds), 9)
        .unwrap();
    assert_eq!(r.frames, 9, "{:?}", r.stopped);
    let worst = r.frames_report.iter().map(|f| f.0).fold(0.0, f64::max);
    assert!(worst < 0.01, "worst frame RMS {worst} mm");
    assert!(r.commands.iter().flatten().all(|u| (0.0..=1.0).contains(u)));
}

#[test]
fn the_evaluation_from_the_inversions_own_states_is_the_replays_bit_for_bit() {
    let mut s = facedyn_core::Study::new(&ModelConfig::with_muscles(MuscleSet::Paper)).unwrap();
    s.load_experiment1().unwrap();
    s.truncate(12).unwrap();
    s.start_inversion(&InversionOptions::default()).unwrap();
    s.run(&mut |_| true).unwrap();
    let kept = s.evaluate().unwrap(); // no second pass: the states kept as the inversion went
    let rms: Vec<f64> = s.inversion().unwrap().result.reports.iter().map(|r| r.rms_mm).collect();
    let replayed = s.evaluate_commands(&s.commands().to_vec(), &rms).unwrap();
    assert_eq!(serde_json::to_string(&kept).unwrap(), serde_json::to_string(&replayed).unwrap());
    assert_eq!(kept.frames, 12);
}

#[test]
fn a_study_snapshot_round_trips_through_json() {
    let mut s = facedyn_core::Study::new(&ModelConfig::with_muscles(MuscleSet::Paper)).unwrap();
    s.load_experiment1().unwrap();
    s.truncate(10).unwrap();
    s.start_inversion(&InversionOptions::new(Solver::GaussNewton, Constraint::Bounds)).unwrap();
    for _ in 0..6 {
        s.step().unwrap();
    }
    let json = serde_json::to_string(&s.snapshot()).unwrap();
    let snap: facedyn_core::study::StudySnapshot = serde_json::from_str(&json).unwrap();
    let mut t = facedyn_core::Study::new(&ModelConfig::with_muscles(MuscleSet::Paper)).unwrap();
    t.restore(&snap).unwrap();
    assert_eq!((t.frames(), t.names(), t.tracked(), t.held_out()), (s.frames(), s.names(), s.tracked(), s.held_out()));
    assert_eq!(t.commands(), s.commands(), "the solved frames come back");
    // both go on to the end the same way (the resumed run rebuilds its Jacobian: equivalent, not identical)
    s.run(&mut |_| true).unwrap();
    t.run(&mut |_| true).unwrap();
    assert_eq!(t.commands().len(), 10);
    let (a, b) = (s.evaluate().unwrap(), t.evaluate().unwrap());
    assert!((a.mean_rho_tracked.unwrap() - b.mean_rho_tracked.unwrap()).abs() < 0.01);
    // a tampered snapshot is refused with what is wrong
    let mut bad = snap.clone();
    bad.targets.pop();
    assert!(t.restore(&bad).unwrap_err().to_string().contains("frames × 19 markers × 3"));
    assert!(
        serde_json::from_str::<facedyn_core::study::StudySnapshot>(&json.replacen("\"jaw\"", "\"jaws\"", 1)).is_err()
    );
}

#[test]
fn with_no_jaw_markers_the_jaw_is_solved_beside_the_commands() {
    // the paper's face driven by known commands while the jaw opens to 12° and closes (a syllable);
    // the inversion is told nothing of the jaw (its series all zero) and solves the angle per frame
    // from the lip and chin markers alone, within its range and speed limit
    use facedyn_core::inversion::track::{replay_nodes, Inversion};
    use facedyn_core::JawPose;
    let model = Model::new(&ModelConfig::with_muscles(MuscleSet::Paper)).unwrap();
    let rest = model.rest_state();
    let frames = 40;
    let truth: Vec<f64> = (0..frames)
        .map(|f| (12.0 * (std::f64::consts::PI * f as f64 / (frames - 1) as f64).sin()).to_radians())
        .collect();
    let cmds: Vec<Vec<f64>> =
        (0..frames).map(|f| (0..7).map(|c| 0.3 * (0.1 * (f + c) as f64).sin().abs()).collect()).collect();
    let nodes: Vec<u32> = TRACKED.iter().copied().chain([152, 199, 175]).collect();
    let positions = replay_nodes(&model, &rest, &cmds, &truth, &nodes).unwrap();
    let still = vec![JawPose::default(); frames];
    let opt =
        InversionOptions { solve_jaw: Some(true), ..InversionOptions::new(Solver::GaussNewton, Constraint::Bounds) };
    let r = invert(&model, &rest, &Targets { nodes: &nodes, positions: &positions, jaw: &still }, &opt, &mut |_| true)
        .unwrap();
    assert_eq!(r.commands.len(), frames, "{:?}", r.stopped);
    assert!(r.commands.iter().all(|c| c.len() == 7), "the commands stay one per control");
    let got: Vec<f64> = r.reports.iter().map(|x| x.jaw_rad.expect("a solved angle per frame")).collect();
    let worst = got.iter().zip(&truth).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max).to_degrees();
    let rms: Vec<f64> = r.reports.iter().map(|x| x.rms_mm).collect();
    eprintln!("solved jaw: worst {worst:.3}°, RMS max {:.4} mm", rms.iter().copied().fold(0.0, f64::max));
    assert!(worst <= 0.3, "the jaw recovered within 0.3° (worst {worst:.3}°)");
    // kept off, the same targets cannot be fitted (the lips follow a jaw the model keeps shut)
    let off = invert(
        &model,
        &rest,
        &Targets { nodes: &nodes, positions: &positions, jaw: &still },
        &InversionOptions::new(Solver::GaussNewton, Constraint::Bounds),
        &mut |_| true,
    )
    .unwrap();
    assert!(off.reports.iter().all(|x| x.jaw_rad.is_none()));
    let med = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (on_med, off_med) = (med(rms.clone()), med(off.reports.iter().map(|x| x.rms_mm).collect()));
    assert!(on_med * 5.0 < off_med, "RMS median {on_med:.4} mm solved against {off_med:.4} mm with the jaw shut");
    // resumed after 20 frames (the saved work holds commands only): the jaw is solved again for them
    let inv = Inversion::resume(&model, &rest, &nodes, &opt, &r.commands[..20], &positions[..20], &still).unwrap();
    let again: Vec<f64> = inv.result.reports.iter().map(|x| x.jaw_rad.unwrap()).collect();
    let w2 = again.iter().zip(&truth).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max).to_degrees();
    assert!(w2 <= 0.3, "resumed: the jaw within 0.3° (worst {w2:.3}°)");
}

#[test]
fn a_predicted_first_step_saves_simulations_at_the_same_fit() {
    // JawMoCap's first eight seconds on the default face, the recordings' defaults, with a test split;
    // each frame's first step from the predicted residual instead of a simulated seed: fewer
    // simulations (measured on the whole four takes: 10-29 % fewer), the test part's fit as close as
    // the usual search's own spread (docs/inversion.md)
    use facedyn_core::evaluation::SplitOptions;
    use facedyn_core::io::Format;
    use facedyn_core::preprocess::PrepareOptions;
    use facedyn_core::Study;
    let (_, mut t) = crate::common::read_shared("data/animface/JawMoCap.trc");
    t.data.truncate(480 * 3 * t.markers());
    let run = |opt: &InversionOptions| {
        let mut s = Study::new(&ModelConfig::default()).unwrap();
        s.set_split(Some(SplitOptions::default())).unwrap();
        s.set_recording(Format::Trc, t.clone());
        s.prepare(&PrepareOptions::default()).unwrap();
        s.start_inversion(opt).unwrap();
        s.run(&mut |_| true).unwrap();
        let report = s.report(None, None).unwrap();
        let test = s.evaluate().unwrap().test.unwrap().table3.expect("a test part with markers");
        let ones = s.inversion().map_or(0, |i| i.result.reports.iter().filter(|f| f.evals == 1).count());
        (report.evals_per_frame, test.median, ones)
    };
    let usual = InversionOptions::default();
    assert!(!usual.predict_first_step, "off by default");
    let (ea, ma, ones_a) = run(&usual);
    let (eb, mb, ones_b) = run(&InversionOptions { predict_first_step: true, ..usual });
    eprintln!("usual {ea:.2} evaluations per frame, test RMS median {ma:.4} mm; predicted {eb:.2}, {mb:.4} mm");
    assert_eq!(ones_a, 0, "the usual search simulates its seed and at least one step");
    // (at most seven frames in eight: every eighth simulates its seed, and so does a frame after a busy one)
    assert!(ones_b >= 480 / 10, "{ones_b} frames solved by one simulation");
    assert!(eb < 0.9 * ea, "{eb:.2} evaluations per frame predicted against {ea:.2}");
    assert!((mb - ma).abs() <= 0.02 * ma, "test RMS median {mb:.4} mm predicted against {ma:.4}");
}
