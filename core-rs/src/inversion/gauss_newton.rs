//! Bounded Gauss-Newton / Levenberg-Marquardt on a residual vector, with a Jacobian carried between
//! calls and kept current by Broyden's rank-one update (the per-frame inversion reuses it from frame to
//! frame and recomputes it by finite differences only after repeated rejected steps).
//!
//! Each iteration solves the damped normal equations (JᵀJ + λ diag(JᵀJ)) δ = −Jᵀr over the variables
//! not held at an active bound (a variable at a bound whose step points outwards is fixed and the
//! system solved again), projects the step into the box and accepts it when the cost decreases.

use super::problem::{Problem, Residuals};
use super::Termination;

/// Options for [`gauss_newton`].
#[derive(Debug, Clone)]
pub struct GaussNewtonOptions {
    /// Box on every variable, `None` for none.
    pub bounds: Option<(f64, f64)>,
    /// Stop once the sum of squares of the first `tol_rows` residuals is at most `tol_cost`.
    pub tol_cost: f64,
    /// Rows counted by `tol_cost` (the tracking rows; regularisation rows follow them).
    pub tol_rows: usize,
    /// Also update the Jacobian from rejected steps (their residuals are a secant along the step too).
    pub broyden_on_reject: bool,
    /// Rejected steps with a carried-over Jacobian before it is recomputed by finite differences.
    pub rejects_before_refresh: usize,
    /// Forward-difference step (variable units). The face's commands use 1e-3.
    pub fd_step: f64,
    /// Stop (converged) before evaluating a step whose predicted relative decrease of the cost, by the
    /// linear model |r + J δ|², is below this — from the second iteration on (the first step of a call is
    /// always tried: a Jacobian carried from the last call may be stale). 0 = off.
    pub min_predicted_decrease: f64,
    /// Apply `min_predicted_decrease` from the first iteration too: the call starts where a step with
    /// this Jacobian has just been taken (`predict.rs`), so it is not stale.
    pub stop_from_first: bool,
}

impl Default for GaussNewtonOptions {
    fn default() -> Self {
        GaussNewtonOptions {
            bounds: None,
            tol_cost: 0.0,
            tol_rows: usize::MAX,
            broyden_on_reject: true,
            rejects_before_refresh: 4,
            fd_step: 1e-3,
            min_predicted_decrease: 0.0,
            stop_from_first: false,
        }
    }
}

/// Result of [`gauss_newton`].
#[derive(Debug, Clone)]
pub struct GaussNewtonResult {
    /// The best point.
    pub x: Vec<f64>,
    /// Its residuals.
    pub r: Vec<f64>,
    /// Its cost Σ r².
    pub cost: f64,
    /// Iterations.
    pub iters: usize,
    /// Why it stopped.
    pub termination: Termination,
}

/// Forward-difference Jacobian (rows × n, row-major) at `x` whose residuals are `r0`; a step that would
/// leave the box goes the other way. `None` when an evaluation fails or changes the residual count.
pub fn finite_difference_jacobian<P: Residuals>(
    pb: &mut Problem<P>,
    x: &[f64],
    r0: &[f64],
    opt: &GaussNewtonOptions,
) -> Option<Vec<f64>> {
    let n = x.len();
    let mut j = vec![0.0; r0.len() * n];
    let mut rr = Vec::new();
    for c in 0..n {
        let h = opt.fd_step;
        let mut xp = x.to_vec();
        xp[c] = match opt.bounds {
            Some((_, hi)) if x[c] + h > hi => x[c] - h,
            _ => x[c] + h,
        };
        let dh = xp[c] - x[c];
        if !pb.residuals(&xp, &mut rr) || rr.len() != r0.len() {
            return None;
        }
        for i in 0..r0.len() {
            j[i * n + c] = (rr[i] - r0[i]) / dh;
        }
    }
    Some(j)
}

/// Solves the small symmetric positive definite system A x = b (n × n, row-major; its lower triangle
/// is read) by [`crate::math::linalg::dense_cholesky_solve`] on copies. None when A is not positive definite.
pub fn solve_spd(a: &[f64], b: &[f64], n: usize) -> Option<Vec<f64>> {
    let (mut s, mut x) = (a[..n * n].to_vec(), b[..n].to_vec());
    crate::math::linalg::dense_cholesky_solve(&mut s, n, &mut x).then_some(x)
}

/// The damped, box-aware Gauss-Newton step from `x` with residuals `r` and Jacobian `j` (m × n).
pub(crate) fn damped_step(j: &[f64], r: &[f64], x: &[f64], lambda: f64, bounds: Option<(f64, f64)>) -> Vec<f64> {
    let (n, m) = (x.len(), r.len());
    let mut free = vec![true; n];
    let mut step = vec![0.0; n];
    for _pass in 0..n {
        let idx: Vec<usize> = (0..n).filter(|&c| free[c]).collect();
        let nf = idx.len();
        if nf == 0 {
            break;
        }
        let mut h = vec![0.0; nf * nf];
        let mut g = vec![0.0; nf];
        for i in 0..m {
            for (a, &ca) in idx.iter().enumerate() {
                let ja = j[i * n + ca];
                g[a] -= ja * r[i];
                for (b, &cb) in idx.iter().enumerate() {
                    h[a * nf + b] += ja * j[i * n + cb];
                }
            }
        }
        let scale = (0..nf).map(|a| h[a * nf + a]).fold(0.0, f64::max).max(1e-30);
        for a in 0..nf {
            h[a * nf + a] += lambda * h[a * nf + a] + 1e-12 * scale;
        }
        let Some(d) = solve_spd(&h, &g, nf) else { break };
        step.iter_mut().for_each(|s| *s = 0.0);
        let mut changed = false;
        for (a, &c) in idx.iter().enumerate() {
            step[c] = d[a];
            if let Some((lo, hi)) = bounds {
                if (x[c] <= lo && d[a] < 0.0) || (x[c] >= hi && d[a] > 0.0) {
                    free[c] = false;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
        step.iter_mut().zip(&free).for_each(|(s, f)| {
            if !f {
                *s = 0.0
            }
        });
    }
    step
}

/// Minimises Σ r(x)² from `x0` (inside the box) whose residuals `r0` were just evaluated by `pb` (and
/// accepted). `jac` is the Jacobian carried from the last call (recomputed when absent or of another
/// size) and is left current for the next. Stops on the problem's budget (checked before each
/// iteration), a relative decrease below 1e-3, a predicted one below `min_predicted_decrease`, a
/// negligible step, or damping past 1e6.
pub fn gauss_newton<P: Residuals>(
    pb: &mut Problem<P>,
    x0: Vec<f64>,
    r0: Vec<f64>,
    jac: &mut Option<Vec<f64>>,
    opt: &GaussNewtonOptions,
) -> GaussNewtonResult {
    let n = x0.len();
    let clamp = |v: f64| match opt.bounds {
        Some((lo, hi)) => v.clamp(lo, hi),
        None => v,
    };
    let (mut x, mut r) = (x0, r0);
    let mut cost = r.iter().map(|v| v * v).sum::<f64>();
    let m = r.len();
    let mut fresh = false;
    if jac.as_ref().is_none_or(|j| j.len() != m * n) {
        *jac = finite_difference_jacobian(pb, &x, &r, opt);
        fresh = true;
    }
    let mut lambda = 1e-9;
    let mut rejected = 0;
    let mut rn = Vec::new();
    let mut iters = 0;
    let tracked_cost = |r: &[f64]| r[..opt.tol_rows.min(r.len())].iter().map(|v| v * v).sum::<f64>();
    let termination = loop {
        if !pb.has_budget() {
            break Termination::MaxEvaluations;
        }
        if !(cost > 0.0 && tracked_cost(&r) > opt.tol_cost) {
            break Termination::TargetReached;
        }
        iters += 1;
        let Some(j) = jac.as_ref() else { break Termination::JacobianFailed };
        let d = damped_step(j, &r, &x, lambda, opt.bounds);
        let xn: Vec<f64> = (0..n).map(|c| clamp(x[c] + d[c])).collect();
        let dx: Vec<f64> = (0..n).map(|c| xn[c] - x[c]).collect();
        let dn = dx.iter().map(|v| v * v).sum::<f64>();
        if dn < 1e-24 {
            break Termination::SmallStep;
        }
        if opt.min_predicted_decrease > 0.0 && (iters > 1 || opt.stop_from_first) {
            // the step the linear model says is not worth a simulation
            let pred: f64 = (0..m).map(|i| (r[i] + (0..n).map(|c| j[i * n + c] * dx[c]).sum::<f64>()).powi(2)).sum();
            if (cost - pred) / cost < opt.min_predicted_decrease {
                break Termination::Converged;
            }
        }
        let ok = pb.residuals(&xn, &mut rn) && rn.len() == m;
        let cn = if ok { rn.iter().map(|v| v * v).sum::<f64>() } else { f64::INFINITY };
        if ok && opt.broyden_on_reject || cn < cost {
            // Broyden's rank-one update keeps J current for the next step and call; a rejected step's
            // residuals are information about J too (a secant along dx)
            if let Some(jm) = jac.as_mut() {
                for i in 0..m {
                    let pred: f64 = (0..n).map(|c| jm[i * n + c] * dx[c]).sum();
                    let corr = (rn[i] - r[i] - pred) / dn;
                    for c in 0..n {
                        jm[i * n + c] += corr * dx[c];
                    }
                }
            }
        }
        if cn < cost {
            let rel = (cost - cn) / cost;
            x = xn;
            std::mem::swap(&mut r, &mut rn);
            cost = cn;
            pb.accept();
            lambda = (lambda / 3.0).max(1e-12);
            if rel < 1e-3 {
                break Termination::Converged;
            }
        } else if !fresh && rejected + 1 >= opt.rejects_before_refresh {
            // repeated rejections with a carried-over Jacobian: refresh it (n evaluations)
            *jac = finite_difference_jacobian(pb, &x, &r, opt);
            fresh = true;
        } else if !fresh {
            rejected += 1;
            lambda = (lambda * 100.0).max(1e-3);
        } else {
            lambda *= 10.0;
            if lambda > 1e6 {
                break Termination::DampingLimit;
            }
        }
    };
    GaussNewtonResult { x, r, cost, iters, termination }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock as residuals: r = (10 (y − x²), 1 − x).
    struct Rosen;
    impl Residuals for Rosen {
        fn residuals(&mut self, x: &[f64], r: &mut Vec<f64>) -> bool {
            r.clear();
            r.extend_from_slice(&[10.0 * (x[1] - x[0] * x[0]), 1.0 - x[0]]);
            true
        }
    }

    /// A linear least-squares problem A x − b whose unconstrained minimum (2, −1) lies outside [0, 1]².
    struct Quad;
    impl Residuals for Quad {
        fn residuals(&mut self, x: &[f64], r: &mut Vec<f64>) -> bool {
            r.clear();
            r.extend_from_slice(&[x[0] - 2.0, x[1] + 1.0, 0.3 * (x[0] + x[1] - 1.0)]);
            true
        }
    }

    fn solve<P: Residuals>(p: P, x0: &[f64], opt: &GaussNewtonOptions, budget: usize) -> (GaussNewtonResult, usize) {
        let mut pb = Problem::new(p, budget);
        let mut r0 = Vec::new();
        assert!(pb.residuals(x0, &mut r0));
        let mut jac = None;
        let res = gauss_newton(&mut pb, x0.to_vec(), r0, &mut jac, opt);
        (res, pb.evals())
    }

    #[test]
    fn gauss_newton_solves_rosenbrock() {
        // fd Jacobian refreshed whenever Broyden's goes stale; a loose relative stop is not used here
        let opt = GaussNewtonOptions { fd_step: 1e-7, ..Default::default() };
        let mut x = vec![-1.2, 1.0];
        let mut evals = 0;
        for _ in 0..30 {
            let (r, e) = solve(Rosen, &x, &opt, 200);
            evals += e;
            x = r.x;
            if r.cost < 1e-20 {
                break;
            }
        }
        assert!((x[0] - 1.0).abs() < 1e-6 && (x[1] - 1.0).abs() < 1e-6, "{x:?} after {evals} evaluations");
    }

    #[test]
    fn gauss_newton_stops_on_a_bound_of_a_bounded_quadratic() {
        let opt = GaussNewtonOptions { bounds: Some((0.0, 1.0)), fd_step: 1e-6, ..Default::default() };
        let (r, _) = solve(Quad, &[0.5, 0.5], &opt, 100);
        // on the box the minimum is (1, 0): both variables at a bound
        assert!((r.x[0] - 1.0).abs() < 1e-9 && r.x[1].abs() < 1e-9, "{:?} {:?}", r.x, r.termination);
        assert!(matches!(r.termination, Termination::SmallStep | Termination::Converged), "{:?}", r.termination);
        // without the box, the exact minimum of the (linear) problem in a few steps
        let (r, evals) = solve(Quad, &[0.5, 0.5], &GaussNewtonOptions { fd_step: 1e-6, ..Default::default() }, 100);
        let expect = [2.0, -1.0];
        assert!(r.x.iter().zip(expect).all(|(a, b)| (a - b).abs() < 1e-6), "{:?}", r.x);
        assert!(evals <= 8, "{evals} evaluations for a linear problem");
    }

    #[test]
    fn the_budget_ends_the_run_with_its_reason() {
        let (r, evals) = solve(Rosen, &[-1.2, 1.0], &GaussNewtonOptions::default(), 4);
        assert_eq!(r.termination, Termination::MaxEvaluations);
        assert!(evals <= 4 + 2, "{evals}: at most one iteration past the budget");
    }

    #[test]
    fn a_zero_residual_is_reached_and_reported() {
        let (r, _) = solve(Quad, &[2.0, -1.0], &GaussNewtonOptions::default(), 10);
        assert_eq!(r.termination, Termination::TargetReached);
        assert_eq!(r.iters, 0);
    }

    #[test]
    fn dense_spd_solve() {
        let a = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let x = [1.0, -2.0, 0.5];
        let b: Vec<f64> = (0..3).map(|i| (0..3).map(|j| a[i * 3 + j] * x[j]).sum()).collect();
        let s = solve_spd(&a, &b, 3).unwrap();
        for k in 0..3 {
            assert!((s[k] - x[k]).abs() < 1e-12);
        }
        assert!(solve_spd(&[1.0, 2.0, 2.0, 1.0], &[1.0, 1.0], 2).is_none());
    }
}
