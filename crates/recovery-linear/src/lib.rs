//! Linear recovery after a cable failure: connecting path and straight-line
//! braking driven by the WEC (thesis chapter 4, sections 6.2 and 7.1).
//!
//! After a cable breaks, the platform is first steered so that its velocity
//! points at a precomputed safe point (the *connecting path*, LP (4.2) planar /
//! (4.7) spatial, solved exactly by the workspace's LP engine, see [`lp`]; or the
//! 2-cable quadrant rule of 6.2 in [`quadrant`]), then braked along that
//! straight line with the on-line WEC along the velocity (4.3.2, 6.2 phase 2)
//! and held in static equilibrium inside the residual workspace. Off-line
//! ([`offline`], [`sectors`], [`motion_law`]): residual workspace, safe point of
//! maximum capacity margin, the sector tables of 4.2.1 (JSON stamped with the
//! config hash; planar and, by elevation bands, spatial) and the polynomial law of
//! 4.2.3. With a table attached ([`LinearRecovery::attach_sector_table`]) the
//! recovery lands: after braking, the rest-to-rest law of 4.2.3 inside the table's
//! bounds flies to the safe point and the hold keeps it there (Fig. 4.2 flow; see
//! [`LandingStatus`]).
//!
//! Real-time boundary: [`LinearRecovery::new`] allocates; [`LinearRecovery::step`],
//! [`BoxLp::solve_with`] and [`StraightLaw::sample`] do not allocate, lock or panic
//! (proven by `tests/alloc_free.rs`). [`reference`](mod@reference) (clarabel), [`offline`],
//! [`sectors`] allocate.
//!
//! ```
//! use cdpr_model::Robot;
//! use recovery_linear::{LinearRecovery, Phase, PlatformState, RecoverySettings};
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/robots/planar_square_4_ch4.toml");
//! let robot = Robot::from_toml_path(path)?;
//! let s3 = 3f64.sqrt() / 3.0;
//! let mut settings = RecoverySettings::new([-s3, -s3, 0.0]); // cable 1 broken: SP in the 3rd quadrant
//! settings.tension_max_after_failure_n = Some(7.5); // the 4.2.4 safety bound
//! settings.brake_first_if_possible = false; // chapter-4 flow
//! let mut planner = LinearRecovery::new(&robot, &[1], settings)?;
//! let state = PlatformState::from_slices(&[0.378, 0.125], &[0.694, -0.251])?;
//! let mut tensions = [0.0; 4];
//! let phase = planner.step(&state, &mut tensions)?;
//! assert_eq!(phase, Phase::ConnectingPath);
//! assert_eq!(tensions[1], 0.0); // broken cable
//! assert!(tensions.iter().enumerate().all(|(i, t)| i == 1 || (0.5..=7.5).contains(t)));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![forbid(unsafe_code)]
// Index loops over fixed-capacity arrays mirror the thesis's summations (tau_i, S_ij).
#![allow(clippy::needless_range_loop)]

pub mod error;
mod frames;
pub mod lp;
mod model;
pub mod motion_law;
pub mod offline;
pub mod planner;
pub mod quadrant;
pub mod reference;
pub mod sectors;
pub mod settings;

pub use error::RecoveryError;
pub use lp::{BoxLp, LpSolution, LpStatus, MAX_ROWS};
pub use motion_law::{LandingGap, LawStatus, StraightLaw, plan_landing_law, plan_straight_law};
pub use offline::{ResidualWorkspace, SafePoint, Scenario, ScenarioAnalyzer, failure_scenarios};
pub use planner::{LandingStatus, LinearRecovery, Phase, PlatformState, StepReport};
pub use quadrant::{QuadrantChoice, QuadrantInput, quadrant_rule};
pub use sectors::{Sector, SectorTable};
pub use settings::{ConnectingPathMethod, RecoverySettings};

pub use cdpr_model::{MAX_CABLES, MAX_DOF};
