//! Adapters to the recovery planners used by the selection stage.
//!
//! Selection order on the break cycle: the ellipse planner of `recovery-ellipse` when it
//! applies (fully constrained after the failure: 4-cable spatial or 3-cable planar point mass)
//! and returns a verified plan (`v_f <= v_f,max`, else its braking transition, verified too);
//! else the linear strategy of `recovery-linear` ([`crate::linear`]: connecting path, straight
//! line braking, hold inside the residual workspace) when the failure scenario has a residual
//! workspace; else the fallback of [`crate::plan`] (best braking then hold, alarm raised).
//! Both planners are point-mass only: rigid-body platforms use the core's rigid branch
//! (`crate::rigid`, [`crate::PlanKind::RigidBrake`]), with the per-cable hold-pose tables set
//! by [`RecoveryPlanners::set_hold_candidates`].

use nalgebra::Vector3;
use recovery_ellipse::{
    EllipseGeometry, EllipsePlanner, FailureState, PlanStatus, PlannerSettings, Strategy,
};

use crate::kin::CableMask;
use crate::linear::LinearBranch;
use crate::output::{EllipseOutcome, LinearOutcome, Selection};
use crate::params::{MAX_CABLES, MAX_DOF, RobotParams, SupervisorConfig};
use crate::plan::Plan;

/// The planners available to the core (built at construction; `Copy` data, no allocation
/// per cycle).
#[derive(Debug, Clone, Default)]
pub struct RecoveryPlanners {
    ellipse: [Option<EllipsePlanner>; MAX_CABLES],
    /// Boxed: two planners per branch (the flow and its break-cycle prediction) kept off the
    /// stack of whoever owns the core.
    linear: [Option<Box<LinearBranch>>; MAX_CABLES],
    /// Rigid bodies: per failed cable, statically feasible hold poses of the remaining cables
    /// (pose, first dof entries, and its capacity margin, N), built offline.
    hold_candidates: [Vec<([f64; MAX_DOF], f64)>; MAX_CABLES],
    /// Status of the last ellipse attempt (for the log).
    pub last_ellipse_status: Option<PlanStatus>,
}

impl RecoveryPlanners {
    /// No planner: every break goes to the fallback.
    pub fn none() -> Self {
        Self::default()
    }

    /// [`Self::from_robot_with`] with the default supervisor configuration.
    pub fn from_robot(robot: &cdpr_model::Robot) -> Self {
        Self::from_robot_with(robot, &SupervisorConfig::default())
    }

    /// Builds, per cable, the ellipse planner when the robot supports the ellipse strategy and
    /// the linear planner when that cable's failure leaves a residual workspace (cables where
    /// construction fails simply have none). The linear planner's upper tension bound after the
    /// failure is the core's degraded bound (`cfg.degraded_margin`). Start-up only: allocates.
    pub(crate) fn from_robot_with(robot: &cdpr_model::Robot, cfg: &SupervisorConfig) -> Self {
        let mut s = Self::default();
        // over the winches: a counterweight's limits are its constant tension, not a bound
        let cap = robot
            .cables()
            .iter()
            .filter(|c| !c.is_counterweight())
            .map(|c| c.tension_max_n - cfg.degraded_margin * (c.tension_max_n - c.tension_min_n))
            .fold(f64::INFINITY, f64::min);
        let cap = cap.is_finite().then_some(cap);
        let configured: Vec<[f64; 3]> = robot
            .safe_points()
            .iter()
            .map(|p| p.position_in_world.into())
            .collect();
        for (i, slot) in s
            .linear
            .iter_mut()
            .enumerate()
            .take(robot.n_cables().min(MAX_CABLES))
        {
            *slot = LinearBranch::build(robot, i, cap, &configured)
                .or_else(|| LinearBranch::build(robot, i, None, &configured))
                .map(Box::new);
        }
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

    /// Sets the hold-pose candidates of a rigid-body robot for the break of `cable`: poses
    /// (first dof entries, the convention of `cdpr_model::MotionType`) where the remaining
    /// cables hold the platform statically, each with its capacity margin, N (offline tables;
    /// start-up only). At a break the core verifies the nearest few to the braking stop pose
    /// (see `crate::rigid`); without candidates it searches on-line. Entries with a
    /// non-finite or negative margin are never used; an out-of-range `cable` is ignored.
    pub fn set_hold_candidates(&mut self, cable: usize, poses: Vec<([f64; MAX_DOF], f64)>) {
        if let Some(slot) = self.hold_candidates.get_mut(cable) {
            *slot = poses;
        }
    }

    /// The hold-pose candidates set for the break of `cable` (empty when none).
    pub fn hold_candidates(&self, cable: usize) -> &[([f64; MAX_DOF], f64)] {
        self.hold_candidates.get(cable).map_or(&[], Vec::as_slice)
    }

    /// `true` when an ellipse planner exists for cable `i`.
    pub fn has_ellipse(&self, i: usize) -> bool {
        self.ellipse.get(i).is_some_and(Option::is_some)
    }

    /// `true` when a linear planner exists for cable `i` (its failure has a residual workspace).
    pub fn has_linear(&self, i: usize) -> bool {
        self.linear.get(i).is_some_and(Option::is_some)
    }

    /// The linear branch of cable `i`, if any.
    pub fn linear(&self, i: usize) -> Option<&LinearBranch> {
        self.linear.get(i).and_then(Option::as_deref)
    }

    /// One cycle of the linear recovery of cable `failed` at the estimate `(p, v)`: tensions
    /// into `tension_n`, the phase returned (`None`: no linear planner or state rejected).
    /// Allocation-free.
    pub(crate) fn linear_step(
        &mut self,
        failed: usize,
        p: &Vector3<f64>,
        v: &Vector3<f64>,
        tension_n: &mut [f64; MAX_CABLES],
    ) -> Option<recovery_linear::Phase> {
        self.linear
            .get_mut(failed)?
            .as_deref_mut()?
            .step(p, v, tension_n)
    }

    /// `true` while the landing of cable `failed`'s linear branch has not ended (see
    /// [`LinearBranch::landing_pending`]); `false` without a linear branch. Allocation-free.
    pub(crate) fn linear_landing_pending(&self, failed: usize) -> bool {
        self.linear(failed)
            .is_some_and(LinearBranch::landing_pending)
    }

    /// The linear branch of cable `i`, mutable (start-up: attaching an offline sector table).
    pub fn linear_mut(&mut self, i: usize) -> Option<&mut LinearBranch> {
        self.linear.get_mut(i).and_then(Option::as_deref_mut)
    }

    /// Linear braking capacity at `(p, v)` if cable `failed` broke now, N (NaN when that cable
    /// has no linear planner). See [`LinearBranch::brake_capacity_n`]. Allocation-free.
    pub(crate) fn linear_brake_capacity_n(
        &mut self,
        failed: usize,
        p: &Vector3<f64>,
        v: &Vector3<f64>,
    ) -> f64 {
        match self.linear.get_mut(failed).and_then(Option::as_deref_mut) {
            Some(l) => l.brake_capacity_n(p, v),
            None => f64::NAN,
        }
    }

    /// Tries the planners in order (ellipse, then linear); the plan is `None` when neither
    /// applies (the caller then uses the fallback). The [`Selection`] says what each planner
    /// answered (logged with the break cycle). Allocation-free.
    pub fn plan(
        &mut self,
        _robot: &RobotParams,
        failed: usize,
        _healthy: CableMask,
        p_f: &Vector3<f64>,
        v_f: &Vector3<f64>,
    ) -> (Option<Plan>, Selection) {
        self.last_ellipse_status = None;
        let mut sel = Selection {
            ellipse: EllipseOutcome::Absent,
            linear: LinearOutcome::Absent,
            rigid: crate::output::RigidOutcome::NotRecorded,
        };
        // planar suspended robots left with n = dof cables (the prototype): the linear landing
        // flow first (thesis 7.1, tests A-D), when its prediction admits the failure state; on
        // the 200 N prototype the ellipse, tried first, left the box after cuts of cable 1
        // (lockstep grid). Spatial robots keep the ellipse first (chapter 5, the stadium).
        if let Some(lin) = self.linear.get_mut(failed).and_then(Option::as_deref_mut)
            && lin.is_landing_branch()
            && lin.is_planar()
            && lin.admit(p_f, v_f).is_ok()
        {
            lin.reset();
            sel.ellipse = EllipseOutcome::NotTried;
            sel.linear = LinearOutcome::Selected;
            return (Some(Plan::linear(lin.safe_point_m)), sel);
        }
        if let Some(planner) = self.ellipse.get(failed).copied().flatten() {
            let s = FailureState {
                position_in_world: (*p_f).into(),
                velocity_in_world: (*v_f).into(),
            };
            let out = planner.plan(&s, Strategy::Heuristic);
            self.last_ellipse_status = Some(out.status);
            sel.ellipse = EllipseOutcome::Answered(out.status);
            if let (PlanStatus::Feasible, Some(p)) = (out.status, out.plan) {
                sel.linear = LinearOutcome::NotTried;
                return (Some(Plan::ellipse(p)), sel);
            }
            if out.status == PlanStatus::Feasible {
                // feasible without a plan would be a planner defect: do not fly it
                sel.ellipse = EllipseOutcome::FeasibleWithoutPlan;
            }
        }
        let Some(lin) = self.linear.get_mut(failed).and_then(Option::as_deref_mut) else {
            return (None, sel);
        };
        // the break-cycle prediction: refused when braking within the degraded bounds cannot
        // bring the platform to rest inside the box (then the fallback and its alarm)
        if let Err(why) = lin.admit(p_f, v_f) {
            sel.linear = LinearOutcome::Refused(why);
            return (None, sel);
        }
        lin.reset();
        sel.linear = LinearOutcome::Selected;
        (Some(Plan::linear(lin.safe_point_m)), sel)
    }

    /// Ellipse `v_f,max` at `p` if cable `failed` broke (NaN when unavailable).
    pub fn vf_max(&self, _robot: &RobotParams, failed: usize, p: &Vector3<f64>) -> f64 {
        match self.ellipse.get(failed).copied().flatten() {
            Some(pl) => pl.max_failure_speed_m_s((*p).into()),
            None => f64::NAN,
        }
    }
}
