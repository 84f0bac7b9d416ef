//! The force laws, beside the Hill curves of [`crate::physics::hill`]: the tissue springs (linear and
//! biphasic in tension, logarithmic in compression, PM eq. 2 and the dermal-fatty law), the prisms'
//! volume (its geometry in [`crate::math::prism`]), and the muscles acting on their insertion zones.

pub use crate::math::prism::{prism_volume, prism_volume_and_gradient, prism_volume_and_gradient_pair};
use crate::math::vector;
use crate::physics::model::{law, Model};
use glam::DVec3;

/// Tension (N) of a spring of law `lw`, constant `k` (N/m, α for the biphasic law), rest length `l0`,
/// length `l` (m): k l⁰ ln(l/l⁰) in compression (→ −∞ as l → 0); in tension k (l − l⁰), or for the
/// biphasic law k l⁰ ε up to the strain `eps_c` and l⁰ (k ε_c + β (ε − ε_c)) beyond it.
#[inline(always)]
pub fn spring_tension(lw: u8, k: f64, l0: f64, l: f64, beta: f64, eps_c: f64) -> f64 {
    if l < l0 {
        k * l0 * libm::log(l / l0)
    } else if lw == law::LINEAR {
        k * (l - l0)
    } else {
        let e = (l - l0) / l0;
        if e <= eps_c {
            k * l0 * e
        } else {
            l0 * (k * eps_c + beta * (e - eps_c))
        }
    }
}

/// Energy (J) stored in a spring of [`spring_tension`]'s law at length `l`.
pub fn spring_energy(lw: u8, k: f64, l0: f64, l: f64, beta: f64, eps_c: f64) -> f64 {
    if l < l0 {
        k * l0 * (l * libm::log(l / l0) - l + l0)
    } else if lw == law::LINEAR {
        0.5 * k * (l - l0).powi(2)
    } else {
        let lc = l0 * (1.0 + eps_c);
        if l <= lc {
            0.5 * k * (l - l0).powi(2)
        } else {
            0.5 * k * (lc - l0).powi(2) + k * (lc - l0) * (l - lc) + 0.5 * beta * (l - lc).powi(2)
        }
    }
}

/// Each muscle's line of action over the nodes and how fast its force grows with its lengthening speed:
/// what the integrator needs to treat the force-velocity term implicitly.
///
/// Muscle m's force on the nodes is F·u (entries `start[m]..start[m + 1]` of `entries`: a linear
/// muscle's zone nodes, each its weight times its unit direction toward the origin; a sphincter's
/// chain nodes, minus the gradient of the chain's length, one entry per segment end) and its lengthening
/// speed is −u·v (plus the origin's own motion). `rate[m]` = ∂F/∂l̇ (N·s/m) this substep: the Hill
/// force-velocity slope, a damping of F_max·a·f_L·f_V′/(v_max l_opt) along u, tens of kg/s at full
/// activity — over a few nodes of 0.23 g, far beyond what an explicit step of milliseconds can carry
/// (it chattered at the Nyquist rate, ±2 mm at the modiolus, before it was made implicit).
#[derive(Debug, Clone)]
pub struct MuscleDirections {
    /// (node id, unit direction, signed weight) per entry, u = direction × weight; a skull node's
    /// entry (an anchored sphincter end) has weight zero. (Direction and weight apart so that the
    /// force is summed as it always was: the default model's results stay bit for bit.)
    pub entries: Vec<(u32, DVec3, f64)>,
    /// Muscle m's entries are `start[m]..start[m + 1]`.
    pub start: Vec<usize>,
    /// ∂F/∂l̇ per muscle (N·s/m); 0 when the muscle is off or its activity is negative.
    pub rate: Vec<f64>,
    /// Whether the muscle's damping is made implicit (a muscle on the fascia alone: a linear one under
    /// `integrator.implicit_muscle_damping`, a sphincter under `integrator.implicit_sphincter_damping`;
    /// see `Model::implicit_muscles` in `muscle_damping.rs`).
    pub implicit: Vec<bool>,
    /// u split into terms that each have one direction over one fixed weight vector: a linear
    /// muscle's zone (its nodes' mean direction toward the origin), a sphincter's segments (each its
    /// own direction, on the difference of its two zones). Muscle m's terms are
    /// `term_start[m]..term_start[m + 1]`; `term_dir` their directions now. With the weights' coupling
    /// through A⁻¹ precomputed, Uᵀ A⁻¹ U follows the present shape at the cost of a few dot products.
    pub term_start: Vec<usize>,
    /// The terms' directions now.
    pub term_dir: Vec<DVec3>,
}

impl MuscleDirections {
    /// Sized for `model`'s muscles (all zero).
    pub fn new(model: &Model) -> Self {
        let (mut start, mut term_start) = (vec![0], vec![0]);
        for m in &model.muscles {
            let (entries, terms) = match m.origin {
                Some(_) => (m.zones[0].nodes.len(), 1),
                None => (m.zones.windows(2).map(|w| w[0].nodes.len() + w[1].nodes.len()).sum(), m.zones.len() - 1),
            };
            start.push(start[start.len() - 1] + entries);
            term_start.push(term_start[term_start.len() - 1] + terms);
        }
        let ns = model.ns;
        MuscleDirections {
            entries: vec![(0, DVec3::ZERO, 0.0); start[start.len() - 1]],
            rate: vec![0.0; model.muscles.len()],
            term_dir: vec![DVec3::ZERO; term_start[term_start.len() - 1]],
            start,
            term_start,
            implicit: model
                .muscles
                .iter()
                .map(|m| {
                    let i = &model.config.integrator;
                    (if m.origin.is_some() { i.implicit_muscle_damping } else { i.implicit_sphincter_damping })
                        && m.zones.iter().all(|z| z.nodes.iter().all(|&n| n as usize >= ns))
                })
                .collect(),
        }
    }

    /// Muscle m's entries.
    pub fn of(&self, m: usize) -> &[(u32, DVec3, f64)] {
        &self.entries[self.start[m]..self.start[m + 1]]
    }
}

/// Term `t` of muscle `m` (see [`MuscleDirections::term_start`]) as weights over the mobile nodes:
/// a linear muscle's zone, or sphincter segment t + 1's first zone minus its second.
pub fn term_weights(m: &crate::physics::model::Muscle, t: usize, nm: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
    fn zone(z: &crate::physics::model::Zone, sign: f64) -> impl Iterator<Item = (usize, f64)> + '_ {
        z.nodes.iter().zip(&z.weights).map(move |(&n, &w)| (n as usize, sign * w))
    }
    let first = zone(&m.zones[t], 1.0);
    let second = m.origin.is_none().then(|| zone(&m.zones[t + 1], -1.0)).into_iter().flatten();
    first.chain(second).filter(move |e| e.0 < nm)
}

/// Fills muscle `m`'s entries of u and its terms' directions at positions `x` (see
/// [`MuscleDirections`]) and returns its length and lengthening speed (m, m/s).
fn line_of_action(
    model: &Model,
    m: &crate::physics::model::Muscle,
    x: &[DVec3],
    v: &[DVec3],
    out: &mut [(u32, DVec3, f64)],
    terms: &mut [DVec3],
) -> (f64, f64) {
    let nm = model.n_mobile();
    match m.origin {
        Some(o) => {
            let z = &m.zones[0];
            let c = Model::zone_point(z, x);
            let cv = Model::zone_point(z, v);
            let (xo, vo) = (x[o as usize], v[o as usize]);
            let d = c - xo;
            let l = vector::length(d);
            let mut mean = DVec3::ZERO;
            for ((&n, &w), e) in z.nodes.iter().zip(&z.weights).zip(out.iter_mut()) {
                *e = (n, vector::normalize_or_zero(xo - x[n as usize]), w);
                mean += e.1 * w;
            }
            terms[0] = mean;
            (l, d.dot(cv - vo) / l)
        }
        None => {
            let (mut len, mut ldot) = (0.0, 0.0);
            let mut prev = Model::zone_point(&m.zones[0], x);
            let mut prev_v = Model::zone_point(&m.zones[0], v);
            let mut k = 0;
            for q in 1..m.zones.len() {
                let p = Model::zone_point(&m.zones[q], x);
                let pv = Model::zone_point(&m.zones[q], v);
                let d = p - prev;
                let l = vector::length(d);
                len += l;
                ldot += d.dot(pv - prev_v) / l;
                let e = vector::normalize_or_zero(d);
                terms[q - 1] = e;
                for (zq, sign) in [(q - 1, 1.0), (q, -1.0)] {
                    let z = &m.zones[zq];
                    for (&n, &w) in z.nodes.iter().zip(&z.weights) {
                        // an anchored end is a skull node: the bone takes its share
                        out[k] = (n, e, if (n as usize) < nm { sign * w } else { 0.0 });
                        k += 1;
                    }
                }
                prev = p;
                prev_v = pv;
            }
            (len, ldot)
        }
    }
}

/// Adds the muscles' forces (Hill model, eq. 1 activity `act`) to `f`; `rot` is each surface vertex's
/// jaw rotation this substep (the orbicularis' forward thrust follows the rotated skull normal). Fills
/// `dirs` with each muscle's line of action and force-velocity rate for the implicit step.
pub fn add_muscle_forces(
    model: &Model,
    f: &mut [DVec3],
    x: &[DVec3],
    v: &[DVec3],
    act: &[f64],
    rot: &[glam::DMat3],
    dirs: &mut MuscleDirections,
) {
    let nm = model.n_mobile();
    for (mi, m) in model.muscles.iter().enumerate() {
        let a = act[m.control];
        let out = &mut dirs.entries[dirs.start[mi]..dirs.start[mi + 1]];
        let terms = &mut dirs.term_dir[dirs.term_start[mi]..dirs.term_start[mi + 1]];
        let (len, ldot) = line_of_action(model, m, x, v, out, terms);
        let speed = model.v_max * m.l_opt;
        let (force, rate) = model.hill.force_and_rate(a, len / m.l_opt, ldot / speed);
        let (force, rate) = (m.f_max * force, m.f_max * rate / speed);
        let on = dirs.implicit[mi] && a > 0.0 && force.is_finite();
        dirs.rate[mi] = if on && rate > 0.0 && rate.is_finite() { rate } else { 0.0 };
        if force == 0.0 {
            continue;
        }
        let linear = m.origin.is_some();
        for &(n, d, w) in out.iter() {
            if (n as usize) < nm {
                f[n as usize] += if linear { d * (w * force) } else { (d * force) * w };
            }
        }
        if !linear && m.protrusion != 0.0 {
            let k = m.zones.len();
            for z in &m.zones {
                let vert = z.nodes[0] as usize % model.ns;
                let nrm = rot[vert] * model.skull_normal[vert];
                let push = nrm * (m.protrusion * force / k as f64);
                for (&n, &wz) in z.nodes.iter().zip(&z.weights) {
                    f[n as usize] += push * wz;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tension_is_the_energy_derivative() {
        let (l0, k, beta, eps) = (0.01, 3.0, 30.0, 0.6);
        for lw in [law::LINEAR, law::BIPHASIC] {
            for l in [0.003, 0.009, 0.0101, 0.015, 0.017, 0.03] {
                let h = 1e-8;
                let num = (spring_energy(lw, k, l0, l + h, beta, eps) - spring_energy(lw, k, l0, l - h, beta, eps))
                    / (2.0 * h);
                let t = spring_tension(lw, k, l0, l, beta, eps);
                assert!((num - t).abs() <= 1e-6 * t.abs().max(1e-3), "law {lw}, l {l}: dE/dl {num} vs T {t}");
            }
        }
        assert_eq!(spring_tension(law::LINEAR, k, l0, l0, beta, eps), 0.0);
        assert!(spring_tension(law::LINEAR, k, l0, 1e-9, beta, eps) < -0.1, "compression to nothing costs ever more");
    }

    #[test]
    fn a_unit_prism_has_the_volume_of_its_shape_and_the_gradient_of_it() {
        // a right prism over the triangle (0,0) (1,0) (0,1), height 1: volume ½
        let top = [DVec3::new(0.0, 0.0, 1.0), DVec3::new(1.0, 0.0, 1.0), DVec3::new(0.0, 1.0, 1.0)];
        let p = [top[0], top[1], top[2], top[0] - DVec3::Z, top[1] - DVec3::Z, top[2] - DVec3::Z];
        let (v, g) = prism_volume_and_gradient(&p);
        assert!((v - 0.5).abs() < 1e-12, "{v}");
        for c in 0..6 {
            for a in 0..3 {
                let mut q = p;
                q[c][a] += 1e-7;
                let num = (prism_volume(&q) - v) / 1e-7;
                assert!((num - g[c][a]).abs() < 1e-6, "corner {c} axis {a}: {num} vs {}", g[c][a]);
            }
        }
    }
}
