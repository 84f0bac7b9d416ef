//! Time stepping: the state, one data frame of simulation, snapshots and energy.
//!
//! # The scheme: linearly implicit Euler with a constant matrix
//! Each substep of length h solves
//!
//! (M + h R + h² K̃) Δv = h (f(x, v) − h K̃ v),  v ← v + Δv,  x ← x + h v
//!
//! where f is the full nonlinear force of eq. (2) (springs with their biphasic and logarithmic laws,
//! relative damping, prism volume, nodal restoration, muscles) evaluated explicitly, R = r·L is the
//! relative-damping matrix (exact, it is linear) and K̃ a constant isotropic stand-in for the stiffness:
//! the spring graph's Laplacian weighted by each spring's constant (max(α, β/2) for the biphasic ones)
//! plus diagonal terms for the restoration springs and prism volumes. The matrix never changes, so it
//! is factorised once (`linalg.rs`) and each substep costs one force pass and one sparse solve.
//!
//! Why: with m = 0.23 g and r = 0.05 kg/s on every link, an explicit step is limited by the damping
//! (docs/model-notes.md §2.8: explicit symplectic Euler diverges at 0.3 ms and needs ≈ 112 substeps per 60 Hz
//! frame). For a linear mode with stiffness k and damping d the scheme's amplification matrix has
//! determinant 1/(1 + h d + h² k̃) < 1 and is stable whenever k̃ ≥ k/2, whatever h — so the step is
//! chosen for accuracy, not stability. K̃ over-estimates the transverse stiffness of a spring at rest,
//! which only adds numerical damping to modes that the tissue's relative damping already damps hard.
//!
//! # Choosing the step (measured study; `facedyn study-dt` reprints it)
//! K̃ = ½K at rest (`integrator.implicit_factor` = 0.5) is the least stiffness the stability argument
//! allows; a larger share only adds numerical damping. Reference: 96 substeps per frame (h = 0.17 ms).
//! Test motion (a hard case): every control at full command for 1 s while the jaw opens to 10° over
//! 0.5 s, then everything released and the jaw closed over 0.5 s. Deviation of the epidermal and fascia
//! nodes from the reference over the 2 s, measured 2026-12-14 on this project's 2-core machine:
//!
//! | substeps | h (ms) | max dev (mm) | rms dev (mm) |
//! |---------:|-------:|-------------:|-------------:|
//! | 2 | 8.33 | 5.52 | 0.95 |
//! | 4 | 4.17 | 3.60 | 0.52 |
//! | **6** | **2.78** | **3.04** | **0.38** |
//! | 12 | 1.39 | 3.22 | 0.20 |
//! | 24 | 0.69 | 3.32 | 0.10 |
//!
//! The scheme is first order: the RMS deviation halves with the step. The worst node (a fascia node)
//! does not converge with h, which points at a non-smooth event — the skull non-penetration projection
//! is the model's only one — engaging differently from run to run (not yet confirmed node by node).
//! On the epidermis alone the worst deviation at 6 substeps is
//! 2.6 mm, at an inner-lip node during the fast jaw motion, where PM's isotropic relative damping makes
//! shear modes slow and the implicit term adds h·K̃ to their damping (a lag, not an instability). The
//! default, 6 substeps, is the largest count that keeps a 60 Hz frame within the 3 ms native budget on
//! this machine (`npm run bench`). Inversion and replay run the same discrete model, so the lag never
//! shows up as tracking error; it is a difference from the continuous model, stated here, and the tests
//! pin the step-halving difference (6 → 12 substeps) under random commands to < 0.15 mm RMS, < 0.6 mm
//! worst (measured 0.068 mm and 0.315 mm). A more accurate scheme (second order, or K̃ along the springs rather than isotropic) is the
//! next lever, if the inversion shows the need.
//!
//! # Determinism
//! Every loop runs in a fixed order with no parallel reduction, no hashing and no clock, so the same
//! inputs give bit-identical states on one platform; wasm and native differ only where libm's
//! transcendental functions (ln, exp) round differently.

use crate::error::{CoreError, Result};
use crate::math::vector;
use crate::physics::forces::{prism_volume, spring_energy};
use crate::physics::model::{JawPose, Model};
use crate::physics::muscle_damping::ForceVelocityScratch;
use crate::physics::profile::{Lap, Phase};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// The dynamic state: everything that a frame's simulation reads and writes. `Clone` is the snapshot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Positions of all nodes (m).
    pub x: Vec<DVec3>,
    /// Velocities of all nodes (m/s).
    pub v: Vec<DVec3>,
    /// First lag of each control's activation filter.
    pub filt_y: Vec<f64>,
    /// Filter output M (the muscle activity) per control.
    pub act: Vec<f64>,
    /// Last command M̄ per control.
    pub command: Vec<f64>,
    /// Jaw angle at the end of the last frame (rad).
    pub jaw: f64,
    /// The mandible's translation at the end of the last frame, `[protrusion, lateral]` (m).
    #[serde(default)]
    pub jaw_shift: [f64; 2],
    /// Frames simulated since rest.
    pub frame: u64,
}

impl State {
    /// Copies `other` into `self` without allocating (the inversion's restore).
    pub fn copy_from(&mut self, other: &State) {
        self.x.copy_from_slice(&other.x);
        self.v.copy_from_slice(&other.v);
        self.filt_y.copy_from_slice(&other.filt_y);
        self.act.copy_from_slice(&other.act);
        self.command.copy_from_slice(&other.command);
        self.jaw = other.jaw;
        self.jaw_shift = other.jaw_shift;
        self.frame = other.frame;
    }
}

/// The mandible's pose at the end of a substep and its rates over it.
#[derive(Debug, Clone, Copy)]
struct JawStep {
    /// The jaw's angle (rad) and its rate (rad/s).
    theta: f64,
    theta_dot: f64,
    /// The mandible's translation (m) and its rate (m/s), in the model's frame.
    shift: DVec3,
    shift_dot: DVec3,
}

/// Scratch buffers for stepping (no allocation per step).
#[derive(Debug, Clone)]
pub struct Workspace {
    pub(crate) f: Vec<DVec3>,
    /// The first part of the force pass (springs `0..Model::spring_split`), added to `f`.
    pub(crate) f_a: Vec<DVec3>,
    backup: Option<State>,
    /// Surface vertices on the mandible (weight > 0) and their weights.
    mandible: Vec<(u32, f64)>,
    /// Per surface vertex, the jaw rotation of its column this substep (identity off the mandible).
    pub(crate) rot: Vec<glam::DMat3>,
    /// Scratch of the sparse solve (the factor itself is the model's, never written).
    work: Vec<DVec3>,
    /// The implicit force-velocity term's scratch.
    pub(crate) fv: ForceVelocityScratch,
}

impl Model {
    /// The rest state: zero activity, jaw closed, every node at rest.
    pub fn rest_state(&self) -> State {
        State {
            x: self.rest.clone(),
            v: vec![DVec3::ZERO; self.rest.len()],
            filt_y: vec![0.0; self.nc()],
            act: vec![0.0; self.nc()],
            command: vec![0.0; self.nc()],
            jaw: 0.0,
            jaw_shift: [0.0; 2],
            frame: 0,
        }
    }

    /// Scratch space for [`Model::step_frame`].
    pub fn workspace(&self) -> Workspace {
        let ns = self.ns;
        let mandible = (0..ns).filter(|&v| self.jaw.weight[v] > 0.0).map(|v| (v as u32, self.jaw.weight[v])).collect();
        Workspace {
            f: vec![DVec3::ZERO; 3 * ns],
            f_a: vec![DVec3::ZERO; 3 * ns],
            backup: None,
            mandible,
            rot: vec![glam::DMat3::IDENTITY; ns],
            work: vec![DVec3::ZERO; self.factor.order()],
            fv: ForceVelocityScratch::new(self),
        }
    }

    /// Simulates one data frame (1/rate s) with the commands (one per control) held constant and the jaw moving linearly
    /// from its current pose to `jaw` (a [`JawPose`], or a bare angle in rad: the pose without translation).
    /// On a non-finite value the state is rolled back to the start of the frame and [`CoreError::NonFinite`]
    /// names the frame and substep.
    pub fn step_frame(
        &self,
        ws: &mut Workspace,
        s: &mut State,
        commands: &[f64],
        jaw: impl Into<JawPose>,
    ) -> Result<()> {
        // one copy of the integrator, not one per argument type (the wasm module's size)
        self.step_frame_pose(ws, s, commands, jaw.into())
    }

    /// [`Model::step_frame`] with the jaw's pose.
    pub fn step_frame_pose(&self, ws: &mut Workspace, s: &mut State, commands: &[f64], pose: JawPose) -> Result<()> {
        self.step_frame_lapped(ws, s, commands, pose, &mut ())
    }

    /// [`Model::step_frame_pose`], telling `lap` as each phase ends (the per-phase profile,
    /// [`crate::physics::profile`]; `()` tells nothing and compiles to the plain step).
    pub(crate) fn step_frame_lapped<L: Lap>(
        &self,
        ws: &mut Workspace,
        s: &mut State,
        commands: &[f64],
        pose: JawPose,
        lap: &mut L,
    ) -> Result<()> {
        let jaw_angle = pose.angle;
        let shift = pose.shift();
        let nc = self.nc();
        if commands.len() != nc || s.command.len() != nc {
            return Err(CoreError::arg(
                "commands",
                format!(
                    "expected {nc} values (the model's controls), got {} (state {})",
                    commands.len(),
                    s.command.len()
                ),
            ));
        }
        if let Some((k, c)) = commands.iter().enumerate().find(|(_, c)| !c.is_finite()) {
            return Err(CoreError::arg(
                "commands",
                format!("command {k} ({}) is not finite: {c}", self.config.controls[k]),
            ));
        }
        if !jaw_angle.is_finite() || jaw_angle < self.jaw.range[0] - 1e-12 || jaw_angle > self.jaw.range[1] + 1e-12 {
            return Err(CoreError::arg(
                "jaw_angle",
                format!(
                    "{jaw_angle} rad is outside the jaw range [{:.1}, {:.1}] degrees",
                    self.jaw.range[0].to_degrees(),
                    self.jaw.range[1].to_degrees()
                ),
            ));
        }
        let frame_t = self.dt * self.substeps as f64;
        let speed = (jaw_angle - s.jaw).abs() / frame_t;
        if speed > self.jaw.max_speed * (1.0 + 1e-9) {
            return Err(CoreError::arg(
                "jaw_angle",
                format!(
                    "frame {} asks the jaw to turn {:.1}° in one frame ({:.0}°/s), faster than the model's limit of {:.0}°/s (jaw.max_speed_deg_per_s): smooth or resample the jaw trace",
                    s.frame,
                    (jaw_angle - s.jaw).to_degrees(),
                    speed.to_degrees(),
                    self.jaw.max_speed.to_degrees()
                ),
            ));
        }
        for (q, (name, lim)) in [("protrusion", self.jaw.protrusion_range), ("lateral shift", self.jaw.lateral_range)]
            .into_iter()
            .enumerate()
        {
            let v = shift[q];
            if !v.is_finite() || v < lim[0] - 1e-12 || v > lim[1] + 1e-12 {
                return Err(CoreError::arg(
                    "jaw_shift",
                    format!(
                        "the jaw's {name} {:.3} mm is outside [{:.1}, {:.1}] mm",
                        v * 1e3,
                        lim[0] * 1e3,
                        lim[1] * 1e3
                    ),
                ));
            }
            let speed = (v - s.jaw_shift[q]).abs() / frame_t;
            if speed > self.jaw.max_shift_speed * (1.0 + 1e-9) {
                return Err(CoreError::arg(
                    "jaw_shift",
                    format!(
                        "frame {} asks the jaw's {name} to move {:.2} mm in one frame ({:.0} mm/s), faster than the model's limit of {:.0} mm/s (jaw.max_shift_speed_mm_per_s)",
                        s.frame,
                        (v - s.jaw_shift[q]) * 1e3,
                        speed * 1e3,
                        self.jaw.max_shift_speed * 1e3
                    ),
                ));
            }
        }
        match &mut ws.backup {
            Some(b) => b.copy_from(s),
            None => ws.backup = Some(s.clone()),
        }
        s.command.copy_from_slice(commands);
        let theta0 = s.jaw;
        let theta_dot = (jaw_angle - theta0) / frame_t;
        let shift0 = s.jaw_shift;
        let shift_dot = self.jaw.translation([(shift[0] - shift0[0]) / frame_t, (shift[1] - shift0[1]) / frame_t]);
        lap.lap(Phase::Checks);
        for step in 0..self.substeps {
            let a = (step + 1) as f64 / self.substeps as f64;
            let theta = theta0 + (jaw_angle - theta0) * a;
            let shift_now = [shift0[0] + (shift[0] - shift0[0]) * a, shift0[1] + (shift[1] - shift0[1]) * a];
            let jaw = JawStep { theta, theta_dot, shift: self.jaw.translation(shift_now), shift_dot };
            if !self.substep(ws, s, jaw, lap) {
                if let Some(b) = &ws.backup {
                    s.copy_from(b);
                }
                return Err(CoreError::NonFinite { frame: s.frame, step });
            }
        }
        s.jaw = jaw_angle;
        s.jaw_shift = shift;
        s.frame += 1;
        Ok(())
    }

    /// One substep, phase by phase; returns false when a non-finite value appeared.
    fn substep<L: Lap>(&self, ws: &mut Workspace, s: &mut State, jaw: JawStep, lap: &mut L) -> bool {
        let shift = jaw.shift;
        self.move_mandible(ws, s, jaw);
        lap.lap(Phase::Mandible);
        // activation filter (exact for the held command)
        for c in 0..s.command.len() {
            self.filter.step(s.command[c], &mut s.filt_y[c], &mut s.act[c]);
        }
        lap.lap(Phase::Activation);
        self.force_pass(ws, s, shift, lap);
        self.implicit_step(ws, s, lap);
        self.skull_contact(&ws.rot, s);
        self.eye_contact(s);
        lap.lap(Phase::Contacts);
        let ok = self.within_bounds(s);
        lap.lap(Phase::Checks);
        ok
    }

    /// The kinematic mandible: skull nodes at the end of the substep (implicit in the skull motion);
    /// each mandible vertex's rotation is kept in `ws.rot` for the rest of the substep.
    fn move_mandible(&self, ws: &mut Workspace, s: &mut State, jaw: JawStep) {
        let JawStep { theta, theta_dot, shift, shift_dot } = jaw;
        let ns = self.ns;
        for &(vert, w) in &ws.mandible {
            let r = self.jaw.rotation(w * theta);
            ws.rot[vert as usize] = r;
            let k = 2 * ns + vert as usize;
            let p = self.jaw.point + r * (self.rest[k] - self.jaw.point);
            s.x[k] = p + shift * w;
            s.v[k] = self.jaw.axis.cross(p - self.jaw.point) * (w * theta_dot) + shift_dot * w;
        }
    }

    /// The implicit solve of the scheme (the module's comment) with the muscles' implicit damping, then
    /// v and x advanced by it.
    fn implicit_step<L: Lap>(&self, ws: &mut Workspace, s: &mut State, lap: &mut L) {
        let nm = 2 * self.ns;
        let h = self.dt;
        let (f, x, v) = (&mut ws.f, &mut s.x, &mut s.v);
        for k in 0..nm {
            f[k] = (f[k] - v[k] * (h * self.diag_stiffness[k])) * h;
        }
        self.factor.solve3(&mut f[..nm], &mut ws.work);
        lap.lap(Phase::Solve);
        self.implicit_muscles(&mut ws.fv, &mut f[..nm], &mut ws.work, h);
        lap.lap(Phase::MuscleDamping);
        for k in 0..nm {
            v[k] += f[k];
            x[k] += v[k] * h;
        }
        lap.lap(Phase::Update);
    }

    /// Skull non-penetration: fascia nodes stay above the skull surface under them.
    fn skull_contact(&self, rot: &[glam::DMat3], s: &mut State) {
        let ns = self.ns;
        let (x, v) = (&mut s.x, &mut s.v);
        for vert in 0..ns {
            let (fi, si) = (ns + vert, 2 * ns + vert);
            let n = rot[vert] * self.skull_normal[vert];
            let d = (x[fi] - x[si]).dot(n);
            let c = self.clearance[vert];
            if d < c {
                x[fi] += n * (c - d);
                let vn = (v[fi] - v[si]).dot(n);
                if vn < 0.0 {
                    v[fi] -= n * vn;
                }
            }
        }
    }

    /// The eyeballs: no eyelid node inside its globe (the lid slides on it).
    fn eye_contact(&self, s: &mut State) {
        let (x, v) = (&mut s.x, &mut s.v);
        for eye in &self.eyes {
            for (&n, &dmin) in eye.nodes.iter().zip(&eye.min_dist) {
                let n = n as usize;
                let d = x[n] - eye.center;
                let l = vector::length(d);
                if l < dmin && l > 0.0 {
                    let u = d / l;
                    x[n] = eye.center + u * dmin;
                    let vn = v[n].dot(u);
                    if vn < 0.0 {
                        v[n] -= u * vn;
                    }
                }
            }
        }
    }

    /// Whether every mobile node is finite and within 10 cm of its rest place: a node that far is an
    /// explosion (huge commands), not a face, and fails the step like a non-finite value, so that
    /// callers (the inversion's trial commands) see an error.
    fn within_bounds(&self, s: &State) -> bool {
        const MAX_DISPLACEMENT_SQ: f64 = 0.1 * 0.1;
        let mut ok = true;
        for k in 0..2 * self.ns {
            ok &= s.x[k].is_finite()
                && s.v[k].is_finite()
                && (s.x[k] - self.rest[k]).length_squared() < MAX_DISPLACEMENT_SQ;
        }
        ok
    }

    /// Total mechanical energy (J): kinetic + springs + prism volume + restoration. Muscles and the
    /// kinematic jaw do work on the system, so this is bounded, not conserved, under activity.
    pub fn energy(&self, s: &State) -> f64 {
        let nm = self.n_mobile();
        let mut e = 0.0;
        for k in 0..nm {
            e += 0.5 * self.mass * s.v[k].length_squared();
        }
        let sp = &self.springs;
        for q in 0..sp.len() {
            let l = (s.x[sp.j[q] as usize] - s.x[sp.i[q] as usize]).length();
            let (l0, k) = (sp.rest[q], sp.k[q]);
            e += spring_energy(sp.law[q], k, l0, l, self.dermal_beta, self.dermal_eps_c);
        }
        for (p, &v0) in self.prisms.iter().zip(&self.prism_rest_volume) {
            let vol = prism_volume(&p.map(|k| s.x[k as usize]));
            e += 0.5 * self.volume_modulus * (vol - v0).powi(2) / v0;
        }
        for vert in 0..self.ns {
            let k = self.ns + vert;
            let w = self.jaw.weight[vert];
            let target = self.jaw.place(self.rest[k], w, s.jaw, s.jaw_shift);
            e += 0.5 * self.restoration_k[vert] * (s.x[k] - target).length_squared();
        }
        e
    }
}
