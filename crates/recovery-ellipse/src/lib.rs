//! Elliptical natural-frequency recovery of a cable-suspended point mass after one cable
//! breaks (Passarini thesis, chapter 5 and section 6.3), with landing-point selection and
//! exact verification.
//!
//! After the break the remaining cables (3 of the 4 stadium-camera cables, or 2 of the planar
//! prototype's) fully constrain the point mass. The planner flies an ellipse at the natural
//! frequency `omega_n = sqrt(g / h(p_c))` (`h` the depth of the landing point below the plane of
//! the intact anchors; `sqrt(-g / z_c)` for the thesis's level anchors) whose amplitude decays
//! with the quintic `U` to a landing point `p_c`, continuous in position and velocity with the
//! detected failure state. Any spatial layout is supported (anchors at different heights, any
//! footprint; docs/ellipse-derivation.md D.13), and so is any planar one (the two intact anchors
//! at different heights, D.14): the tension analysis runs in coordinates sheared so that the
//! anchor plane (planar: line) is level, where the thesis's formulas hold verbatim.
//! Every formula is re-derived (see `docs/ellipse-derivation.md`): pseudo-tensions,
//! conservative bounds and `T_min`, `z_max`, the `omega_n` window, `v_f,max` and `Gamma`.
//! Beyond the thesis, every returned plan is verified by inverse dynamics on a fine grid, an
//! "exact" minimum time is available by bisection, and states too fast for any ellipse get a
//! constant-deceleration braking transition.
//!
//! Real-time boundary: construction validates and precomputes; [`EllipsePlanner::select_landing`],
//! [`EllipsePlan::sample`] and [`EllipsePlan::feedforward_tensions`] do not allocate, lock or
//! panic (proven by the allocation-counting test in `tests/alloc.rs`).
//!
//! ```
//! use recovery_ellipse::{EllipseGeometry, EllipsePlanner, FailureState, PlannerSettings, PlanStatus, Strategy};
//! // Stadium camera of thesis 5.5: l = 120, h = 80, H = 30 m, anchors at z = 0, cable 3 broken.
//! let geo = EllipseGeometry {
//!     anchors_in_world: [[0.0, -80.0, 0.0], [0.0, 0.0, 0.0], [120.0, 0.0, 0.0], [120.0, -80.0, 0.0]],
//!     n_cables: 4, broken_cable: 3, planar: false, mass_kg: 30.0, g_m_s2: 9.81,
//!     tension_min_n: 0.0, tension_max_n: 12_000.0,
//!     box_min_in_world: [0.0, -80.0, -30.0], box_max_in_world: [120.0, 0.0, -0.5],
//! };
//! let planner = EllipsePlanner::new(geo, PlannerSettings::thesis(false))?;
//! let s = FailureState { position_in_world: [84.26, -57.48, -13.53], velocity_in_world: [6.35, -3.53, -0.79] };
//! let out = planner.plan(&s, Strategy::Heuristic);
//! assert_eq!(out.status, PlanStatus::Feasible);
//! let plan = out.plan.unwrap();
//! let (p0, v0, _) = plan.sample(0.0);
//! assert!((p0[0] - 84.26).abs() < 1e-9 && (v0[0] - 6.35).abs() < 1e-9);
//! # Ok::<(), recovery_ellipse::EllipseError>(())
//! ```
#![forbid(unsafe_code)]
// `!(x > 0.0)` is deliberate throughout: it is true for NaN, which must take the
// infeasible branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops over the 3 canonical axes / cables mirror the equations they implement.
#![allow(clippy::needless_range_loop)]

pub mod closed_loop;
pub mod ellipse;
pub mod error;
pub mod from_robot;
pub mod gamma;
pub mod geometry;
pub mod limits;
pub mod plan;
pub mod planner;
pub mod quintic;
pub mod status;
pub mod strategies;
pub mod verify;
mod verify_kernel;

pub use ellipse::{BoundCoeffs, Ellipse, KWindow, bound_coeffs, t_min};
pub use error::EllipseError;
pub use from_robot::TensionOverride;
pub use gamma::Polygon;
pub use geometry::{Canonical, EllipseGeometry};
pub use limits::{Limits, OmegaRange};
pub use plan::{BrakeSegment, EllipsePlan, tensions_canonical};
pub use planner::{EllipsePlanner, FailureState, LandingOutcome, PlanOutcome, PlannerSettings};
pub use status::{PlanStatus, Violation};
pub use strategies::{Landing, SearchSettings, Strategy};
pub use verify::{VerifyBounds, VerifyReport, exact_min_duration, verify_plan};
