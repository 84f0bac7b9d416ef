//! Where a forward frame's time goes: the integrator's phases timed one by one, natively and in the
//! wasm module, with the clock each side has (`probe::profile_forward`: `facedyn bench-forward --json`'s
//! `profile`, `Engine.forwardProfileJson`, `npm run bench`'s `forward.profile`).
//!
//! The integrator tells a [`Lap`] as each phase of a substep ends. The plain step passes `()`, which
//! tells nothing and compiles away; the profile passes a [`PhaseTimer`] over a clock. Under the
//! profile the force pass runs its two parts one after the other (as the wasm module always does), so
//! each phase is timed on one core and the phases add up to a one-core frame; the results are the
//! plain step's to the bit (the parts write disjoint buffers and are summed in a fixed order).

/// A phase of a forward substep (and of the frame around it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// The frame's argument checks and the state's backup copy; the substep's finiteness check.
    Checks,
    /// The kinematic mandible's skull nodes and rotations.
    Mandible,
    /// The activation filters.
    Activation,
    /// The tissue springs' tension and damping (both parts of the force pass, and their sum).
    Springs,
    /// The prisms' volume preservation.
    Prisms,
    /// The fascia nodes' restoration toward the skull.
    Restoration,
    /// The muscles' forces (Hill curves, lines of action).
    Muscles,
    /// The implicit scheme's right-hand side and the sparse factor's solves.
    Solve,
    /// The muscles' implicit damping (the Woodbury step: a small dense solve and its correction).
    MuscleDamping,
    /// v and x advanced.
    Update,
    /// The skull's and the eyeballs' contacts.
    Contacts,
}

impl Phase {
    /// Every phase, in the order a substep runs them.
    pub const ALL: [Phase; 11] = [
        Phase::Checks,
        Phase::Mandible,
        Phase::Activation,
        Phase::Springs,
        Phase::Prisms,
        Phase::Restoration,
        Phase::Muscles,
        Phase::Solve,
        Phase::MuscleDamping,
        Phase::Update,
        Phase::Contacts,
    ];

    /// The phase's key in the profile's JSON.
    pub fn key(self) -> &'static str {
        match self {
            Phase::Checks => "checks",
            Phase::Mandible => "mandible",
            Phase::Activation => "activation",
            Phase::Springs => "springs",
            Phase::Prisms => "prisms",
            Phase::Restoration => "restoration",
            Phase::Muscles => "muscles",
            Phase::Solve => "solve",
            Phase::MuscleDamping => "muscle_damping",
            Phase::Update => "update",
            Phase::Contacts => "contacts",
        }
    }
}

/// What the integrator tells as each phase ends.
pub trait Lap {
    /// Whether laps are timed: the force pass then runs its parts one after the other.
    const TIMED: bool;
    /// `phase` has just ended.
    fn lap(&mut self, phase: Phase);
}

impl Lap for () {
    const TIMED: bool = false;
    #[inline(always)]
    fn lap(&mut self, _: Phase) {}
}

/// Sums the time since the last lap into each phase, by a clock in ms.
pub struct PhaseTimer<C: FnMut() -> f64> {
    clock: C,
    last: f64,
    pub(crate) ms: [f64; Phase::ALL.len()],
}

impl<C: FnMut() -> f64> PhaseTimer<C> {
    /// A timer over `clock` (ms, monotonic), started now.
    pub fn new(mut clock: C) -> Self {
        let last = clock();
        PhaseTimer { clock, last, ms: [0.0; Phase::ALL.len()] }
    }

    /// Restarts the lap without counting the time since the last one.
    pub fn restart(&mut self) {
        self.last = (self.clock)();
    }
}

impl<C: FnMut() -> f64> Lap for PhaseTimer<C> {
    const TIMED: bool = true;
    fn lap(&mut self, phase: Phase) {
        let now = (self.clock)();
        self.ms[phase as usize] += now - self.last;
        self.last = now;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::config::ModelConfig;
    use crate::physics::model::{JawPose, Model};
    use crate::physics::probe::profile_forward;

    #[test]
    fn the_profiled_frame_is_the_plain_frame_to_the_bit() {
        let model = &Model::new(&ModelConfig::default()).unwrap();
        let (cmds, jaws) = crate::physics::probe::random_drive(12, 7, model.jaw.range[1], model.nc());
        let (mut ws, mut plain) = (model.workspace(), model.rest_state());
        let mut lapped = plain.clone();
        let mut ticks = 0u64;
        let mut timer = PhaseTimer::new(|| {
            ticks += 1;
            ticks as f64
        });
        for k in 0..12 {
            model.step_frame(&mut ws, &mut plain, &cmds[k], jaws[k]).unwrap();
            model.step_frame_lapped(&mut ws, &mut lapped, &cmds[k], JawPose::from(jaws[k]), &mut timer).unwrap();
        }
        assert_eq!(plain, lapped);
        // every phase was lapped at least once per substep (Checks twice), and a tick counts once
        let substeps = 12.0 * model.substeps as f64;
        for p in Phase::ALL {
            assert!(timer.ms[p as usize] >= substeps, "{p:?}: {}", timer.ms[p as usize]);
        }
        let p = profile_forward(model, 5, || 0.0).unwrap();
        assert_eq!((p.frames, p.total_ms, p.phases_ms.len()), (5, 0.0, Phase::ALL.len()));
    }
}
