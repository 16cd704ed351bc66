//! The linear branch of the recovery chain: an adapter to `recovery-linear` (thesis ch. 4 and
//! 6.2: connecting path by the exact LP (4.2), straight-line braking with the on-line WEC along
//! the velocity, static hold inside the residual workspace).
//!
//! Start-up ([`LinearBranch::build`], allocates): per failure scenario (one broken cable) the
//! residual static workspace is sampled on a grid over the collision box and the safe point is
//! chosen: the configured safe point with the largest capacity margin for that scenario, else
//! the grid optimum of `recovery-linear`'s [`ScenarioAnalyzer`] (maximum capacity margin). A
//! scenario with no residual workspace has no linear branch (the cable goes to the fallback),
//! and neither has a failure that leaves a suspended robot without redundancy (see
//! [`LinearBranch::build`]).
//!
//! Per cycle ([`LinearBranch::step`]): the planner's tensions for the current estimate, already
//! within the after-failure limits; allocation-free, lock-free, panic-free.

use nalgebra::Vector3;
use recovery_linear::{LinearRecovery, Phase, PlatformState, RecoverySettings, ScenarioAnalyzer};

use crate::params::MAX_CABLES;

/// Grid resolution (points per axis) of the offline residual-workspace scan, planar robots.
pub(crate) const WORKSPACE_GRID_PLANAR: usize = 15;
/// Grid resolution (points per axis) of the offline residual-workspace scan, spatial robots.
pub(crate) const WORKSPACE_GRID_SPATIAL: usize = 7;

/// One failure scenario's linear planner and its safe point.
#[derive(Debug, Clone)]
pub struct LinearBranch {
    planner: LinearRecovery,
    dof: usize,
    n_cables: usize,
    /// Safe point the straight line aims at, world frame, m.
    pub safe_point_m: Vector3<f64>,
    /// Capacity margin of the residual workspace at the safe point, N (force guaranteed in
    /// every direction with the remaining cables, thesis 4.2.1).
    pub capacity_margin_n: f64,
    /// Fraction of the collision-box grid inside the residual static workspace.
    pub residual_fraction: f64,
}

impl LinearBranch {
    /// Builds the linear branch for the break of cable `failed` (start-up only, allocates).
    ///
    /// `tension_cap_n` lowers every remaining cable's upper bound after the failure (the
    /// degraded bounds of the core); `configured` are the robot's configured safe points (m).
    /// Returns `None` when the scenario has no residual workspace on the grid or the planner
    /// cannot be built (too few cables left): that cable uses the fallback.
    pub fn build(
        robot: &cdpr_model::Robot,
        failed: usize,
        tension_cap_n: Option<f64>,
        configured: &[[f64; 3]],
    ) -> Option<Self> {
        let n = robot.n_cables();
        if failed >= n || n > MAX_CABLES || robot.motion().is_rigid() {
            return None;
        }
        if n - 1 <= robot.dof() && robot.gravity_in_world_m_s2().norm() > 0.0 {
            // Not redundant after the failure under gravity (the 2-DOF prototype with 2 cables
            // left, the 4-cable spatial camera with 3): the weight is balanced at isolated
            // points only, so the straight line with zero force across it (4.3.2) has no
            // solution on most of the path and the planner's braking LP, which ignores the
            // weight, lets the platform swing past the safe point (seen in the lockstep grid:
            // 2 m/s and out of the collision box). These failures use the ellipse or the
            // fallback (best braking with the weight, then hold).
            return None;
        }
        let planar = robot.motion().is_planar();
        let grid = if planar {
            WORKSPACE_GRID_PLANAR
        } else {
            WORKSPACE_GRID_SPATIAL
        };
        let mut an = ScenarioAnalyzer::new(robot, &[failed], tension_cap_n).ok()?;
        let ws = an.residual_workspace(grid);
        let residual_fraction = ws.feasible_fraction();
        if residual_fraction <= 0.0 {
            return None;
        }
        let mut best: Option<([f64; 3], f64)> = None;
        for sp in configured {
            let mut q = *sp;
            if planar {
                q[2] = 0.0;
            }
            if let Some(m) = an.margin(&q)
                && m > 0.0
                && best.is_none_or(|(_, bm)| m > bm)
            {
                best = Some((q, m));
            }
        }
        if best.is_none() {
            let sp = an.safe_point(grid)?;
            best = Some((sp.position_in_world_m, sp.capacity_margin_n));
        }
        let (sp, margin) = best?;
        let mut set = RecoverySettings::new(sp);
        set.tension_max_after_failure_n = tension_cap_n;
        // the drive servoes tensions with a lag of ~10 ms: a braking time constant of a few
        // of its lags keeps the last mm/s of the straight line from ringing
        set.brake_time_constant_s = 0.1;
        set.rest_speed_m_s = 5e-3;
        let planner = LinearRecovery::new(robot, &[failed], set).ok()?;
        Some(Self {
            planner,
            dof: robot.dof(),
            n_cables: n,
            safe_point_m: Vector3::from(sp),
            capacity_margin_n: margin,
            residual_fraction,
        })
    }

    fn state(&self, p: &Vector3<f64>, v: &Vector3<f64>) -> PlatformState {
        let mut s = PlatformState::default();
        for k in 0..self.dof.min(3) {
            s.pose[k] = p[k];
            s.twist[k] = v[k];
        }
        s
    }

    /// Restarts the planner: the next [`Self::step`] is the failure instant.
    pub fn reset(&mut self) {
        self.planner.reset();
    }

    /// One cycle at the estimate `(p, v)` (world, m and m/s): writes the commanded tensions of
    /// all cables (N, 0 for the broken one) into `tension_n` and returns the phase; `None` when
    /// the planner rejected the state (non-finite, platform on an anchor). Allocation-free.
    pub fn step(
        &mut self,
        p: &Vector3<f64>,
        v: &Vector3<f64>,
        tension_n: &mut [f64; MAX_CABLES],
    ) -> Option<Phase> {
        let s = self.state(p, v);
        self.planner.step(&s, &mut tension_n[..self.n_cables]).ok()
    }

    /// Braking capacity if the cable broke now: the largest force opposing the velocity that
    /// the remaining cables can exert at `p` with zero force across the line (WEC along `v`,
    /// thesis 4.3.2), N. Positive: the straight line can brake at once; 0 or negative: the
    /// connecting path must steer first. At rest: the force towards the safe point, N. NaN
    /// when no force along the line is exertable. Allocation-free.
    pub(crate) fn brake_capacity_n(&mut self, p: &Vector3<f64>, v: &Vector3<f64>) -> f64 {
        let s = self.state(p, v);
        let speed = v.norm();
        let d = if speed > 1e-6 {
            v / speed
        } else {
            let r = self.safe_point_m - p;
            if r.norm() < 1e-9 {
                return 0.0;
            }
            -r / r.norm()
        };
        match self.planner.wec_along(&s, &[d.x, d.y, d.z]) {
            Some((lmin, _)) => -lmin,
            None => f64::NAN,
        }
    }
}
