//! What the muscles can add to the jaw, measured without an inversion: the take replayed with every
//! command at zero (the jaw alone, as the data drive it), and the residual it leaves fitted frame by
//! frame by the muscles' own directions — each control's displacement of the tracked nodes, held at
//! [`DIRECTION_COMMAND`] from rest with the jaw at rest until it settles — with coefficients ≥ 0 (the
//! muscles pull) and of either sign (as if they could push). The gap between the two says whether the
//! misfit is the muscles' direction: a residual the muscles could take off only by pushing the skin
//! the other way is one no command in [0, 1] reaches, however strong the muscles are made. Linear (the
//! directions at rest): an estimate of what the muscles can do, not a fit of the model.
//!
//! Measured on the four AnimFace takes (`facedyn diagnose TAKE --held-out Mouth_UpR1,Mouth_DownR,Chin_R2`,
//! 2026-12-24, model 0.4.0; test part, talker's mm; inverted / the jaw alone / pulling / either sign /
//! the PCA floor): JawMoCap 1.94 / 1.88 / 1.84 / 1.34 / 0.42, CheeksMoCap 3.70 / 4.54 / 3.76 / 2.28 /
//! 0.80, EyebrowsMoCap 1.74 / 1.87 / 1.65 / 1.24 / 0.70, NoseMoCap 4.19 / 4.56 / 3.96 / 3.29 / 0.85: the
//! inversion lands near the pulling fit (the solver is not what limits it), a push would take
//! off a further 0.5–1.5 mm, and even that leaves 2–4 × the floor — the muscles' directions, not their
//! strength, are what the default face lacks for these takes.

use super::Study;
use crate::error::{CoreError, Result};
use crate::evaluation::floor::{frame_rms, median};
use crate::inversion::track::replay_nodes;
use crate::math::linalg::dense_cholesky_solve;
use crate::physics::model::JawPose;
use glam::DVec3;
use serde::Serialize;

/// The command a control's direction is taken at (its displacement is divided by it).
pub const DIRECTION_COMMAND: f64 = 0.3;

/// How long a control is held for its direction to settle, s (a step's response is 92–96 % there
/// after 0.67 s and 98–100 % after 1.33 s on the default face).
pub const DIRECTION_SETTLE_S: f64 = 1.5;

/// Coordinate-descent sweeps of the non-negative fit (each frame's, from zero).
const SWEEPS: usize = 400;

/// What the muscles can add to the jaw (talker's mm, the test part's frames, else every frame).
#[derive(Debug, Clone, Serialize)]
pub struct MuscleReach {
    /// The frames judged.
    pub frames: [usize; 2],
    /// The RMS median with every command at zero: the jaw alone.
    pub jaw_only_mm: Option<f64>,
    /// The jaw alone's residual fitted per frame by the muscles' directions, coefficients ≥ 0.
    pub pull_mm: Option<f64>,
    /// The same, coefficients of either sign.
    pub any_sign_mm: Option<f64>,
}

impl Study {
    /// What the muscles can add to the jaw on the test part (every frame without a split); needs a
    /// prepared recording with tracked markers.
    pub fn muscle_reach(&self) -> Result<MuscleReach> {
        let t = self.targets.tracked.len();
        if t == 0 || self.frames() == 0 {
            return Err(CoreError::arg("muscle reach", "no tracked marker: prepare a recording first"));
        }
        let frames = self.split.map_or(0..self.frames(), |s| s.test());
        let nodes: Vec<u32> = self.targets.tracked.iter().map(|p| p.1).collect();
        let scale = DVec3::from_array(self.targets.scale);
        let tm = |v: DVec3| v / scale * 1000.0;
        let m = self.model();
        let zero = vec![vec![0.0; m.nc()]; frames.end];
        let jaw_only = replay_nodes(m, &m.rest_state(), &zero, &self.targets.jaw[..frames.end], &nodes)?;
        let cols: Vec<Vec<DVec3>> =
            self.directions(&nodes)?.into_iter().map(|c| c.into_iter().map(tm).collect()).collect();
        let zeros = vec![DVec3::ZERO; t];
        let (mut alone, mut pull, mut any) = (Vec::new(), Vec::new(), Vec::new());
        for k in frames.clone() {
            let data: Vec<DVec3> = self.tracked_targets(k).into_iter().map(tm).collect();
            let jaw: Vec<DVec3> = jaw_only[k].iter().map(|v| tm(*v)).collect();
            alone.extend(frame_rms(&data, &jaw));
            let residual: Vec<DVec3> = data.iter().zip(&jaw).map(|(d, j)| *d - *j).collect();
            let present: Vec<usize> = (0..t).filter(|&j| residual[j].is_finite()).collect();
            let (ata, atr) = normal(&cols, &residual, &present);
            for (fit, out) in [(fit_pull(&ata, &atr), &mut pull), (fit_any(&ata, &atr), &mut any)] {
                let shown: Vec<DVec3> = (0..t).map(|j| residual[j] - combine(&cols, &fit, j)).collect();
                out.extend(frame_rms(&shown, &zeros));
            }
        }
        Ok(MuscleReach {
            frames: [frames.start, frames.end],
            jaw_only_mm: median(&mut alone),
            pull_mm: median(&mut pull),
            any_sign_mm: median(&mut any),
        })
    }

    /// Each control's displacement of `nodes` per unit command: held at [`DIRECTION_COMMAND`] from
    /// rest, the jaw at rest, for [`DIRECTION_SETTLE_S`] (m, model frame).
    fn directions(&self, nodes: &[u32]) -> Result<Vec<Vec<DVec3>>> {
        let m = self.model();
        let settle = (DIRECTION_SETTLE_S * m.config.integrator.frame_rate_hz).round().max(1.0) as usize;
        let jaw = vec![JawPose::default(); settle];
        (0..m.nc())
            .map(|c| {
                let mut u = vec![0.0; m.nc()];
                u[c] = DIRECTION_COMMAND;
                let run = replay_nodes(m, &m.rest_state(), &vec![u; settle], &jaw, nodes)?;
                let last = run.last().map_or(&[][..], |f| &f[..]);
                Ok(last.iter().zip(nodes).map(|(p, &v)| (*p - m.rest[v as usize]) / DIRECTION_COMMAND).collect())
            })
            .collect()
    }
}

/// Σ_c w_c cols[c][j].
fn combine(cols: &[Vec<DVec3>], w: &[f64], j: usize) -> DVec3 {
    cols.iter().zip(w).map(|(c, w)| c[j] * *w).sum()
}

/// The normal equations of the fit over the present markers: AᵀA (with a ridge of 1e-9 of its trace,
/// so that a control that moves none of them is still solvable) and Aᵀr.
fn normal(cols: &[Vec<DVec3>], r: &[DVec3], present: &[usize]) -> (Vec<f64>, Vec<f64>) {
    let c = cols.len();
    let mut ata = vec![0.0; c * c];
    let mut atr = vec![0.0; c];
    for a in 0..c {
        for b in 0..=a {
            let v: f64 = present.iter().map(|&j| cols[a][j].dot(cols[b][j])).sum();
            ata[a * c + b] = v;
            ata[b * c + a] = v;
        }
        atr[a] = present.iter().map(|&j| cols[a][j].dot(r[j])).sum();
    }
    let ridge = 1e-9 * (0..c).map(|a| ata[a * c + a]).sum::<f64>().max(1e-30);
    for a in 0..c {
        ata[a * c + a] += ridge;
    }
    (ata, atr)
}

/// The least-squares coefficients of either sign from the normal equations (zero when they cannot
/// be solved).
fn fit_any(ata: &[f64], atr: &[f64]) -> Vec<f64> {
    let (mut a, mut w) = (ata.to_vec(), atr.to_vec());
    if dense_cholesky_solve(&mut a, atr.len(), &mut w) {
        w
    } else {
        vec![0.0; atr.len()]
    }
}

/// The least-squares coefficients ≥ 0 from the normal equations, by cyclic coordinate descent (each
/// coordinate's exact minimum given the others, clipped at zero: converges for a positive definite
/// AᵀA). Hand-written: 20 unknowns, no library of the project's has a bounded least squares.
fn fit_pull(ata: &[f64], atr: &[f64]) -> Vec<f64> {
    let c = atr.len();
    let mut w = vec![0.0; c];
    for _ in 0..SWEEPS {
        let mut moved = 0.0f64;
        for a in 0..c {
            let g: f64 = (0..c).map(|b| ata[a * c + b] * w[b]).sum::<f64>() - atr[a];
            let next = (w[a] - g / ata[a * c + a]).max(0.0);
            moved = moved.max((next - w[a]).abs());
            w[a] = next;
        }
        if moved < 1e-9 {
            break;
        }
    }
    w
}
