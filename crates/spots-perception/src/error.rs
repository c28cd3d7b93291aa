//! Errors of the perception crate.

use spots_core::SceneError;

/// Why a perception step failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PerceptionError {
    /// Bad input: names the argument (or scene field) and what is wrong.
    #[error("{field}: {message}")]
    Input {
        /// The offending argument, e.g. `points` or `segments[2].mask`.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A geometry or scene that the core refused (a mesh that cannot be read, ...).
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A computation failed on valid input (e.g. a pose fit that diverged).
    #[error("{0}")]
    Runtime(String),
}

impl PerceptionError {
    /// Bad input for `field`.
    pub fn input(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Input {
            field: field.into(),
            message: message.into(),
        }
    }
}
