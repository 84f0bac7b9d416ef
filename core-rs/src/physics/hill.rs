//! Hill-type muscle curves and the activation filter of PM eq. (1).
//!
//! Force of a muscle of maximum isometric force F_max, normalised length l̃ = l / l_opt and normalised
//! velocity ṽ = l̇ / (v_max l_opt), driven by activity a (the filtered EMG M of eq. 1):
//!
//! F = F_max [ a · f_L(l̃) · f_V(ṽ) + f_PE(l̃) ]
//!
//! Curves (OpenSim Thelen 2003 constants, docs/model-notes.md §3.2):
//! - active force-length f_L = exp(−(l̃ − 1)² / γ);
//! - passive f_PE = (exp(k_PE (l̃ − 1)/ε₀) − 1) / (exp(k_PE) − 1) for l̃ > 1, else 0;
//! - force-velocity, shortening (ṽ ≤ 0): f_V = (1 + ṽ)/(1 − ṽ/A_f), 0 below ṽ = −1; lengthening (ṽ > 0):
//!   f_V = 1 + (F_len − 1) ṽ / (ṽ + b) with b = (F_len − 1) A_f/(1 + A_f), which makes f_V C¹ at 0
//!   (slope 1 + 1/A_f from both sides) and saturates at F_len.
//!
//! The activity a may be negative: PM's unconstrained inversion allowed negative "filtered EMG", and the
//! force is linear in a so that the constraint modes of the inversion mean what they say.

use crate::physics::config::HillConfig;

/// Hill curves with their constants.
#[derive(Debug, Clone, Copy)]
pub struct HillCurves {
    gamma: f64,
    k_pe: f64,
    eps0: f64,
    a_f: f64,
    f_len: f64,
    b: f64,
    pe_den: f64,
}

impl HillCurves {
    /// Curves from the config's constants.
    pub fn new(c: &HillConfig) -> Self {
        HillCurves {
            gamma: c.gamma,
            k_pe: c.k_pe,
            eps0: c.eps0,
            a_f: c.a_f,
            f_len: c.f_len,
            b: (c.f_len - 1.0) * c.a_f / (1.0 + c.a_f),
            pe_den: libm::exp(c.k_pe) - 1.0,
        }
    }

    /// Active force-length f_L(l̃) and its derivative.
    pub fn active_fl(&self, l: f64) -> (f64, f64) {
        let d = l - 1.0;
        let f = libm::exp(-d * d / self.gamma);
        (f, -2.0 * d / self.gamma * f)
    }

    /// Passive force-length f_PE(l̃) and its derivative.
    pub fn passive_fl(&self, l: f64) -> (f64, f64) {
        if l <= 1.0 {
            return (0.0, 0.0);
        }
        let s = self.k_pe / self.eps0;
        let e = libm::exp(s * (l - 1.0));
        ((e - 1.0) / self.pe_den, s * e / self.pe_den)
    }

    /// Force-velocity f_V(ṽ) and its derivative.
    pub fn fv(&self, v: f64) -> (f64, f64) {
        if v <= -1.0 {
            (0.0, 0.0)
        } else if v <= 0.0 {
            let den = 1.0 - v / self.a_f;
            ((1.0 + v) / den, (den + (1.0 + v) / self.a_f) / (den * den))
        } else {
            let den = v + self.b;
            (1.0 + (self.f_len - 1.0) * v / den, (self.f_len - 1.0) * self.b / (den * den))
        }
    }

    /// Normalised muscle force F / F_max for activity `a`, normalised length and velocity.
    #[inline]
    pub fn force(&self, a: f64, l: f64, v: f64) -> f64 {
        self.force_and_rate(a, l, v).0
    }

    /// [`Self::force`] and its secant rate with the normalised velocity, a · f_L · (f_V(v) − 1)/v (the
    /// tangent a · f_L · f_V′(0) at v = 0).
    ///
    /// The secant, not the tangent: the integrator damps the step with it, and F(v) = F(0) + rate · v
    /// then holds exactly at the present velocity and stays a damping (≥ 0, f_V increasing) where the
    /// curve saturates — where the tangent is 0 and a step would flip between full shortening and full
    /// lengthening.
    #[inline]
    pub fn force_and_rate(&self, a: f64, l: f64, v: f64) -> (f64, f64) {
        let (fl, _) = self.active_fl(l);
        let (fv, dfv) = self.fv(v);
        let (pe, _) = self.passive_fl(l);
        let secant = if v.abs() > 1e-9 { (fv - 1.0) / v } else { dfv };
        (a * fl * fv + pe, a * fl * secant)
    }
}

/// The critically damped second-order activation filter of PM eq. (1), τ² M̈ + 2τ Ṁ + M = M̄, written as
/// two identical first-order lags y' = (M̄ − y)/τ, M' = (y − M)/τ and discretised exactly for a command
/// M̄ held constant over the step (docs/model-notes.md §5), so it has no step-size restriction.
#[derive(Debug, Clone, Copy)]
pub struct ActivationFilter {
    /// e^(−Δt/τ)
    a: f64,
    /// (Δt/τ) e^(−Δt/τ)
    b: f64,
}

impl ActivationFilter {
    /// Filter for step `dt` (s) and time constant `tau` (s).
    pub fn new(dt: f64, tau: f64) -> Self {
        let a = libm::exp(-dt / tau);
        ActivationFilter { a, b: dt / tau * a }
    }

    /// Advances one step with command `u`; `y` is the first lag's state, `m` the output M.
    #[inline]
    pub fn step(&self, u: f64, y: &mut f64, m: &mut f64) {
        let y0 = *y;
        *y = u + (y0 - u) * self.a;
        *m = u + (*m - u) * self.a + (y0 - u) * self.b;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filter_step_response_is_exact() {
        let tau = 0.015;
        let dt = 1.0 / 60.0 / 7.0;
        let f = ActivationFilter::new(dt, tau);
        let (mut y, mut m) = (0.0, 0.0);
        for k in 1..=400 {
            f.step(1.0, &mut y, &mut m);
            let t = k as f64 * dt;
            let exact = 1.0 - (-t / tau).exp() * (1.0 + t / tau);
            assert!((m - exact).abs() < 1e-9, "k={k} m={m} exact={exact}");
        }
    }

    #[test]
    fn filter_after_one_frame_reaches_30_percent() {
        // docs/model-notes.md §1.2 [D]: a step has reached 30.5 % after one 60 Hz frame.
        let f = ActivationFilter::new(1.0 / 60.0, 0.015);
        let (mut y, mut m) = (0.0, 0.0);
        f.step(1.0, &mut y, &mut m);
        assert!((m - 0.305).abs() < 0.001, "{m}");
    }

    #[test]
    fn curve_derivatives_match_finite_differences() {
        let c = HillCurves::new(&HillConfig::default());
        let h = 1e-6;
        for k in 0..200 {
            let l = 0.5 + k as f64 * 0.00537;
            let v = -0.97 + k as f64 * 0.0111;
            if (l - 1.0).abs() < 1e-3 || v.abs() < 1e-3 {
                continue; // the passive curve and f_V change formula there
            }
            for (name, f) in [
                ("active_fl", &(|x: f64| c.active_fl(x)) as &dyn Fn(f64) -> (f64, f64)),
                ("passive_fl", &|x: f64| c.passive_fl(x)),
            ] {
                let fd = (f(l + h).0 - f(l - h).0) / (2.0 * h);
                assert!((fd - f(l).1).abs() < 1e-6 * (1.0 + fd.abs()), "{name} at {l}: fd {fd} vs {}", f(l).1);
            }
            let fd = (c.fv(v + h).0 - c.fv(v - h).0) / (2.0 * h);
            assert!((fd - c.fv(v).1).abs() < 1e-5 * (1.0 + fd.abs()), "fv at {v}: fd {fd} vs {}", c.fv(v).1);
        }
    }

    #[test]
    fn fv_is_c1_at_zero_and_unit_at_rest() {
        let c = HillCurves::new(&HillConfig::default());
        assert_eq!(c.fv(0.0).0, 1.0);
        let left = c.fv(-1e-12).1;
        let right = c.fv(1e-12).1;
        assert!((left - right).abs() < 1e-6, "{left} {right}");
        assert_eq!(c.active_fl(1.0), (1.0, 0.0));
        assert_eq!(c.passive_fl(1.0).0, 0.0);
        // passive force reaches 1 at the strain eps0
        assert!((c.passive_fl(1.6).0 - 1.0).abs() < 1e-12);
    }
}
