//! Typed input errors of the crate (bad input is an error; algorithm outcomes are statuses).

use thiserror::Error;

/// Which input argument an error refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Input {
    /// The structure matrix `S` (n x m).
    StructureMatrix,
    /// The per-cable lower tension bounds `tau_min` (N).
    TensionMin,
    /// The per-cable upper tension bounds `tau_max` (N).
    TensionMax,
    /// The external wrench `w_ext` (N, N m).
    ExternalWrench,
    /// The direction of interest `d` in wrench space.
    Direction,
    /// A required wrench `w_req` (N, N m).
    RequiredWrench,
    /// A caller-provided output buffer.
    OutputBuffer,
    /// A subspace selection mask.
    SubspaceMask,
}

/// Errors for invalid input. Every variant says what is wrong and where.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[non_exhaustive]
pub enum WecError {
    /// The workspace size is outside `n = 2..=6`, `m = n..=12`.
    #[error(
        "unsupported size: n = {dof} wrench dimensions, m = {cables} cables (need 2 <= n <= 6, n <= m <= 12)"
    )]
    UnsupportedSize {
        /// Requested wrench-space dimension.
        dof: usize,
        /// Requested number of cables.
        cables: usize,
    },
    /// An input has the wrong length or shape.
    #[error("{input:?} has size {got}, expected {expected}")]
    SizeMismatch {
        /// Which input.
        input: Input,
        /// Expected number of elements (rows * cols for matrices).
        expected: usize,
        /// Actual number of elements.
        got: usize,
    },
    /// An input element is NaN or infinite.
    #[error("{input:?} has a non-finite value at index {index}")]
    NonFinite {
        /// Which input.
        input: Input,
        /// Flat index of the element (column-major for matrices).
        index: usize,
    },
    /// `tau_min[cable] > tau_max[cable]`.
    #[error("tension bounds of cable {cable} are inverted: min {min_n} N > max {max_n} N")]
    BoundsInverted {
        /// Cable index (from 0, config order).
        cable: usize,
        /// Lower bound (N).
        min_n: f64,
        /// Upper bound (N).
        max_n: f64,
    },
    /// The direction of interest is the zero vector.
    #[error("the direction of interest is the zero vector")]
    ZeroDirection,
    /// The method needs a computed zonotope (`compute` was not called or failed).
    #[error("no zonotope has been computed yet: call compute() first")]
    NotComputed,
}
