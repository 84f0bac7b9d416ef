//! The muscles' force-velocity damping taken implicitly (`integrator.implicit_muscle_damping` for the
//! linear muscles on the fascia, `integrator.implicit_sphincter_damping` for the sphincters on it): the
//! coupling of their terms through the implicit matrix, computed once when the model is built, and the
//! Woodbury correction of each substep's velocity step (see [`Model::implicit_muscles`]). The scheme
//! itself is in `integrator.rs`.

use crate::physics::forces::{term_weights, MuscleDirections};
use crate::physics::model::Model;
use glam::DVec3;

/// The muscles' lines of action and force-velocity rates this substep, and the implicit correction's
/// scratch: the active muscles, their small system, its right-hand side, the correction over the nodes.
#[derive(Debug, Clone)]
pub(crate) struct ForceVelocityScratch {
    pub(crate) dirs: MuscleDirections,
    active: Vec<usize>,
    small: Vec<f64>,
    rhs: Vec<f64>,
    corr: Vec<DVec3>,
}

impl ForceVelocityScratch {
    /// Sized for `model`'s muscles.
    pub(crate) fn new(model: &Model) -> Self {
        let n = model.muscles.len();
        ForceVelocityScratch {
            dirs: MuscleDirections::new(model),
            active: Vec::with_capacity(n),
            small: vec![0.0; n * n],
            rhs: vec![0.0; n],
            corr: vec![DVec3::ZERO; model.n_mobile()],
        }
    }
}

impl Model {
    /// Computes [`Model::term_coupling`] (one solve per term of a muscle whose damping is implicit; the
    /// other terms' rows and columns stay zero, never read) when some muscle's damping is implicit
    /// (which ones is `MuscleDirections::implicit`'s to say).
    pub(crate) fn with_muscle_coupling(mut self) -> Self {
        let dirs = MuscleDirections::new(&self);
        if !dirs.implicit.contains(&true) {
            return self;
        }
        let nm = self.n_mobile();
        let owner: Vec<(usize, usize)> = (0..self.muscles.len())
            .flat_map(|m| (0..dirs.term_start[m + 1] - dirs.term_start[m]).map(move |t| (m, t)))
            .collect();
        let n = owner.len();
        let mut work = vec![DVec3::ZERO; self.factor.order()];
        let mut col = vec![DVec3::ZERO; nm];
        let mut c = vec![0.0; n * n];
        let (mut response, mut row) = (Vec::new(), vec![u32::MAX; n]);
        for (j, &(mj, tj)) in owner.iter().enumerate().filter(|(_, o)| dirs.implicit[o.0]) {
            col.iter_mut().for_each(|e| *e = DVec3::ZERO);
            for (k, w) in term_weights(&self.muscles[mj], tj, nm) {
                col[k].x += w;
            }
            self.factor.solve3(&mut col, &mut work);
            if self.muscles[mj].origin.is_none() {
                row[j] = (response.len() / nm) as u32;
                response.extend(col.iter().map(|e| e.x));
            }
            for (i, &(mi, ti)) in owner.iter().enumerate().filter(|(_, o)| dirs.implicit[o.0]) {
                c[i * n + j] = term_weights(&self.muscles[mi], ti, nm).map(|(k, w)| w * col[k].x).sum();
            }
        }
        for i in 0..n {
            for j in 0..i {
                let m = 0.5 * (c[i * n + j] + c[j * n + i]);
                c[i * n + j] = m;
                c[j * n + i] = m;
            }
        }
        self.term_coupling = c;
        self.term_response = response;
        self.term_row = row;
        self
    }

    /// The muscles' force-velocity damping made implicit along their lines of action u, on the step
    /// already solved with A alone (`y` = A⁻¹ b on entry, the corrected Δv on return), by the Woodbury
    /// identity so that the constant factor still serves: (A + U H Uᵀ)⁻¹ b = y − A⁻¹ U z,
    /// (H⁻¹ + Uᵀ A⁻¹ U) z = Uᵀ y, with H = h ∂F/∂l̇ per active muscle. Uᵀ A⁻¹ U is built from the
    /// muscles' terms (`MuscleDirections::term_start`): Σ (dᵢ·dⱼ) wᵢᵀ A⁻¹ wⱼ with the weights' coupling
    /// precomputed and the directions d of the present shape (a first version scaled the rest state's
    /// Uᵀ A⁻¹ U by |u|; under real commands the mismatch, as the lines of action turned, blew the
    /// inversions up: EyebrowsMoCap at frame 141, none in 300 frames with the exact coupling).
    /// ∂F/∂l̇ is the Hill curve's secant ([`crate::physics::hill::HillCurves::force_and_rate`]): tens of kg/s at
    /// full activity over a few nodes of 0.23 g, which an explicit step of 2.8 ms could not carry —
    /// every control held at full command chattered at the Nyquist rate (0.13–0.94 m/s at its
    /// insertion after 0.5 s, measured 2026-12-16) where the linear muscles now come to rest
    /// (≤ 0.003 m/s, LAO+ZYG's fascia still creeping at 0.16 m/s). One more sparse solve and a system
    /// of the active muscles' size per substep — or, when only sphincters are active and implicit (the
    /// whole face's default), their terms' precomputed responses A⁻¹ wₜ scaled and summed instead of
    /// the solve (`Model::term_response`; the NoseMoCap inversion 6 % faster, 2026-12-18). Like the
    /// rest of the scheme this changes how a step is taken, not a steady state.
    ///
    /// The sphincters on the fascia are implicit since model 0.4.0 (`implicit_sphincter_damping`, with
    /// `implicit_factor` 1.5; at 0.5, 2026-12-16, their residual motion halved, 0.40 → 0.24 and
    /// 0.53 → 0.17 m/s, but CheeksMoCap's inversion still diverged, at frame 446). Tried and left
    /// explicit, each for what it did (2026-12-16): the muscles inside the skin (implicit, the palpebral
    /// orbicularis at full command lowers the lid 0.4 mm, not 7: the blink came from the chatter), the
    /// force-length slope beside the damping (two short muscles on the nose wing at full command blew
    /// up), a sphincter's tension across its bends (an isotropic implicit share of t/ℓ per segment made
    /// the upper lip's midline run away).
    pub(crate) fn implicit_muscles(&self, ws: &mut ForceVelocityScratch, y: &mut [DVec3], work: &mut [DVec3], h: f64) {
        if self.term_coupling.is_empty() {
            return; // `integrator.implicit_muscle_damping` and `implicit_sphincter_damping` off
        }
        let nm = self.n_mobile();
        let n = self.muscles.len();
        ws.active.clear();
        ws.active.extend((0..n).filter(|&m| ws.dirs.rate[m] > 0.0));
        let k = ws.active.len();
        if k == 0 {
            return;
        }
        for (r, &m) in ws.active.iter().enumerate() {
            ws.rhs[r] =
                ws.dirs.of(m).iter().filter(|e| (e.0 as usize) < nm).map(|&(q, d, w)| (d * w).dot(y[q as usize])).sum();
        }
        let s = &mut ws.small[..k * k];
        let nt = ws.dirs.term_dir.len();
        let ts = &ws.dirs.term_start;
        for (r, &mr) in ws.active.iter().enumerate() {
            for (c, &mc) in ws.active.iter().enumerate().take(r + 1) {
                let mut acc = 0.0;
                for p in ts[mr]..ts[mr + 1] {
                    let dp = ws.dirs.term_dir[p];
                    let row = &self.term_coupling[p * nt..(p + 1) * nt];
                    for q in ts[mc]..ts[mc + 1] {
                        acc += dp.dot(ws.dirs.term_dir[q]) * row[q];
                    }
                }
                s[r * k + c] = acc;
            }
        }
        for (r, &mr) in ws.active.iter().enumerate() {
            s[r * k + r] += 1.0 / (h * ws.dirs.rate[mr]);
        }
        if !crate::math::linalg::dense_cholesky_solve(s, k, &mut ws.rhs[..k]) {
            return;
        }
        if !self.term_response.is_empty() && ws.active.iter().all(|&m| self.muscles[m].origin.is_none()) {
            // only sphincters: A⁻¹ U z from their terms' precomputed responses (`Model::term_response`)
            for (r, &m) in ws.active.iter().enumerate() {
                for p in ts[m]..ts[m + 1] {
                    let c = ws.dirs.term_dir[p] * ws.rhs[r];
                    let row = &self.term_response[self.term_row[p] as usize * nm..][..nm];
                    for (f, &a) in y.iter_mut().zip(row) {
                        *f -= c * a;
                    }
                }
            }
            return;
        }
        ws.corr.iter_mut().for_each(|e| *e = DVec3::ZERO);
        for (r, &m) in ws.active.iter().enumerate() {
            for &(q, d, w) in ws.dirs.of(m) {
                if (q as usize) < nm {
                    ws.corr[q as usize] += d * (w * ws.rhs[r]);
                }
            }
        }
        self.factor.solve3(&mut ws.corr, work);
        for (f, c) in y.iter_mut().zip(ws.corr.iter()) {
            *f -= *c;
        }
    }
}

#[cfg(test)]
mod sphincter_response_tests {
    use crate::physics::config::ModelConfig;
    use crate::physics::model::Model;

    /// The sphincters' correction from their precomputed responses (`Model::term_response`) is the
    /// second sparse solve's, up to rounding: the lips' orbicularis held at full command for 10 frames.
    #[test]
    fn the_precomputed_sphincter_responses_give_the_second_solves_step() {
        let fast = Model::new(&ModelConfig::default()).unwrap();
        assert!(!fast.term_response.is_empty());
        let mut slow = fast.clone();
        slow.term_response.clear();
        let mut u = vec![0.0; fast.nc()];
        for name in ["OOS", "OOI"] {
            u[fast.control_names().iter().position(|n| n == name).unwrap()] = 1.0;
        }
        let run = |m: &Model| {
            let (mut ws, mut s) = (m.workspace(), m.rest_state());
            for _ in 0..10 {
                m.step_frame(&mut ws, &mut s, &u, 0.0).unwrap();
            }
            s.x
        };
        let (a, b) = (run(&fast), run(&slow));
        let moved = a.iter().zip(&fast.rest).map(|(x, r)| (*x - *r).length()).fold(0.0, f64::max);
        let diff = a.iter().zip(&b).map(|(x, y)| (*x - *y).length()).fold(0.0, f64::max);
        assert!(
            moved > 1e-3 && diff < 1e-9 * moved.max(1.0) + 1e-10,
            "moved {moved} m, the two ways differ by {diff} m"
        );
    }
}
