//! Typed errors of the adapters (I/O, MCAP, JSON, configuration files, processes and IPC);
//! the core's own errors pass through unchanged as [`GuardError::Supervisor`].

use supervisor::SupervisorError;

/// Errors of the cdpr-guard adapters. The real-time `step` never returns an error.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GuardError {
    /// An error of the supervisor core (bad robot or tuning parameter), message unchanged.
    #[error(transparent)]
    Supervisor(#[from] SupervisorError),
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
    /// A flight log in a format this reader does not read (e.g. a log written before the
    /// JSON schema, whose tuning is Rust `Debug` text), or whose schema entries are malformed.
    #[error("flight log {what}: {message}")]
    LogFormat {
        /// The metadata entry or channel concerned.
        what: &'static str,
        /// What was wrong.
        message: String,
    },
    /// An offline hold-pose table (`--hold-tables`) was rejected: unreadable, not a table, or
    /// stale (another format, cable count, robot configuration or cable); names the file.
    #[error("hold table: {0}")]
    HoldTable(#[from] wec_zonotope::residual_table::ResidualTableError),
    /// An offline sector table of the linear landing (`sector-table-cable<i>.json`) that is
    /// present but unreadable, stale (another robot configuration hash), of another format,
    /// another failure scenario, safe point or tension cap.
    #[error("sector table `{path}`: {source}")]
    SectorTable {
        /// The file.
        path: String,
        /// Why it was refused.
        source: recovery_linear::RecoveryError,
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
