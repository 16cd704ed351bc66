//! Adapters to the recovery planners used by the selection stage.
//!
//! Selection order on the break cycle: the ellipse planner of `recovery-ellipse` when it
//! applies (fully constrained after the failure: 4-cable spatial or 3-cable planar point mass)
//! and returns a verified plan (`v_f <= v_f,max`, else its braking transition, verified too);
//! else the fallback of [`crate::plan`] (best braking then hold, alarm raised).
//! The linear strategy (`recovery-linear`) is not wired in yet: see `docs/safety.md`.

use nalgebra::Vector3;
use recovery_ellipse::{
    EllipseGeometry, EllipsePlanner, FailureState, PlanStatus, PlannerSettings, Strategy,
};

use crate::kin::CableMask;
use crate::params::{MAX_CABLES, RobotParams};
use crate::plan::Plan;

/// The planners available to the core (built at construction; `Copy` data, no allocation
/// per cycle).
#[derive(Debug, Clone, Default)]
pub struct RecoveryPlanners {
    ellipse: [Option<EllipsePlanner>; MAX_CABLES],
    /// Status of the last ellipse attempt (for the log).
    pub last_ellipse_status: Option<PlanStatus>,
}

impl RecoveryPlanners {
    /// No planner: every break goes to the fallback.
    pub fn none() -> Self {
        Self::default()
    }

    /// Builds one ellipse planner per cable when the robot supports the ellipse strategy
    /// (cables where construction fails simply have none).
    pub fn from_robot(robot: &cdpr_model::Robot) -> Self {
        let mut s = Self::default();
        let planar = robot.motion().is_planar();
        for (i, slot) in s
            .ellipse
            .iter_mut()
            .enumerate()
            .take(robot.n_cables().min(MAX_CABLES))
        {
            if let Ok(geo) = EllipseGeometry::from_robot(robot, i, None) {
                let mut set = PlannerSettings::thesis(planar);
                set.verify_dt_s = 0.01;
                *slot = EllipsePlanner::new(geo, set).ok();
            }
        }
        s
    }

    /// `true` when an ellipse planner exists for cable `i`.
    pub fn has_ellipse(&self, i: usize) -> bool {
        self.ellipse.get(i).is_some_and(Option::is_some)
    }

    /// Tries the planners in order; `None` when none produced a verified plan.
    pub fn plan(
        &mut self,
        _robot: &RobotParams,
        failed: usize,
        _healthy: CableMask,
        p_f: &Vector3<f64>,
        v_f: &Vector3<f64>,
    ) -> Option<Plan> {
        let planner = self.ellipse.get(failed).copied().flatten()?;
        let s = FailureState {
            position_in_world: (*p_f).into(),
            velocity_in_world: (*v_f).into(),
        };
        let out = planner.plan(&s, Strategy::Heuristic);
        self.last_ellipse_status = Some(out.status);
        match (out.status, out.plan) {
            (PlanStatus::Feasible, Some(p)) => Some(Plan::ellipse(p)),
            _ => None,
        }
    }

    /// Ellipse `v_f,max` at `p` if cable `failed` broke (NaN when unavailable).
    pub fn vf_max(&self, _robot: &RobotParams, failed: usize, p: &Vector3<f64>) -> f64 {
        match self.ellipse.get(failed).copied().flatten() {
            Some(pl) => pl.max_failure_speed_m_s((*p).into()),
            None => f64::NAN,
        }
    }
}
