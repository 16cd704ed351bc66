//! Cable-driven parallel robot (CDPR) model: validated robot descriptions,
//! kinematics, dynamics and a forward simulator, following the notation of
//! Passarini's thesis (chapters 2 and 6).
//!
//! Layers: [`Robot`] (validated TOML description, see `configs/robots/README.md`)
//! is the immutable input of every other module. Per-cycle calls work on
//! preallocated, fixed-capacity buffers ([`MAX_CABLES`], [`MAX_DOF`]) and do not
//! allocate: [`kinematics::Kinematics::update`] (IK + S),
//! [`kinematics::Jacobian::update`] (J, J_dot), [`fk::closed_form_fk`],
//! [`fk::LmSolver::solve`], [`fk::LeaveOneOutSolver::evaluate`],
//! [`dynamics::Dynamics`] (inverse dynamics, tension estimate 6.42),
//! [`tension::distribute_tensions`] and [`sim::Simulator::step`].
//!
//! Conventions: cables are numbered from 0 in config order; SI units; poses
//! and twists as documented on [`MotionType`] and in [`rotation`]; unit vectors
//! point from the platform attachment towards the anchor; `beta_i = (L_i0 -
//! L_i) / r_i` (2.2a), so `J = R^-1 S^T` and `dL/dx = -S^T`.
//!
//! ```
//! use cdpr_model::{Robot, fk::{closed_form_fk, FkStatus}, kinematics::Kinematics};
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/robots/prototype_2dof.toml");
//! let robot = Robot::from_toml_path(path)?;
//! let mut ik = Kinematics::new(&robot);
//! ik.update(&[0.65, 0.85])?; // the safe point SP of Table 4
//! let s = ik.structure_matrix(); // 2 x 3, wrench = S tau
//! assert_eq!((s.nrows(), s.ncols()), (2, 3));
//! // forward kinematics from the two active cables (6.38-6.41)
//! let fk = closed_form_fk(&robot, &[0, 1], ik.lengths_m(), None);
//! assert_eq!(fk.status, FkStatus::Solved);
//! assert!((fk.position_in_world.x - 0.65).abs() < 1e-12);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![forbid(unsafe_code)]
// Index loops mirror the matrix formulas of the thesis (i = cable, k = DOF).
#![allow(clippy::needless_range_loop)]

pub mod config;
pub mod dynamics;
pub mod error;
pub mod fk;
pub mod kinematics;
mod linalg;
pub mod lp;
pub mod report;
pub mod robot;
pub mod rotation;
pub mod sim;
pub mod tension;
pub mod winch;

pub use error::{ConfigError, ModelError};
pub use robot::{Cable, CableKind, CollisionBox, MotionType, NamedPoint, Robot};

/// Maximum number of cables of any robot (fixed capacity of all buffers).
pub const MAX_CABLES: usize = 12;
/// Maximum number of degrees of freedom.
pub const MAX_DOF: usize = 6;
