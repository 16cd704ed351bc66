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
    /// The drive would start the platform out of static equilibrium: at its start pose the
    /// model's tension distribution finds no tensions within the limits that hold it, or one
    /// cable would start slack. A configuration error of the robot file or the scenario.
    #[error("{0}")]
    NoStaticEquilibrium(Box<NoStaticEquilibrium>),
}

pub(crate) fn invalid(field: impl Into<String>, reason: impl Into<String>) -> SimError {
    SimError::Invalid {
        field: field.into(),
        reason: reason.into(),
    }
}

/// Details of [`SimError::NoStaticEquilibrium`]: which robot, pose, cable and tension.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "robot `{robot}`: no static equilibrium at the start pose {pose_m:?} m, orientation {orientation_rad:?} rad within the tension limits: cable {cable:?} (range [{tension_min_n}, {tension_max_n}] N, distribution tension clamped to {tension_n} N) {reason}"
)]
pub struct NoStaticEquilibrium {
    /// Robot name.
    pub robot: String,
    /// Start position (first waypoint), world, m.
    pub pose_m: [f64; 3],
    /// Start orientation, rotation vector platform -> world, rad (planar: `[0, 0, phi]`;
    /// point masses: 0).
    pub orientation_rad: [f64; 3],
    /// The cable that blocks the equilibrium (`None`: the cables do not span the wrench).
    pub cable: Option<usize>,
    /// That cable's lower tension limit, N (NaN without a cable).
    pub tension_min_n: f64,
    /// That cable's upper tension limit, N (NaN without a cable).
    pub tension_max_n: f64,
    /// The tension the distribution gives that cable, clamped to its limits, N (NaN without
    /// a cable).
    pub tension_n: f64,
    /// What the cable would have to do.
    pub reason: &'static str,
}
