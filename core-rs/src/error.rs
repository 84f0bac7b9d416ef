//! The crate's one error type. Every fallible public function returns [`CoreError`]; the wasm layer
//! turns it into a JS `Error` whose message is [`CoreError`]'s `Display`.

use thiserror::Error;

/// Everything that can go wrong in the core, each variant saying what and where.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum CoreError {
    /// A configuration value is missing, malformed or out of its bounds. `field` is the JSON path
    /// (e.g. `tissue.epidermis_stiffness` or `muscles[3].insertion`).
    #[error("invalid config at `{field}`: {reason}")]
    InvalidConfig {
        /// JSON path of the offending field.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The simulation produced a non-finite value or a node left the face (> 10 cm from rest); the state
    /// was rolled back to the start of the frame.
    #[error("simulation became non-finite or exploded at frame {frame}, substep {step} (state rolled back to the start of the frame)")]
    NonFinite {
        /// Data frame index (0-based) being simulated.
        frame: u64,
        /// Substep within the frame (0-based).
        step: u32,
    },
    /// A per-call argument is wrong (length, range, NaN).
    #[error("invalid argument `{name}`: {reason}")]
    InvalidArgument {
        /// Argument name.
        name: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A snapshot or other binary blob could not be decoded.
    #[error("could not decode {what}: {reason}")]
    Decode {
        /// What was being decoded.
        what: String,
        /// Why it failed.
        reason: String,
    },
}

impl CoreError {
    /// Shorthand for [`CoreError::InvalidConfig`].
    pub fn config(field: impl Into<String>, reason: impl Into<String>) -> Self {
        CoreError::InvalidConfig { field: field.into(), reason: reason.into() }
    }
    /// Shorthand for [`CoreError::InvalidArgument`].
    pub fn arg(name: impl Into<String>, reason: impl Into<String>) -> Self {
        CoreError::InvalidArgument { name: name.into(), reason: reason.into() }
    }
}

/// Result alias used throughout the crate.
pub type Result<T> = std::result::Result<T, CoreError>;
