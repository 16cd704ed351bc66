//! Cable-driven parallel robot (CDPR) model: validated robot descriptions,
//! kinematics, dynamics and a forward simulator, following the notation of
//! Passarini's thesis (chapters 2 and 6).
//!
//! Layers: [`Robot`] (validated TOML description, see `configs/robots/README.md`)
//! is the immutable input of every other module.
#![forbid(unsafe_code)]

pub mod config;
pub mod dynamics;
pub mod error;
pub mod fk;
pub mod kinematics;
mod linalg;
pub mod report;
pub mod robot;
pub mod rotation;
pub mod sim;
pub mod tension;

pub use error::{ConfigError, ModelError};
pub use robot::{Cable, CollisionBox, MotionType, NamedPoint, Robot};

/// Maximum number of cables of any robot (fixed capacity of all buffers).
pub const MAX_CABLES: usize = 12;
/// Maximum number of degrees of freedom.
pub const MAX_DOF: usize = 6;
