//! [`Face`]: a model with its workspace and current state, the simple way to drive a simulation.

use crate::error::Result;
use crate::physics::config::ModelConfig;
use crate::physics::integrator::{State, Workspace};
use crate::physics::model::Model;

/// A model, its scratch space and its current state.
#[derive(Debug, Clone)]
pub struct Face {
    /// The static model.
    pub model: Model,
    /// Scratch buffers.
    pub ws: Workspace,
    /// Current state.
    pub state: State,
}

impl Face {
    /// Builds the model from a config and puts it at rest.
    pub fn new(config: &ModelConfig) -> Result<Self> {
        let model = Model::new(config)?;
        let ws = model.workspace();
        let state = model.rest_state();
        Ok(Face { model, ws, state })
    }

    /// The default face.
    pub fn default_face() -> Result<Self> {
        Self::new(&ModelConfig::default())
    }

    /// Simulates one frame with one command per control and the jaw pose (or a bare angle, rad) reached at its end.
    pub fn step_frame(&mut self, commands: &[f64], jaw: impl Into<crate::JawPose>) -> Result<()> {
        self.model.step_frame(&mut self.ws, &mut self.state, commands, jaw)
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.state = self.model.rest_state();
    }

    /// A snapshot of the state.
    pub fn snapshot(&self) -> State {
        self.state.clone()
    }

    /// Restores a snapshot taken from this model.
    pub fn restore(&mut self, s: &State) {
        self.state.copy_from(s);
    }
}
