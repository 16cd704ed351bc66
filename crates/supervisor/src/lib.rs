//! The cdpr-guard supervisor core: a pure, allocation-free state machine that turns encoder
//! samples of a cable-driven parallel robot into tension/torque commands, detects and names a
//! broken cable, selects and executes a recovery, and monitors readiness. No I/O, no IPC, no
//! clock: time comes in as `now_ns`; the wire, daemon and flight recorder adapters around it
//! live in the `cdpr-guard` crate.
//!
//! One cycle of [`Supervisor::step`]: (1) validate the frame, (2) estimate the state, (3) detect,
//! (4) run the mode machine, (5) select a recovery on the break cycle, (6) execute, (7) assess
//! readiness. See `docs/safety.md` for the requirements and the tests that prove them.
//!
//! ```
//! use supervisor::{CycleInput, CycleOutput, Supervisor, SupervisorConfig, RecoveryPlanners};
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/robots/prototype_2dof.toml");
//! let robot = cdpr_model::Robot::from_toml_path(path).unwrap();
//! let mut sup = Supervisor::new(&robot, SupervisorConfig::default(), &[], RecoveryPlanners::none()).unwrap();
//! let mut out = CycleOutput::default();
//! let status = sup.step(&CycleInput::EMPTY, 1_000_000, &mut out);
//! assert_eq!(status.mode, supervisor::Mode::Disarmed);
//! assert!(out.command.tension_n.iter().all(|t| t.is_finite()));
//! ```
#![forbid(unsafe_code)]
// Per-cable loops index several fixed-capacity arrays by the same cable index; iterator
// chains over 3-4 zipped arrays would obscure the equations.
#![allow(clippy::needless_range_loop)]

pub mod actuator;
pub mod core;
pub(crate) mod counterweight;
pub(crate) mod detect;
pub mod error;
pub mod exec;
pub mod frame;
pub mod kin;
pub mod linear;
pub mod model;
pub mod output;
pub mod params;
pub mod plan;
pub(crate) mod readiness;
pub mod recovery;
pub(crate) mod rigid;
pub mod validate;

pub use crate::actuator::{ActuatorFault, ActuatorFaultClass};
pub use crate::core::{StepStatus, Supervisor};
pub use error::SupervisorError;
pub use frame::{CycleInput, FrameCheck, OperatorRequest, Sample};
pub use output::{
    Command, CommandMode, Counters, CycleOutput, Mode, PlanKind, Readiness, RigidOutcome, Status,
};
pub use params::{
    CableParams, MAX_CABLES, MAX_DOF, RobotParams, SupervisorConfig, WinchUncertainty,
};
pub use recovery::RecoveryPlanners;
