//! Stability, determinism, snapshots and bad configs (issue #2 "Must show").
use facedyn_core::{CoreError, Face, ModelConfig};

/// 10 s of random commands in [0, 1] changed every frame and a random-walk jaw (0-17 degrees): the
/// shared drive of `probe::random_drive`.
fn random_run(cfg: &ModelConfig, frames: usize, seed: u64) -> (Face, Vec<f64>) {
    let mut face = Face::new(cfg).unwrap();
    let (cmds, jaws) =
        facedyn_core::physics::probe::random_drive(frames, seed, face.model.jaw.range[1], face.model.nc());
    let mut energy = Vec::with_capacity(frames);
    for k in 0..frames {
        face.step_frame(&cmds[k], jaws[k]).unwrap();
        energy.push(face.model.energy(&face.state));
    }
    (face, energy)
}

#[test]
fn ten_seconds_of_random_commands_stay_finite_with_bounded_energy() {
    let (face, energy) = random_run(&ModelConfig::default(), 600, 42);
    assert!(face.state.x.iter().all(|p| p.is_finite()));
    let max_e = energy.iter().cloned().fold(0.0, f64::max);
    // bounded: the energy of the second half never exceeds twice the first half's maximum
    let first = energy[..300].iter().cloned().fold(0.0, f64::max);
    let second = energy[300..].iter().cloned().fold(0.0, f64::max);
    assert!(max_e.is_finite() && max_e < 1.0, "max energy {max_e} J");
    assert!(second < 2.0 * first, "energy grows: {first} then {second}");
    let disp = face.state.x.iter().zip(&face.model.rest).map(|(a, b)| (*a - *b).length()).fold(0.0, f64::max);
    assert!(disp < 0.05, "a node moved {} mm", disp * 1000.0);
}

/// Tolerance for halving the step: during 2 s of random full-range commands and jaw motion, the node
/// difference between 6 and 12 substeps stays below 0.15 mm RMS and 0.6 mm worst on the paper's face
/// (measured 2026-12-14: 0.068 mm and 0.315 mm; first-order scheme, so the difference halves with the
/// step), and below 0.35 mm RMS and 3 mm worst on the whole face (measured 2026-12-15: 0.272 and
/// 2.16 mm; halving again 0.207 / 2.30, again 0.145 / 0.77: the worst nodes are on the thin, loosely
/// bound eyelids, which this drive slams against the globes every frame — a contact kept by projection,
/// first order and slow to converge; the rest of the face converges like the paper's).
#[test]
fn halving_the_step_changes_trajectories_by_less_than_the_stated_tolerance() {
    for (set, tol_rms, tol_max) in
        [(facedyn_core::MuscleSet::Paper, 0.15, 0.6), (facedyn_core::MuscleSet::Face, 0.35, 3.0)]
    {
        let mut a = ModelConfig::with_muscles(set);
        a.integrator.substeps_per_frame = 6;
        let mut b = a.clone();
        b.integrator.substeps_per_frame = 12;
        let (fa, _) = random_run(&a, 120, 7);
        let (fb, _) = random_run(&b, 120, 7);
        let n = fa.model.n_mobile();
        let d: Vec<f64> = (0..n).map(|k| (fa.state.x[k] - fb.state.x[k]).length() * 1000.0).collect();
        let rms = (d.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
        let (worst, max) = d.iter().enumerate().fold((0, 0.0), |m, (k, &x)| if x > m.1 { (k, x) } else { m });
        println!("{set:?}: halving the step (6 -> 12 substeps), 2 s random drive: rms {rms:.3} mm, max {max:.3} mm (node {worst})");
        assert!(rms < tol_rms && max < tol_max, "{set:?}: rms {rms:.3} mm, max {max:.3} mm");
    }
}

#[test]
fn two_runs_are_bit_identical() {
    let (a, _) = random_run(&ModelConfig::default(), 90, 3);
    let (b, _) = random_run(&ModelConfig::default(), 90, 3);
    for (p, q) in a.state.x.iter().zip(&b.state.x) {
        assert_eq!(p.x.to_bits(), q.x.to_bits());
        assert_eq!(p.y.to_bits(), q.y.to_bits());
        assert_eq!(p.z.to_bits(), q.z.to_bits());
    }
}

/// The force pass runs in two parts at once natively (`integrator.rs`); on one thread (what the wasm
/// module does) and on two the results must agree bit for bit, or a link made in the browser would not
/// replay in the CLI. The whole face (all 20 controls, the eyes) and the paper's set.
#[test]
fn one_thread_and_two_give_bit_identical_runs() {
    for cfg in [ModelConfig::default(), ModelConfig::with_muscles(facedyn_core::MuscleSet::Paper)] {
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| random_run(&cfg, 60, 11).0)
        };
        let (a, b) = (run(1), run(2));
        assert!(a.state.x.iter().zip(&a.model.rest).any(|(p, q)| p.distance(*q) > 1e-4), "the drive moved the face");
        for (k, (p, q)) in a.state.x.iter().zip(&b.state.x).enumerate() {
            assert_eq!(
                p.to_array().map(f64::to_bits),
                q.to_array().map(f64::to_bits),
                "node {k}: {p} on one thread, {q} on two"
            );
        }
    }
}

#[test]
fn snapshot_restore_replays_exactly() {
    let mut f = Face::default_face().unwrap();
    for k in 0..10 {
        f.step_frame(&vec![0.1 * k as f64; f.model.nc()], 0.01 * k as f64).unwrap();
    }
    let snap = f.snapshot();
    f.step_frame(&vec![0.5; f.model.nc()], 0.1).unwrap();
    let after = f.state.clone();
    f.step_frame(&vec![0.9; f.model.nc()], 0.12).unwrap();
    f.restore(&snap);
    f.step_frame(&vec![0.5; f.model.nc()], 0.1).unwrap();
    assert_eq!(f.state, after);
}

#[test]
fn non_finite_and_out_of_range_inputs_are_errors_and_leave_the_state() {
    let mut f = Face::default_face().unwrap();
    f.step_frame(&vec![0.3; f.model.nc()], 0.05).unwrap();
    let before = f.state.clone();
    let mut c = vec![0.2; f.model.nc()];
    c[3] = f64::NAN;
    let e = f.step_frame(&c, 0.0).unwrap_err();
    assert!(e.to_string().contains("command 3 (DLI)"), "{e}");
    let e = f.step_frame(&vec![0.0; f.model.nc()], 2.0).unwrap_err();
    assert!(e.to_string().contains("jaw_angle"), "{e}");
    let e = f.step_frame(&vec![0.0; f.model.nc()], 0.3).unwrap_err();
    assert!(e.to_string().contains("faster than the model's limit"), "{e}");
    let e = f.step_frame(&[0.0; 3], 0.0).unwrap_err();
    assert!(e.to_string().contains(&format!("expected {}", f.model.nc())), "{e}");
    assert_eq!(f.state, before);
}

#[test]
fn a_diverging_simulation_is_rolled_back_with_a_typed_error() {
    // An absurd command (1e6 × full force) makes the explicit forces explode within a frame.
    let mut f = Face::default_face().unwrap();
    f.step_frame(&vec![0.1; f.model.nc()], 0.0).unwrap();
    let mut frame_err = None;
    let mut before = f.state.clone();
    for _ in 0..5 {
        before = f.state.clone();
        if let Err(e) = f.step_frame(&vec![1e9; f.model.nc()], 0.0) {
            frame_err = Some(e);
            break;
        }
    }
    match frame_err {
        Some(CoreError::NonFinite { frame, .. }) => {
            assert!(frame >= 1);
            // rolled back: exactly the state at the start of the failing frame, not merely finite
            assert_eq!(f.state, before, "the state after the error is not the one before the frame");
        }
        other => panic!("expected NonFinite, got {other:?} (frame {})", before.frame),
    }
}

fn config_error(json: &str) -> String {
    ModelConfig::from_json(json).unwrap_err().to_string()
}

#[test]
fn bad_configs_name_the_field() {
    assert!(config_error("{}").contains("missing field `version`"));
    assert!(config_error(r#"{"version":1,"tissue":{"epidermis_n_per_m":-3}}"#).contains("tissue.epidermis_n_per_m"));
    assert!(config_error(r#"{"version":1,"tissue":{"node_mass_kg":0}}"#).contains("tissue.node_mass_kg"));
    assert!(config_error(r#"{"version":1,"tissue":{"node_mass_kg":null}}"#).contains("tissue.node_mass_kg"));
    assert!(config_error(r#"{"version":1,"tissue":{"node_mass_kg":NaN}}"#).contains("line 1"));
    assert!(config_error(r#"{"version":1,"tissue":{"epidermis":3}}"#).contains("unknown field `epidermis`"));
    let m =
        r#"{"version":1,"muscles":[{"name":"X","control":0,"kind":"linear","origin":999,"insertion":40,"f_max_n":1}]}"#;
    assert!(config_error(m).contains("muscles[0].origin") && config_error(m).contains("999"));
    let m = r#"{"version":1,"muscles":[{"name":"X","control":0,"kind":"linear","origin":101,"f_max_n":1}]}"#;
    assert!(config_error(m).contains("muscles[0].insertion"), "{}", config_error(m));
    let m = r#"{"version":1,"muscles":[{"name":"X","control":0,"kind":"linear","origin":101,"insertion":40}]}"#;
    assert!(config_error(m).contains("muscles[0]") && config_error(m).contains("f_max_n"), "{}", config_error(m));
    assert!(config_error(r#"{"version":2}"#).contains("version"));
    assert!(config_error(r#"{"version":1,"integrator":{"frame_rate_hz":0}}"#).contains("integrator.frame_rate_hz"));
    assert!(ModelConfig::from_json(r#"{"version":1}"#).is_ok());
}
