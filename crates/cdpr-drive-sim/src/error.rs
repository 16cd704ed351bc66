//! Typed errors of scenario loading and simulator construction.

/// Why a scenario could not be loaded or a simulator not built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// Reading a file failed.
    #[error("reading {path}: {source}")]
    Io {
        /// File path.
        path: String,
        /// OS error.
        source: std::io::Error,
    },
    /// TOML syntax or schema error (unknown key, wrong type).
    #[error("scenario {origin}: {message}")]
    Parse {
        /// File or origin name.
        origin: String,
        /// Parser message with the key path.
        message: String,
    },
    /// A scenario field violates an invariant.
    #[error("scenario field `{field}`: {reason}")]
    Invalid {
        /// Dotted field path, e.g. `faults[2].cable`.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The robot description could not be loaded.
    #[error("robot: {0}")]
    Robot(#[from] cdpr_model::ConfigError),
    /// The model simulator rejected its inputs.
    #[error("model simulator: {0}")]
    Model(#[from] cdpr_model::ModelError),
    /// This plant supports point-mass platforms only.
    #[error("motion type {motion} is not supported by the simulated plant (point masses only)")]
    UnsupportedMotion {
        /// Motion type name.
        motion: &'static str,
    },
}

pub(crate) fn invalid(field: impl Into<String>, reason: impl Into<String>) -> SimError {
    SimError::Invalid {
        field: field.into(),
        reason: reason.into(),
    }
}
