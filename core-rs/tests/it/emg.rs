//! Issue #3 item 9: EMG → commands, and Table IV on a synthetic recording whose EMG is known: the
//! commands driving the model are also the envelopes of a noise-carrier "EMG" at 1 kHz.
use facedyn_core::emg;
use facedyn_core::experiment::TRACKED;
use facedyn_core::inversion::track::{invert, Constraint, InversionOptions, Solver, Targets};
use facedyn_core::{Face, ModelConfig, MuscleSet};

const NC: usize = 7; // the paper's controls: the EMG of Experiment 3 drives them

fn smooth_commands(frames: usize) -> Vec<Vec<f64>> {
    (0..frames)
        .map(|f| {
            (0..NC)
                .map(|c| {
                    let t = f as f64 / 60.0;
                    0.45 * (1.0 - (2.0 * std::f64::consts::PI * (0.6 + 0.23 * c as f64) * t + c as f64).cos())
                })
                .collect()
        })
        .collect()
}

/// A uniform-ish noise carrier in [−1, 1] (SplitMix64).
fn noise(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E3779B97F4A7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

fn emg_csv(cmds: &[Vec<f64>], rate: f64) -> String {
    let n = ((cmds.len() - 1) as f64 / 60.0 * rate).ceil() as usize + 1;
    let mut s = String::from("time,LLS,LAO,ZYG,DAO,DLI,MENT,OOS,OOI\n");
    let mut st = 7u64;
    for i in 0..n {
        let t = i as f64 / rate;
        let u = (t * 60.0).min((cmds.len() - 1) as f64);
        let (k, w) = (u.floor() as usize, u - u.floor());
        let c = |j: usize| cmds[k][j] * (1.0 - w) + cmds[(k + 1).min(cmds.len() - 1)][j] * w;
        let chans = [c(0), c(1), c(1), c(2), c(3), c(4), c(5), c(6)];
        s.push_str(&format!("{t}"));
        for a in chans {
            s.push_str(&format!(",{}", (a + 0.02) * noise(&mut st)));
        }
        s.push('\n');
    }
    s
}

#[test]
fn emg_envelope_recovers_the_commands_and_table4_is_reported() {
    let frames = 120;
    let cmds = smooth_commands(frames);
    let text = emg_csv(&cmds, 1000.0);
    let e = emg::read_csv(&text, None, &paper()).unwrap();
    assert_eq!(e.rate_hz, 1000.0);
    assert_eq!(e.names.len(), 8);
    let (env, rep) = emg::commands(&e, 60.0, 6.0, &paper()).unwrap();
    assert_eq!(rep.frames, frames);
    // The envelope (normalised to its maximum) follows the true command shape.
    for c in 0..NC {
        let a: Vec<f64> = cmds.iter().map(|u| u[c]).collect();
        let b: Vec<f64> = env.iter().map(|u| u[c]).collect();
        let r = facedyn_core::math::metrics::pearson(&a, &b);
        assert!(r > 0.9, "control {c}: envelope r {r}");
    }
    // Markers from the model driven by the true commands; invert; Table IV = r(EMG commands, inverted).
    let mut face = Face::new(&ModelConfig::with_muscles(MuscleSet::Paper)).unwrap();
    let model = face.model.clone();
    let mut pos = Vec::new();
    for u in &cmds {
        face.step_frame(u, 0.0).unwrap();
        pos.push(TRACKED.iter().map(|&v| face.state.x[v as usize]).collect::<Vec<_>>());
    }
    let jaw = vec![facedyn_core::JawPose::default(); frames];
    let r = invert(
        &model,
        &model.rest_state(),
        &Targets { nodes: &TRACKED, positions: &pos, jaw: &jaw },
        &InversionOptions::new(Solver::GaussNewton, Constraint::Bounds),
        &mut |_| true,
    )
    .unwrap();
    let table4: Vec<f64> = (0..NC)
        .map(|c| {
            facedyn_core::math::metrics::pearson(
                &env.iter().map(|u| u[c]).collect::<Vec<_>>(),
                &r.commands.iter().map(|u| u[c]).collect::<Vec<_>>(),
            )
        })
        .collect();
    let mean = table4.iter().sum::<f64>() / NC as f64;
    eprintln!("Table IV (synthetic EMG): {table4:.3?}, mean {mean:.3}");
    assert!(mean > 0.6, "Table IV mean r {mean}: {table4:?}");
}

#[test]
fn bad_emg_input_is_named() {
    for (text, needle) in [
        ("", "empty"),
        ("time,LLS,Foo\n0,1,2\n", "`Foo` is not a control"),
        ("time,LLS\n0,1\n0.001,x\n0.002,1\n0.003,1\n", "line 3"),
        ("time,LLS\n0,1\n0.001\n", "ragged"),
        ("LLS\n1\n2\n3\n4\n", "rate is unknown"),
        ("time,LLS\n0,1\n0,1\n0,1\n0,1\n", "does not increase"),
        ("time,LLS\n0,1\n", "at least 4"),
    ] {
        let e = emg::read_csv(text, None, &paper()).err().unwrap_or_else(|| panic!("accepted {text:?}")).to_string();
        assert!(e.contains(needle), "`{e}` lacks `{needle}`");
    }
    let e = emg::read_csv("time,LLS\n0,1\n0.001,2\n0.002,1\n0.003,2\n", None, &paper()).unwrap();
    assert!(emg::commands(&e, 60.0, 40.0, &paper()).unwrap_err().to_string().contains("cutoff"));
}

fn paper() -> Vec<String> {
    MuscleSet::Paper.controls()
}
