//! Derivative-free and least-squares minimisers for the per-frame inversion (PM section I.C).
//!
//! - [`powell`]: Powell's direction set with Brent line minimisation, after Numerical Recipes in C
//!   (2nd ed.) §10.5 (powell, linmin) and §10.1–10.3 (mnbrak, brent), MODEL.md 7.1–7.2, with an
//!   optional box handled in the line search (the feasible step interval, as scipy's bounded Powell).
//! - [`gauss_newton`]: bounded Gauss-Newton / Levenberg-Marquardt on a residual vector (`track.rs`
//!   supplies the Jacobian and reuses it from frame to frame).
//!
//! Evaluations are counted by the objective (the problem wrapper), not by the solvers.

pub mod track;

/// Something to minimise. A failed evaluation (a diverging simulation) returns +∞.
pub trait Objective {
    /// Cost at `x`.
    fn cost(&mut self, x: &[f64]) -> f64;
}

impl<F: FnMut(&[f64]) -> f64> Objective for F {
    fn cost(&mut self, x: &[f64]) -> f64 {
        self(x)
    }
}

fn clean(f: f64) -> f64 {
    if f.is_nan() {
        f64::INFINITY
    } else {
        f
    }
}

fn sign(a: f64, b: f64) -> f64 {
    if b >= 0.0 {
        a.abs()
    } else {
        -a.abs()
    }
}

/// NR mnbrak: from a and b, a triple (a, b, c) with f(b) below f(a) and f(c). Returns
/// (a, b, c, fa, fb, fc). `max_evals` bounds the search (a flat or unbounded function).
pub fn bracket(f: &mut dyn FnMut(f64) -> f64, mut a: f64, mut b: f64, max_evals: usize) -> (f64, f64, f64, f64, f64, f64) {
    const GOLD: f64 = 1.618034;
    const GLIMIT: f64 = 100.0;
    const TINY: f64 = 1e-20;
    let mut fa = clean(f(a));
    let mut fb = clean(f(b));
    if fb > fa {
        std::mem::swap(&mut a, &mut b);
        std::mem::swap(&mut fa, &mut fb);
    }
    let mut c = b + GOLD * (b - a);
    let mut fc = clean(f(c));
    let mut evals = 3;
    while fb > fc && evals < max_evals {
        let r = (b - a) * (fb - fc);
        let q = (b - c) * (fb - fa);
        let mut u = b - ((b - c) * q - (b - a) * r) / (2.0 * sign((q - r).abs().max(TINY), q - r));
        let ulim = b + GLIMIT * (c - b);
        let mut fu;
        if (b - u) * (u - c) > 0.0 {
            fu = clean(f(u));
            evals += 1;
            if fu < fc {
                return (b, u, c, fb, fu, fc);
            } else if fu > fb {
                return (a, b, u, fa, fb, fu);
            }
            u = c + GOLD * (c - b);
            fu = clean(f(u));
            evals += 1;
        } else if (c - u) * (u - ulim) > 0.0 {
            fu = clean(f(u));
            evals += 1;
            if fu < fc {
                b = c;
                c = u;
                u = c + GOLD * (c - b);
                fb = fc;
                fc = fu;
                fu = clean(f(u));
                evals += 1;
            }
        } else if (u - ulim) * (ulim - c) >= 0.0 {
            u = ulim;
            fu = clean(f(u));
            evals += 1;
        } else {
            u = c + GOLD * (c - b);
            fu = clean(f(u));
            evals += 1;
        }
        a = b;
        b = c;
        c = u;
        fa = fb;
        fb = fc;
        fc = fu;
    }
    (a, b, c, fa, fb, fc)
}

/// NR brent on the interval [a, b] starting from x (with f(x) = fx): parabolic interpolation with golden
/// sections, fractional tolerance `tol`. Returns (x_min, f_min).
pub fn brent(f: &mut dyn FnMut(f64) -> f64, a: f64, b: f64, x: f64, fx: f64, tol: f64, max_iter: usize) -> (f64, f64) {
    const CGOLD: f64 = 0.3819660;
    const ZEPS: f64 = 1e-10;
    let (mut a, mut b) = (a.min(b), a.max(b));
    let (mut x, mut w, mut v) = (x, x, x);
    let (mut fx, mut fw, mut fv) = (fx, fx, fx);
    let (mut d, mut e): (f64, f64) = (0.0, 0.0);
    for _ in 0..max_iter {
        let xm = 0.5 * (a + b);
        let tol1 = tol * x.abs() + ZEPS;
        let tol2 = 2.0 * tol1;
        if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        if e.abs() > tol1 {
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            let etemp = e;
            e = d;
            if p.abs() >= (0.5 * q * etemp).abs() || p <= q * (a - x) || p >= q * (b - x) {
                e = if x >= xm { a - x } else { b - x };
                d = CGOLD * e;
            } else {
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = sign(tol1, xm - x);
                }
            }
        } else {
            e = if x >= xm { a - x } else { b - x };
            d = CGOLD * e;
        }
        let u = if d.abs() >= tol1 { x + d } else { x + sign(tol1, d) };
        let fu = clean(f(u));
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            v = w;
            w = x;
            x = u;
            fv = fw;
            fw = fx;
            fx = fu;
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                v = w;
                w = u;
                fv = fw;
                fw = fu;
            } else if fu <= fv || v == x || v == w {
                v = u;
                fv = fu;
            }
        }
    }
    (x, fx)
}

/// Options for [`powell`].
#[derive(Debug, Clone)]
pub struct PowellOptions {
    /// Fractional tolerance on the cost decrease of a sweep (NR's ftol). Default 1e-8.
    pub ftol: f64,
    /// Fractional tolerance of the line searches (NR linmin's TOL = 2e-4).
    pub line_tol: f64,
    /// Iteration cap (NR ITMAX = 200).
    pub max_iter: usize,
    /// Optional box: lower and upper bound per variable.
    pub bounds: Option<(Vec<f64>, Vec<f64>)>,
}

impl Default for PowellOptions {
    fn default() -> Self {
        PowellOptions { ftol: 1e-8, line_tol: 2e-4, max_iter: 200, bounds: None }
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
}

/// Line minimisation of `obj` from `p` along `dir`; updates `p`, scales `dir` by the step, returns f.
fn linmin(obj: &mut dyn Objective, p: &mut [f64], dir: &mut [f64], fp: f64, opt: &PowellOptions) -> f64 {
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
pub fn powell(obj: &mut dyn Objective, x0: &[f64], direc: Option<Vec<Vec<f64>>>, opt: &PowellOptions) -> PowellResult {
    let n = x0.len();
    let mut xi = direc.filter(|d| d.len() == n && d.iter().all(|r| r.len() == n && r.iter().all(|v| v.is_finite()))).unwrap_or_else(|| {
        (0..n).map(|i| (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect()).collect()
    });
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
    for it in 0..opt.max_iter {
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
        }
        if 2.0 * (fp - fret) <= opt.ftol * (fp.abs() + fret.abs()) + 1e-25 {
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
    }
    PowellResult { x: p, f: fret, iters, direc: xi }
}

/// Solves the small symmetric positive definite system A x = b (dense Cholesky, n ≤ a few dozen).
/// Returns None when A is not positive definite.
pub fn solve_spd(a: &[f64], b: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            if i == j {
                if !(s > 0.0) {
                    return None;
                }
                l[i * n + i] = s.sqrt();
            } else {
                l[i * n + j] = s / l[j * n + j];
            }
        }
    }
    let mut y = b.to_vec();
    for i in 0..n {
        for k in 0..i {
            y[i] -= l[i * n + k] * y[k];
        }
        y[i] /= l[i * n + i];
    }
    for i in (0..n).rev() {
        for k in i + 1..n {
            y[i] -= l[k * n + i] * y[k];
        }
        y[i] /= l[i * n + i];
    }
    Some(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rosen(x: &[f64]) -> f64 {
        x.windows(2).map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2)).sum()
    }

    #[test]
    fn brent_finds_a_parabola_minimum() {
        let mut f = |x: f64| (x - 0.7).powi(2) + 3.0;
        let (a, b, c, _, fb, _) = bracket(&mut f, 0.0, 1.0, 50);
        let (x, fx) = brent(&mut f, a, c, b, fb, 1e-8, 100);
        assert!((x - 0.7).abs() < 1e-6 && (fx - 3.0).abs() < 1e-12, "{x} {fx}");
    }

    #[test]
    fn powell_minimises_a_quadratic_exactly() {
        let mut evals = 0;
        let mut f = |x: &[f64]| {
            evals += 1;
            let (a, b, c) = (x[0] - 1.0, x[1] + 2.0, x[2] - 0.5);
            3.0 * a * a + 2.0 * b * b + c * c + a * b + 0.5 * b * c
        };
        let r = powell(&mut f, &[0.0, 0.0, 0.0], None, &PowellOptions::default());
        assert!((r.x[0] - 1.0).abs() < 1e-5 && (r.x[1] + 2.0).abs() < 1e-5 && (r.x[2] - 0.5).abs() < 1e-5, "{:?}", r.x);
        assert!(r.f < 1e-10);
        assert!(evals < 400, "{evals} evaluations");
    }

    #[test]
    fn powell_solves_rosenbrock_2d_and_7d() {
        let r = powell(&mut |x: &[f64]| rosen(x), &[-1.2, 1.0], None, &PowellOptions { ftol: 1e-12, ..Default::default() });
        assert!((r.x[0] - 1.0).abs() < 1e-4 && (r.x[1] - 1.0).abs() < 1e-4, "{:?}", r.x);
        let r = powell(&mut |x: &[f64]| rosen(x), &[0.0; 7], None, &PowellOptions { ftol: 1e-14, max_iter: 2000, ..Default::default() });
        assert!(r.x.iter().all(|v| (v - 1.0).abs() < 1e-3), "{:?} f={}", r.x, r.f);
    }

    #[test]
    fn powell_respects_a_box() {
        // unconstrained minimum at (2, -1); box [0,1]² → minimum at (1, 0)
        let f = |x: &[f64]| (x[0] - 2.0).powi(2) + (x[1] + 1.0).powi(2) + 0.3 * x[0] * x[1];
        let mut seen_outside = false;
        let mut g = |x: &[f64]| {
            if x.iter().any(|v| *v < 0.0 || *v > 1.0) {
                seen_outside = true;
            }
            f(x)
        };
        let r = powell(&mut g, &[0.5, 0.5], None, &PowellOptions { bounds: Some((vec![0.0; 2], vec![1.0; 2])), ..Default::default() });
        assert!((r.x[0] - 1.0).abs() < 1e-4 && r.x[1].abs() < 1e-4, "{:?}", r.x);
        assert!(!seen_outside, "an evaluation left the box");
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
