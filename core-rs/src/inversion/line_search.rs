//! One-dimensional minimisation for Powell's line searches: NR's `mnbrak` (bracketing) and `brent`
//! (parabolic interpolation with golden sections), Numerical Recipes in C, 2nd ed., §10.1–10.2.
//! A NaN cost is read as +∞ (a failed evaluation), so a diverging simulation never wins a comparison.

/// NaN → +∞.
pub(crate) fn clean(f: f64) -> f64 {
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
pub fn bracket(
    f: &mut dyn FnMut(f64) -> f64,
    mut a: f64,
    mut b: f64,
    max_evals: usize,
) -> (f64, f64, f64, f64, f64, f64) {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brent_finds_a_parabola_minimum() {
        let mut f = |x: f64| (x - 0.7).powi(2) + 3.0;
        let (a, b, c, _, fb, _) = bracket(&mut f, 0.0, 1.0, 50);
        let (x, fx) = brent(&mut f, a, c, b, fb, 1e-8, 100);
        assert!((x - 0.7).abs() < 1e-6 && (fx - 3.0).abs() < 1e-12, "{x} {fx}");
    }

    #[test]
    fn bracket_walks_downhill_to_a_far_minimum() {
        // the minimum at 40 lies far beyond the first step [0, 1]: mnbrak must expand to contain it
        let mut f = |x: f64| (x - 40.0).powi(2);
        let (a, b, c, fa, fb, fc) = bracket(&mut f, 0.0, 1.0, 60);
        assert!(a.min(c) < 40.0 && a.max(c) > 40.0, "({a}, {b}, {c})");
        assert!(fb <= fa && fb <= fc);
    }

    #[test]
    fn nan_costs_never_win() {
        // NaN to the right of 0.5: the minimum found is the finite one on the left
        let mut f = |x: f64| if x > 0.5 { f64::NAN } else { (x - 0.2).powi(2) };
        let f01 = f(0.1);
        let (x, fx) = brent(&mut f, 0.0, 1.0, 0.1, f01, 1e-8, 100);
        assert!((x - 0.2).abs() < 1e-5 && fx.is_finite(), "{x} {fx}");
    }
}
