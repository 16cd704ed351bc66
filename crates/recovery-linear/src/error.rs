//! Typed errors for bad input (algorithm outcomes are statuses, see [`crate::Phase`]).

use thiserror::Error;

/// Bad input to the recovery planner or its off-line tools.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum RecoveryError {
    /// A cable index is out of range.
    #[error("broken cable index {index} out of range (robot has {n_cables} cables)")]
    CableIndex {
        /// Index given.
        index: usize,
        /// Number of cables of the robot.
        n_cables: usize,
    },
    /// All cables, or too few, would remain after the failure.
    #[error("{broken} broken cables leave {remaining} cables for {dof} DOF")]
    TooFewCables {
        /// Number of broken cables.
        broken: usize,
        /// Cables remaining.
        remaining: usize,
        /// Degrees of freedom.
        dof: usize,
    },
    /// A setting is outside its valid range.
    #[error("setting `{setting}` out of range: {rule}")]
    Setting {
        /// Setting name.
        setting: &'static str,
        /// Rule violated.
        rule: &'static str,
    },
    /// A slice argument has the wrong length.
    #[error("input `{input}` has length {found}, required {required}")]
    SizeMismatch {
        /// Argument name.
        input: &'static str,
        /// Length found.
        found: usize,
        /// Length required.
        required: usize,
    },
    /// An input contains NaN or infinity.
    #[error("input `{input}` is not finite")]
    NonFinite {
        /// Argument name.
        input: &'static str,
    },
    /// An off-line table was computed for a different robot configuration.
    #[error("stale table: computed for config hash {table:#018x}, robot has {robot:#018x}")]
    StaleTable {
        /// Hash stored in the table.
        table: u64,
        /// Hash of the robot it is loaded for.
        robot: u64,
    },
    /// No table file where one was expected.
    #[error("sector table missing: {path}")]
    MissingTable {
        /// Path looked at.
        path: String,
    },
    /// The table file has another format version.
    #[error("sector table format {found}, this build reads format {expected}")]
    TableFormat {
        /// Format found.
        found: u32,
        /// Format expected.
        expected: u32,
    },
    /// The table does not match the planner it is given to (safe point or tension cap).
    #[error("sector table does not match the planner: {field} differs")]
    TableMismatch {
        /// The field that differs.
        field: &'static str,
    },
    /// The table is for another failure scenario.
    #[error("table is for broken cables {table:?}, requested {requested:?}")]
    ScenarioMismatch {
        /// Broken cables stored in the table.
        table: Vec<usize>,
        /// Broken cables requested.
        requested: Vec<usize>,
    },
    /// Reading or writing a table file failed.
    #[error("table i/o: {0}")]
    Io(#[from] std::io::Error),
    /// A table file is not valid JSON for this format.
    #[error("table format: {0}")]
    Format(#[from] serde_json::Error),
    /// The wec-zonotope crate rejected an input.
    #[error("wec: {0}")]
    Wec(#[from] wec_zonotope::WecError),
    /// The cdpr-model crate rejected an input (e.g. a malformed box LP for its LP engine).
    #[error("model: {0}")]
    Model(#[from] cdpr_model::ModelError),
}
