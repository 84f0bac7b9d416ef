//! Powell's direction-set method with Brent line minimisation, after Numerical Recipes in C (2nd ed.)
//! §10.5 (`powell`, `linmin`), with an optional box handled in the line search: the step along a
//! direction is limited to the feasible interval, as scipy's bounded Powell does.

use super::line_search::{bracket, brent, clean};
use super::problem::{CostFunction, Problem};
use super::Termination;

/// Options for [`powell`].
#[derive(Debug, Clone)]
pub struct PowellOptions {
    /// Fractional tolerance on the cost decrease of a sweep (NR's ftol). Default 1e-8.
    pub ftol: f64,
    /// Fractional tolerance of the line searches. Default 1e-6 (NR linmin's TOL is 2e-4; why 1e-6 is
    /// used: [`InversionOptions::powell_line_tol`](super::track::InversionOptions::powell_line_tol)).
    pub line_tol: f64,
    /// Iteration cap (NR ITMAX = 200).
    pub max_iter: usize,
    /// Optional box: lower and upper bound per variable.
    pub bounds: Option<(Vec<f64>, Vec<f64>)>,
}

impl Default for PowellOptions {
    fn default() -> Self {
        PowellOptions { ftol: 1e-8, line_tol: 1e-6, max_iter: 200, bounds: None }
    }
}

/// Result of [`powell`].
#[derive(Debug, Clone)]
pub struct PowellResult {
    /// Minimiser.
    pub x: Vec<f64>,
    /// Cost there.
    pub f: f64,
    /// Iterations (sweeps).
    pub iters: usize,
    /// Final direction set (rows), to warm-start the next frame.
    pub direc: Vec<Vec<f64>>,
    /// Why it stopped.
    pub termination: Termination,
}

/// Line minimisation of `obj` from `p` along `dir`; updates `p`, scales `dir` by the step, returns f.
fn linmin<P: CostFunction>(obj: &mut Problem<P>, p: &mut [f64], dir: &mut [f64], fp: f64, opt: &PowellOptions) -> f64 {
    let n = p.len();
    let base = p.to_vec();
    let mut trial = vec![0.0; n];
    let mut phi = |t: f64| {
        for k in 0..n {
            trial[k] = base[k] + t * dir[k];
        }
        obj.cost(&trial)
    };
    let (t, f) = match &opt.bounds {
        None => {
            let (a, b, c, _fa, fb, _fc) = bracket(&mut phi, 0.0, 1.0, 60);
            brent(&mut phi, a, c, b, fb, opt.line_tol, 100)
        }
        Some((lo, hi)) => {
            // the feasible interval of steps along dir
            let (mut tmin, mut tmax) = (f64::NEG_INFINITY, f64::INFINITY);
            for k in 0..n {
                if dir[k] > 0.0 {
                    tmin = tmin.max((lo[k] - base[k]) / dir[k]);
                    tmax = tmax.min((hi[k] - base[k]) / dir[k]);
                } else if dir[k] < 0.0 {
                    tmin = tmin.max((hi[k] - base[k]) / dir[k]);
                    tmax = tmax.min((lo[k] - base[k]) / dir[k]);
                }
            }
            if !(tmax > tmin) || !tmin.is_finite() || !tmax.is_finite() {
                (0.0, fp)
            } else {
                let (t, f) = brent(&mut phi, tmin, tmax, 0.0f64.clamp(tmin, tmax), fp, opt.line_tol, 100);
                if f < fp {
                    (t, f)
                } else {
                    (0.0, fp)
                }
            }
        }
    };
    let (t, f) = if f <= fp { (t, f) } else { (0.0, fp) };
    for k in 0..n {
        dir[k] *= t;
        p[k] += dir[k];
    }
    if let Some((lo, hi)) = &opt.bounds {
        for k in 0..n {
            p[k] = p[k].clamp(lo[k], hi[k]);
        }
    }
    f
}

/// Powell's direction-set method (NR §10.5) from `x0`, with an optional initial direction set.
pub fn powell<P: CostFunction>(
    obj: &mut Problem<P>,
    x0: &[f64],
    direc: Option<Vec<Vec<f64>>>,
    opt: &PowellOptions,
) -> PowellResult {
    let n = x0.len();
    let mut xi = direc
        .filter(|d| d.len() == n && d.iter().all(|r| r.len() == n && r.iter().all(|v| v.is_finite())))
        .unwrap_or_else(|| (0..n).map(|i| (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect()).collect());
    // a direction that collapsed (a line search that could not move, e.g. against a bound) would make
    // the set lose rank: put the unit vector back in its place
    for (i, d) in xi.iter_mut().enumerate() {
        if d.iter().map(|v| v * v).sum::<f64>() < 1e-20 {
            *d = (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect();
        }
    }
    let mut p = x0.to_vec();
    let mut fret = clean(obj.cost(&p));
    let mut pt = p.clone();
    let mut iters = 0;
    let mut termination = Termination::MaxIterations;
    // Past the budget every cost is +∞ and nothing can move any more: stopping there returns the same
    // point as sweeping on, and says why.
    'sweeps: for it in 0..opt.max_iter {
        iters = it + 1;
        let fp = fret;
        let (mut ibig, mut del) = (0, 0.0);
        for i in 0..n {
            let mut d = xi[i].clone();
            let fptt = fret;
            fret = linmin(obj, &mut p, &mut d, fret, opt);
            if fptt - fret > del {
                del = fptt - fret;
                ibig = i;
            }
            if obj.exhausted() {
                termination = Termination::MaxEvaluations;
                break 'sweeps;
            }
        }
        if 2.0 * (fp - fret) <= opt.ftol * (fp.abs() + fret.abs()) + 1e-25 {
            termination = Termination::Converged;
            break;
        }
        let mut ptt: Vec<f64> = (0..n).map(|k| 2.0 * p[k] - pt[k]).collect();
        if let Some((lo, hi)) = &opt.bounds {
            for k in 0..n {
                ptt[k] = ptt[k].clamp(lo[k], hi[k]);
            }
        }
        let mut xit: Vec<f64> = (0..n).map(|k| p[k] - pt[k]).collect();
        pt.copy_from_slice(&p);
        let fptt = clean(obj.cost(&ptt));
        if fptt < fp {
            let t = 2.0 * (fp - 2.0 * fret + fptt) * (fp - fret - del).powi(2) - del * (fp - fptt).powi(2);
            if t < 0.0 {
                fret = linmin(obj, &mut p, &mut xit, fret, opt);
                // NR replaces the direction of largest decrease by the new one; skip it when the line
                // search did not move (t = 0 scales the new direction to zero: the set would lose rank)
                if xit.iter().map(|v| v * v).sum::<f64>() > 1e-24 {
                    xi[ibig] = xi[n - 1].clone();
                    xi[n - 1] = xit;
                }
            }
        }
        if obj.exhausted() {
            termination = Termination::MaxEvaluations;
            break;
        }
    }
    PowellResult { x: p, f: fret, iters, direc: xi, termination }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rosen(x: &[f64]) -> f64 {
        x.windows(2).map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2)).sum()
    }

    fn run(f: impl FnMut(&[f64]) -> f64, x0: &[f64], opt: &PowellOptions, budget: usize) -> (PowellResult, usize) {
        let mut p = Problem::new(f, budget);
        let r = powell(&mut p, x0, None, opt);
        (r, p.evals())
    }

    #[test]
    fn powell_minimises_a_quadratic_exactly() {
        let f = |x: &[f64]| {
            let (a, b, c) = (x[0] - 1.0, x[1] + 2.0, x[2] - 0.5);
            3.0 * a * a + 2.0 * b * b + c * c + a * b + 0.5 * b * c
        };
        let (r, evals) = run(f, &[0.0, 0.0, 0.0], &PowellOptions::default(), 10_000);
        assert!((r.x[0] - 1.0).abs() < 1e-5 && (r.x[1] + 2.0).abs() < 1e-5 && (r.x[2] - 0.5).abs() < 1e-5, "{:?}", r.x);
        assert!(r.f < 1e-10);
        assert!(evals < 400, "{evals} evaluations");
        assert_eq!(r.termination, Termination::Converged);
    }

    #[test]
    fn powell_solves_rosenbrock_2d_and_7d() {
        let (r, _) = run(rosen, &[-1.2, 1.0], &PowellOptions { ftol: 1e-12, ..Default::default() }, 100_000);
        assert!((r.x[0] - 1.0).abs() < 1e-4 && (r.x[1] - 1.0).abs() < 1e-4, "{:?}", r.x);
        let (r, _) =
            run(rosen, &[0.0; 7], &PowellOptions { ftol: 1e-14, max_iter: 2000, ..Default::default() }, 1_000_000);
        assert!(r.x.iter().all(|v| (v - 1.0).abs() < 1e-3), "{:?} f={}", r.x, r.f);
        assert_eq!(r.termination, Termination::Converged);
    }

    #[test]
    fn powell_respects_a_box_on_a_bounded_quadratic() {
        // unconstrained minimum at (2, -1); box [0,1]² → minimum at (1, 0)
        let f = |x: &[f64]| (x[0] - 2.0).powi(2) + (x[1] + 1.0).powi(2) + 0.3 * x[0] * x[1];
        let mut seen_outside = false;
        let g = |x: &[f64]| {
            if x.iter().any(|v| *v < 0.0 || *v > 1.0) {
                seen_outside = true;
            }
            f(x)
        };
        let (r, _) = run(
            g,
            &[0.5, 0.5],
            &PowellOptions { bounds: Some((vec![0.0; 2], vec![1.0; 2])), ..Default::default() },
            10_000,
        );
        assert!((r.x[0] - 1.0).abs() < 1e-4 && r.x[1].abs() < 1e-4, "{:?}", r.x);
        assert!(!seen_outside, "an evaluation left the box");
    }

    #[test]
    fn a_capped_run_says_so_and_keeps_its_best_point() {
        let (r, evals) = run(rosen, &[-1.2, 1.0], &PowellOptions { ftol: 1e-14, ..Default::default() }, 30);
        assert_eq!(r.termination, Termination::MaxEvaluations);
        assert_eq!(evals, 30);
        assert!(r.f.is_finite() && r.f < rosen(&[-1.2, 1.0]), "f {}", r.f);
        assert!((rosen(&r.x) - r.f).abs() < 1e-12, "the point returned is the one whose cost is reported");
    }

    #[test]
    fn the_iteration_cap_is_reported() {
        let (r, _) =
            run(rosen, &[-1.2, 1.0], &PowellOptions { ftol: 1e-30, max_iter: 2, ..Default::default() }, 100_000);
        assert_eq!((r.termination, r.iters), (Termination::MaxIterations, 2));
    }
}
