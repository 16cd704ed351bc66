//! Typed errors of the supervisor crate (bad input at construction, I/O in the adapters).

/// Errors of the supervisor crate. The real-time `step` never returns an error.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SupervisorError {
    /// A robot or tuning parameter is unusable.
    #[error("invalid parameter `{field}` (cable {cable:?}): {value}")]
    InvalidParameter {
        /// Field name.
        field: &'static str,
        /// Cable index, when per cable.
        cable: Option<usize>,
        /// Offending value.
        value: f64,
    },
    /// The robot's motion type is not supported by the supervisor core.
    #[error("unsupported motion type `{motion}` of robot `{robot}`")]
    UnsupportedMotion {
        /// Robot name.
        robot: String,
        /// Motion type.
        motion: String,
    },
    /// A file could not be read or written.
    #[error("{action} `{path}`: {source}")]
    Io {
        /// What was attempted.
        action: &'static str,
        /// Path.
        path: String,
        /// Cause.
        #[source]
        source: std::io::Error,
    },
    /// An MCAP file could not be written or read.
    #[error("mcap {action}: {source}")]
    Mcap {
        /// What was attempted.
        action: &'static str,
        /// Cause.
        #[source]
        source: mcap::McapError,
    },
    /// A JSON record could not be encoded or decoded.
    #[error("json {context}: {source}")]
    Json {
        /// Where.
        context: &'static str,
        /// Cause.
        #[source]
        source: serde_json::Error,
    },
    /// A configuration file was rejected.
    #[error("config `{path}`: {message}")]
    Config {
        /// Path.
        path: String,
        /// What was wrong.
        message: String,
    },
    /// A child process or IPC service failed.
    #[error("{context}: {message}")]
    Runtime {
        /// Where.
        context: &'static str,
        /// What happened.
        message: String,
    },
}
