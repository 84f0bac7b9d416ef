//! The explicit force pass of a substep (PM eq. 2): the tissue springs, the prisms' volume, the fascia's
//! restoration and the muscles summed into the workspace's force buffer, with each term's share of the
//! implicit matrix (`integrator.rs` says how the scheme uses it). Two parts run at once natively; the
//! springs and prisms are computed two at a time in two-lane arithmetic (`math/lanes.rs`), their forces
//! added in the springs' and prisms' order, so every result is the one-at-a-time sum to the bit.

use crate::math::lanes::{Vector3, F2, V2};
use crate::math::vector;
use crate::physics::forces::{
    add_muscle_forces, prism_volume_and_gradient, prism_volume_and_gradient_pair, spring_tension, MuscleDirections,
};
use crate::physics::integrator::{State, Workspace};
use crate::physics::model::Model;
use crate::physics::profile::{Lap, Phase};
use glam::DVec3;

/// Runs `a` and `b`: at once when called on a rayon worker thread (the CLI runs its commands on one; a
/// batch's files run on them), else one after the other — on a thread of its own (a segment of
/// `Study::invert_segments`, a test, a library caller outside a pool) and in the wasm module, which has
/// no threads. rayon::join called from outside a pool would hand both halves to the pool's workers and
/// block the caller on every substep; a segment already has a core of its own. They write disjoint
/// buffers, so the result does not depend on which way they ran.
#[inline]
fn join2(a: impl FnOnce() + Send, b: impl FnOnce() + Send) {
    #[cfg(not(target_arch = "wasm32"))]
    if rayon::current_thread_index().is_some() {
        rayon::join(a, b);
        return;
    }
    a();
    b();
}

impl Model {
    /// The forces into `ws.f`, in two parts that run at once natively (`join2`): the first
    /// `spring_split` springs into `f_a`; the other springs, the prisms, the fascia's restoration and
    /// the muscles into `f`; then f += f_a. The split is fixed by the model, not by the threads there
    /// are, so the sum (and every result) is the same bit for bit on one core, on two, in the wasm
    /// module, and under the profile (which runs the parts one after the other to time each).
    pub(crate) fn force_pass<L: Lap>(&self, ws: &mut Workspace, s: &State, shift: DVec3, lap: &mut L) {
        let nm = 2 * self.ns;
        let split = self.spring_split;
        let (f, f_a, fv, rot) = (&mut ws.f, &mut ws.f_a, &mut ws.fv, &ws.rot[..]);
        let part_a = |f_a: &mut [DVec3]| {
            f_a[..nm].iter_mut().for_each(|e| *e = DVec3::ZERO);
            self.spring_forces(0..split, &s.x, &s.v, f_a, self.dt);
        };
        if L::TIMED {
            part_a(f_a);
            self.force_part_b(s, rot, shift, f, &mut fv.dirs, lap);
        } else {
            join2(|| part_a(f_a), || self.force_part_b(s, rot, shift, f, &mut fv.dirs, &mut ()));
        }
        for k in 0..nm {
            f[k] += f_a[k];
        }
        lap.lap(Phase::Springs);
    }

    /// The force pass's second part into `f`: the springs from `spring_split` on, the prisms, the
    /// fascia's restoration and the muscles, telling `lap` as each ends.
    fn force_part_b<L: Lap>(
        &self,
        s: &State,
        rot: &[glam::DMat3],
        shift: DVec3,
        f: &mut [DVec3],
        dirs: &mut MuscleDirections,
        lap: &mut L,
    ) {
        let (xs, vs, h) = (&s.x[..], &s.v[..], self.dt);
        f[..2 * self.ns].iter_mut().for_each(|e| *e = DVec3::ZERO);
        self.spring_forces(self.spring_split..self.springs.i.len(), xs, vs, f, h);
        lap.lap(Phase::Springs);
        self.prism_forces(xs, vs, f, h);
        lap.lap(Phase::Prisms);
        self.restoration_forces(xs, rot, shift, f);
        lap.lap(Phase::Restoration);
        add_muscle_forces(self, f, xs, vs, &s.act, rot, dirs);
        lap.lap(Phase::Muscles);
    }

    /// Nodal restoration of the fascia nodes toward their rest place in the (jaw-rotated) skull frame,
    /// added to `f`.
    #[inline]
    fn restoration_forces(&self, xs: &[DVec3], rot: &[glam::DMat3], shift: DVec3, f: &mut [DVec3]) {
        let ns = self.ns;
        for vert in 0..ns {
            let k = ns + vert;
            let w = self.jaw.weight[vert];
            let target = if w > 0.0 {
                self.jaw.point + rot[vert] * (self.rest[k] - self.jaw.point) + shift * w
            } else {
                self.rest[k]
            };
            f[k] += (target - xs[k]) * self.restoration_k[vert];
        }
    }

    /// The tension and damping forces of springs `range` (ids into `self.springs`) added to `f`: the
    /// springs between mobile nodes, then those anchored on the skull (`Model::mobile_springs`).
    #[inline]
    fn spring_forces(&self, range: std::ops::Range<usize>, x: &[DVec3], v: &[DVec3], f: &mut [DVec3], h: f64) {
        debug_assert!(
            x.len() == 3 * self.ns
                && v.len() == 3 * self.ns
                && f.len() == 3 * self.ns
                && range.end <= self.springs.i.len()
        );
        let mid = self.mobile_springs.clamp(range.start, range.end);
        self.spring_run::<true>(range.start..mid, x, v, f, h);
        self.spring_run::<false>(mid..range.end, x, v, f, h);
    }

    /// [`Model::spring_forces`] of springs `range`, all between mobile nodes (`MOBILE`: the force acts
    /// on both ends) or all anchored (on the first end only, the second being a skull node). Two
    /// springs at a time in two-lane arithmetic (`math::lanes`: each lane the one-spring formula's
    /// bits; the tension law, with its branches and logarithm, per spring), their forces added in
    /// the springs' order, as one at a time.
    #[inline(always)]
    fn spring_run<const MOBILE: bool>(
        &self,
        range: std::ops::Range<usize>,
        x: &[DVec3],
        v: &[DVec3],
        f: &mut [DVec3],
        h: f64,
    ) {
        let sp = &self.springs;
        let (r, beta, eps_c) = (self.damping, self.dermal_beta, self.dermal_eps_c);
        // SAFETY (all unchecked accesses below): every spring end is a node id < 3·ns, checked when
        // the model was built (`Model::new`), and x, v, f all have 3·ns entries (asserted by the
        // caller in debug builds); q and q + 1 < range.end ≤ the springs' count.
        let ends = |q: usize| unsafe { (*sp.i.get_unchecked(q) as usize, *sp.j.get_unchecked(q) as usize) };
        let tension = |q: usize, l: f64| unsafe {
            spring_tension(*sp.law.get_unchecked(q), *sp.k.get_unchecked(q), *sp.rest.get_unchecked(q), l, beta, eps_c)
        };
        let damping = |q: usize| if MOBILE { r + h * unsafe { *self.k_implicit.get_unchecked(q) } } else { r };
        let mut q = range.start;
        while q + 1 < range.end {
            let ((i0, j0), (i1, j1)) = (ends(q), ends(q + 1));
            unsafe {
                let at = |a: &[DVec3], n0: usize, n1: usize| V2::pack(*a.get_unchecked(n0), *a.get_unchecked(n1));
                let (xi, xj, vi, vj) = (at(x, i0, i1), at(x, j0, j1), at(v, i0, i1), at(v, j0, j1));
                let d = xj - xi;
                let l = d.dot(d).sqrt();
                let tl = F2([tension(q, l.0[0]), tension(q + 1, l.0[1])]).div(l);
                let fi = d.mul(tl) + (vj - vi).mul(F2([damping(q), damping(q + 1)]));
                if MOBILE {
                    *f.get_unchecked_mut(i0) += fi.lane(0);
                    *f.get_unchecked_mut(j0) -= fi.lane(0);
                    *f.get_unchecked_mut(i1) += fi.lane(1);
                    *f.get_unchecked_mut(j1) -= fi.lane(1);
                } else {
                    let hk = F2([h * *self.k_implicit.get_unchecked(q), h * *self.k_implicit.get_unchecked(q + 1)]);
                    let fi = fi - vi.mul(hk);
                    *f.get_unchecked_mut(i0) += fi.lane(0);
                    *f.get_unchecked_mut(i1) += fi.lane(1);
                }
            }
            q += 2;
        }
        if q < range.end {
            let (i, j) = ends(q);
            unsafe {
                let (xi, xj, vi, vj) =
                    (*x.get_unchecked(i), *x.get_unchecked(j), *v.get_unchecked(i), *v.get_unchecked(j));
                let d = xj - xi;
                let l = vector::length(d);
                let fi = d * (tension(q, l) / l) + (vj - vi) * damping(q);
                if MOBILE {
                    *f.get_unchecked_mut(i) += fi;
                    *f.get_unchecked_mut(j) -= fi;
                } else {
                    *f.get_unchecked_mut(i) += fi - vi * (h * *self.k_implicit.get_unchecked(q));
                }
            }
        }
    }

    /// The prisms' volume-preservation forces, with their share of the implicit matrix, added to `f`
    /// (two prisms at a time: [`prism_volume_and_gradient_pair`]; their forces are added in the
    /// prisms' order, as one at a time).
    #[inline]
    fn prism_forces(&self, x: &[DVec3], v: &[DVec3], f: &mut [DVec3], h: f64) {
        let nm = 2 * self.ns;
        let kv = self.volume_modulus;
        if kv <= 0.0 {
            return;
        }
        debug_assert!(x.len() == 3 * self.ns && v.len() == 3 * self.ns && f.len() == 3 * self.ns);
        // SAFETY: every prism corner is a node id < 3·ns, checked when the model was built
        // (`Model::new`), and x, v, f all have 3·ns entries.
        let corners = |p: &[u32; 6]| p.map(|k| unsafe { *x.get_unchecked(k as usize) });
        let apply = |f: &mut [DVec3], p: &[u32; 6], vol: f64, g: &[DVec3; 6], v0: f64, w: f64| {
            let s_ = -kv * (vol - v0) / v0;
            // the implicit matrix's share for this prism: −h K̃ v with K̃ its complete-graph Laplacian
            let mut vsum = DVec3::ZERO;
            for &n in p {
                if (n as usize) < nm {
                    vsum += unsafe { *v.get_unchecked(n as usize) };
                }
            }
            let hw = h * w;
            for c in 0..6 {
                let n = p[c] as usize;
                if n < nm {
                    unsafe {
                        *f.get_unchecked_mut(n) += g[c] * s_ - (*v.get_unchecked(n) * 6.0 - vsum) * hw;
                    }
                }
            }
        };
        let (prisms, v0, w) = (&self.prisms, &self.prism_rest_volume, &self.prism_pair_k);
        let pairs = prisms.len() / 2;
        for q in 0..pairs {
            let (a, b) = (2 * q, 2 * q + 1);
            let (vol, g) = prism_volume_and_gradient_pair(&corners(&prisms[a]), &corners(&prisms[b]));
            apply(f, &prisms[a], vol[0], &g[0], v0[a], w[a]);
            apply(f, &prisms[b], vol[1], &g[1], v0[b], w[b]);
        }
        if prisms.len() % 2 == 1 {
            let a = prisms.len() - 1;
            let (vol, g) = prism_volume_and_gradient(&corners(&prisms[a]));
            apply(f, &prisms[a], vol, &g, v0[a], w[a]);
        }
    }
}
