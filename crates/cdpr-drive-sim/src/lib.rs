//! Simulated drive process for cdpr-guard: the stand-in for a real winch drive.
//!
//! [`DriveSim`] couples `cdpr-model`'s forward simulator ([`Plant`]: RK4, elastic
//! unilateral cables, winches with inertia and viscous damping, cuts through the model; point
//! masses and planar / spatial rigid bodies), the drive's own nominal controller
//! (inverse-dynamics feed-forward + task-space PD, for rigid bodies with the orientation
//! error of `cdpr_model::rotation::twist_between` and the model's `Dynamics`; the model's
//! tension distribution within the bounds, winch model 2.10), an
//! encoder model (quantisation to the encoder resolution, seeded Gaussian noise), a
//! drive-side command watchdog, and the timed faults of a [`Scenario`] (waypoints with an
//! optional orientation, [`trajectory::reference_pose`]). One
//! [`DriveSim::step`] is one drive cycle: it takes the latest guard command and writes the
//! next sealed `cdpr_wire::EncoderSample`. The same object runs in-process for lockstep
//! tests (simulated time, no IPC) and inside the `cdpr-drive-sim` binary over iceoryx2.
//!
//! ```
//! use cdpr_drive_sim::{DriveSim, Scenario};
//! use cdpr_wire::{EncoderSample, Frame};
//! let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
//! let sc = Scenario::from_toml_path(format!("{root}/configs/scenarios/planar_square_linear.toml")).unwrap();
//! let robot = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
//! let mut sim = DriveSim::new(&robot, &sc, 1).unwrap();
//! let mut s = EncoderSample::ZERO;
//! sim.step(None, &mut s);
//! assert_eq!(s.validate(), Ok(()));
//! assert_eq!(s.header.seq, 1);
//! ```
#![forbid(unsafe_code)]

pub mod control;
mod error;
mod fault;
mod inject;
pub mod mismatch;
pub mod plant;
mod sample;
pub mod scenario;
mod sim;
pub mod trajectory;
mod truth;

pub use control::NominalController;
pub use error::{NoStaticEquilibrium, SimError};
pub use mismatch::{CableMismatch, Mismatch, MismatchRanges};
pub use plant::{Plant, PlantState};
pub use scenario::{
    BadValue, DriveSettings, EncoderModel, Fault, FaultKind, SampleField, Scenario, Waypoint,
};
pub use sim::{COMMAND_MAX_AGE_SAMPLES, DriveSim, Publish, StepReport};
pub use truth::{CutEvent, GroundTruth};
