//! Typed errors of the supervisor core (bad input at construction). The I/O errors of the
//! adapters are `cdpr_guard::GuardError`.

/// Errors of the supervisor core. The real-time `step` never returns an error.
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
    /// A cdpr-model kernel workspace could not be built for the robot.
    #[error("cdpr-model kernel: {0}")]
    Model(#[from] cdpr_model::ModelError),
}
