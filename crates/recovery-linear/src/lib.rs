//! Linear recovery after a cable failure: connecting path and straight-line
//! braking driven by the WEC (thesis chapter 4, sections 6.2 and 7.1).
//!
//! After a cable breaks, the platform is first steered so that its velocity
//! points at a precomputed safe point (the *connecting path*, LP (4.2) planar /
//! (4.7) spatial, solved exactly by [`boxlp`]), then braked along that straight
//! line with the on-line WEC along the velocity (4.3.2, 6.2 phase 2) and held in
//! static equilibrium inside the residual workspace.
#![forbid(unsafe_code)]

pub mod boxlp;
mod basis_enum;
pub mod error;
pub mod frames;
pub mod kinematics;
mod knapsack;
pub mod motion_law;
pub mod offline;
pub mod planner;
pub mod quadrant;
pub mod reference;
pub mod sectors;
pub mod settings;

pub use boxlp::{BoxLp, LpSolution, LpStatus, MAX_ROWS};
pub use error::RecoveryError;
pub use planner::{LinearRecovery, Phase, PlatformState, StepReport};
pub use quadrant::{QuadrantChoice, QuadrantInput, quadrant_rule};
pub use motion_law::{LawStatus, StraightLaw, plan_straight_law};
pub use offline::{ResidualWorkspace, SafePoint, Scenario, ScenarioAnalyzer, failure_scenarios};
pub use sectors::{Sector, SectorTable};
pub use settings::{ConnectingPathMethod, RecoverySettings};

/// Fixed capacity of cables (same value as `cdpr_model::MAX_CABLES`).
pub const MAX_CABLES: usize = 12;
/// Fixed capacity of degrees of freedom (same value as `cdpr_model::MAX_DOF`).
pub const MAX_DOF: usize = 6;
