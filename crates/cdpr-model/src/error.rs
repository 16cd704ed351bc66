//! Typed errors: [`ConfigError`] for robot descriptions, [`ModelError`] for bad
//! inputs to the numeric API. Algorithm outcomes (unreachable lengths, singular
//! poses, ...) are `Copy` status enums next to the algorithms, never errors.

use std::path::PathBuf;

/// A robot description could not be read or failed validation.
///
/// Every variant that concerns a value names the field path in the TOML
/// document, e.g. `cables[2].tension_max_n` (cables numbered from 0).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read robot description {path:?}: {source}")]
    Io {
        /// File that was opened.
        path: PathBuf,
        /// Underlying I/O error.
        source: std::io::Error,
    },
    /// The text is not valid TOML (or a typed parse failed after the schema check).
    #[error("{origin}: invalid TOML: {message}")]
    Syntax {
        /// Where the text came from (file name or a caller-chosen label).
        origin: String,
        /// Parser message.
        message: String,
    },
    /// A required key is absent.
    #[error("missing field `{path}`")]
    MissingField {
        /// Field path.
        path: String,
    },
    /// A key that the schema does not know.
    #[error("unknown field `{path}`")]
    UnknownField {
        /// Field path.
        path: String,
    },
    /// A key has the wrong TOML type.
    #[error("field `{path}` must be {expected}")]
    WrongType {
        /// Field path.
        path: String,
        /// Expected kind (e.g. "a number").
        expected: &'static str,
    },
    /// An array has the wrong number of elements for the motion type.
    #[error("field `{path}` must have {expected} elements, found {found}")]
    WrongLength {
        /// Field path.
        path: String,
        /// Required number of elements.
        expected: usize,
        /// Number found.
        found: usize,
    },
    /// A number is NaN or infinite.
    #[error("field `{path}` must be finite")]
    NonFinite {
        /// Field path.
        path: String,
    },
    /// A number violates its sign/range rule.
    #[error("field `{path}` is out of range: {rule}")]
    OutOfRange {
        /// Field path.
        path: String,
        /// The rule that was violated.
        rule: &'static str,
    },
    /// `tension_min_n >= tension_max_n` for a cable.
    #[error("field `{path}`: tension_min_n ({min_n} N) must be < tension_max_n ({max_n} N)")]
    TensionLimits {
        /// Field path (`cables[i].tension_max_n`).
        path: String,
        /// Lower limit, N.
        min_n: f64,
        /// Upper limit, N.
        max_n: f64,
    },
    /// Two cables share (numerically) the same anchor point.
    #[error("field `{path}` coincides with the anchor of cable {other}")]
    CoincidentAnchors {
        /// Field path (`cables[j].anchor_in_world_m`).
        path: String,
        /// The earlier cable with the same anchor.
        other: usize,
    },
    /// The motion string is not one of the four motion types.
    #[error("field `{path}`: unknown motion type {found:?}")]
    UnknownMotion {
        /// Field path (`motion`).
        path: String,
        /// Value found.
        found: String,
    },
    /// Fewer cables than degrees of freedom, or more than [`crate::MAX_CABLES`].
    #[error("field `{path}`: {found} cables, allowed {min}..={max}")]
    CableCount {
        /// Field path (`cables`).
        path: String,
        /// Cables found.
        found: usize,
        /// Minimum (the number of DOF).
        min: usize,
        /// Maximum ([`crate::MAX_CABLES`]).
        max: usize,
    },
    /// The platform inertia is not symmetric positive definite.
    #[error("field `{path}`: inertia must be symmetric positive definite")]
    InertiaNotPositiveDefinite {
        /// Field path.
        path: String,
    },
    /// The collision box has `min >= max` along an axis.
    #[error("field `{path}`: box min must be < max on axis {axis}")]
    EmptyBox {
        /// Field path (`collision_box.max_corner_in_world_m`).
        path: String,
        /// Axis index (0 = x).
        axis: usize,
    },
    /// A safe point or the home pose lies outside the collision box.
    #[error("field `{path}` lies outside the collision box")]
    OutsideBox {
        /// Field path.
        path: String,
    },
    /// Two safe points share a name.
    #[error("field `{path}`: duplicate name")]
    DuplicateName {
        /// Field path.
        path: String,
    },
}

impl ConfigError {
    /// Field path the error refers to (`None` for I/O and syntax errors).
    pub fn field_path(&self) -> Option<&str> {
        match self {
            Self::Io { .. } | Self::Syntax { .. } => None,
            Self::MissingField { path }
            | Self::UnknownField { path }
            | Self::WrongType { path, .. }
            | Self::WrongLength { path, .. }
            | Self::NonFinite { path }
            | Self::OutOfRange { path, .. }
            | Self::TensionLimits { path, .. }
            | Self::CoincidentAnchors { path, .. }
            | Self::UnknownMotion { path, .. }
            | Self::CableCount { path, .. }
            | Self::InertiaNotPositiveDefinite { path }
            | Self::EmptyBox { path, .. }
            | Self::OutsideBox { path }
            | Self::DuplicateName { path } => Some(path),
        }
    }
}

/// Bad input to a numeric call (wrong slice length, non-finite value, wrong cable index).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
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
    /// A cable index is out of range.
    #[error("cable index {index} out of range (robot has {n_cables} cables)")]
    CableIndex {
        /// Index given.
        index: usize,
        /// Number of cables.
        n_cables: usize,
    },
    /// A parameter is outside its valid range (e.g. a non-positive time step).
    #[error("parameter `{input}` out of range: {rule}")]
    OutOfRange {
        /// Parameter name.
        input: &'static str,
        /// Rule violated.
        rule: &'static str,
    },
}

/// Check that `x` has `len` entries, all finite.
pub(crate) fn check_slice(input: &'static str, x: &[f64], len: usize) -> Result<(), ModelError> {
    if x.len() != len {
        return Err(ModelError::SizeMismatch {
            input,
            found: x.len(),
            required: len,
        });
    }
    if x.iter().any(|v| !v.is_finite()) {
        return Err(ModelError::NonFinite { input });
    }
    Ok(())
}
