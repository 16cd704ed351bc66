//! The linear branch of the recovery chain: an adapter to `recovery-linear` (thesis ch. 4 and
//! 6.2: connecting path by the exact LP (4.2), straight-line braking with the on-line WEC along
//! the velocity, static hold inside the residual workspace).
//!
//! Start-up ([`LinearBranch::build`], allocates): per failure scenario (one broken cable) the
//! residual static workspace is sampled on a grid over the collision box and the safe point is
//! chosen: the configured safe point with the largest capacity margin for that scenario, else
//! the grid optimum of `recovery-linear`'s [`ScenarioAnalyzer`] (maximum capacity margin). A
//! scenario with no residual workspace has no linear branch (the cable goes to the fallback).
//! A failure that leaves a suspended robot with as many cables as DOF gets the gravity-aware
//! flow with landing: an offline sector table (computed here at start-up unless one is
//! attached with [`LinearBranch::attach_table`]) and the polynomial law of 4.2.3 to rest at
//! the safe point.
//!
//! Per cycle ([`LinearBranch::step`]): the planner's tensions for the current estimate, already
//! within the after-failure limits; allocation-free, lock-free, panic-free.

use nalgebra::Vector3;
use recovery_linear::{
    ConnectingPathMethod, LandingStatus, LinearRecovery, Phase, PlatformState, RecoveryError,
    RecoverySettings, ScenarioAnalyzer, SectorTable,
};

use crate::params::MAX_CABLES;

/// Grid resolution (points per axis) of the offline residual-workspace scan, planar robots.
pub(crate) const WORKSPACE_GRID_PLANAR: usize = 15;
/// Grid resolution (points per axis) of the offline residual-workspace scan, spatial robots.
pub(crate) const WORKSPACE_GRID_SPATIAL: usize = 7;

/// Least distance of a computed safe point from the intact anchors, suspended robots left
/// with as many cables as DOF, m.
pub(crate) const SAFE_POINT_ANCHOR_CLEARANCE_M: f64 = 0.2;
/// `v_max` of the proportional law (6.43), m/s (Table 4 of the thesis).
pub(crate) const QUADRANT_V_MAX_M_S: f64 = 1.5;
/// Start-up sector tables: azimuth sectors (planar: 5 deg each) and distance bin, m.
pub(crate) const TABLE_SECTORS_PLANAR: usize = 72;
/// Distance bin of the planar start-up tables, m.
pub(crate) const TABLE_STEP_PLANAR_M: f64 = 0.01;
/// Azimuth sectors of the spatial start-up tables (15 deg; 12 elevation bands).
pub(crate) const TABLE_SECTORS_SPATIAL: usize = 24;
/// Distance bin of the spatial start-up tables, m.
pub(crate) const TABLE_STEP_SPATIAL_M: f64 = 0.025;
/// Most distance bins of a start-up table along the collision box's diagonal (larger robots
/// get coarser bins: start-up time).
pub(crate) const TABLE_MAX_BINS: f64 = 150.0;

/// Why a cable has no linear branch ([`LinearBranch::try_build`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinearUnavailable {
    /// Cable index out of range (or more cables than supported).
    CableIndex,
    /// The linear strategy is point-mass only.
    RigidBody,
    /// No residual static workspace on the grid (no safe point).
    NoResidualWorkspace,
    /// The planner rejected the scenario (e.g. fewer than 2 cables left).
    Planner,
    /// The start-up sector table did not attach (never expected: it is computed for the
    /// same robot, scenario, safe point and cap).
    SectorTable,
}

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
    /// cannot be built (too few cables left): that cable uses the fallback. The reason:
    /// [`Self::try_build`].
    pub fn build(
        robot: &cdpr_model::Robot,
        failed: usize,
        tension_cap_n: Option<f64>,
        configured: &[[f64; 3]],
    ) -> Option<Self> {
        Self::try_build(robot, failed, tension_cap_n, configured).ok()
    }

    /// [`Self::build`] with the reason when there is no linear branch for this cable (for
    /// the per-strategy log of the selection chain).
    pub fn try_build(
        robot: &cdpr_model::Robot,
        failed: usize,
        tension_cap_n: Option<f64>,
        configured: &[[f64; 3]],
    ) -> Result<Self, LinearUnavailable> {
        let n = robot.n_cables();
        if failed >= n || n > MAX_CABLES {
            return Err(LinearUnavailable::CableIndex);
        }
        if robot.motion().is_rigid() {
            return Err(LinearUnavailable::RigidBody);
        }
        // Suspended and left with as many cables as DOF (the 2-DOF prototype with 2 cables
        // left, the 4-cable spatial cube with 3): the weight is balanced only inside the
        // residual workspace and the straight line with zero force across it (4.3.2) is a
        // one-parameter family of tensions. These use the gravity-aware flow: the quadrant
        // rule with (6.43) (planar, 6.2) or the exact LP (4.7), braking with the weight
        // included, then the landing law of 4.2.3 inside an offline sector table to the
        // safe point (see `recovery_linear::LinearRecovery::attach_sector_table`).
        let suspended_exact = n - 1 <= robot.dof() && robot.gravity_in_world_m_s2().norm() > 0.0;
        let planar = robot.motion().is_planar();
        let grid = if planar {
            WORKSPACE_GRID_PLANAR
        } else {
            WORKSPACE_GRID_SPATIAL
        };
        let mut an = ScenarioAnalyzer::new(robot, &[failed], tension_cap_n)
            .map_err(|_| LinearUnavailable::Planner)?;
        let ws = an.residual_workspace(grid);
        let residual_fraction = ws.feasible_fraction();
        if residual_fraction <= 0.0 {
            return Err(LinearUnavailable::NoResidualWorkspace);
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
            // keep the safe point off the anchors: there a suspended robot without redundancy
            // has its margin maximum at a cable a few cm long (stiff, rings on the drive)
            let sp = if suspended_exact {
                an.safe_point_with_clearance(grid, SAFE_POINT_ANCHOR_CLEARANCE_M)
                    .or_else(|| an.safe_point(grid))
            } else {
                an.safe_point(grid)
            }
            .ok_or(LinearUnavailable::NoResidualWorkspace)?;
            best = Some((sp.position_in_world_m, sp.capacity_margin_n));
        }
        let (sp, margin) = best.ok_or(LinearUnavailable::NoResidualWorkspace)?;
        let mut set = RecoverySettings::new(sp);
        set.tension_max_after_failure_n = tension_cap_n;
        // the drive servoes tensions with a lag of ~10 ms: a braking time constant of a few
        // of its lags keeps the last mm/s of the straight line from ringing
        set.brake_time_constant_s = 0.1;
        set.rest_speed_m_s = 5e-3;
        if suspended_exact && planar {
            // 6.2: the quadrant rule with the proportional law (6.43) on f_o (Table 4's
            // v_max), the exact LP where it fails; the radial force capped at half the weight
            // (the LP's bang-bang at the tension limits slackens the elastic cables of a
            // light platform)
            set.method = ConnectingPathMethod::QuadrantRule {
                v_max_m_s: QUADRANT_V_MAX_M_S,
            };
            set.radial_force_max_n =
                Some(0.5 * robot.mass_kg() * robot.gravity_in_world_m_s2().norm());
        }
        let mut planner =
            LinearRecovery::new(robot, &[failed], set).map_err(|_| LinearUnavailable::Planner)?;
        if suspended_exact {
            // start-up fallback when no table file is given: compute the scenario's table now
            // (it matches by construction; were attaching it to fail, the branch is not built
            // rather than silently flying without a table; when it cannot be computed the
            // branch holds where braking ends, the chapter 6.2 flow, status `NoTable`)
            let (n_sectors, step) = if planar {
                (TABLE_SECTORS_PLANAR, TABLE_STEP_PLANAR_M)
            } else {
                (TABLE_SECTORS_SPATIAL, TABLE_STEP_SPATIAL_M)
            };
            // at most TABLE_MAX_BINS bins along the box diagonal (a stadium is ~100 m across)
            let bx = robot.collision_box();
            let step = step.max((bx.max_in_world - bx.min_in_world).norm() / TABLE_MAX_BINS);
            if let Ok(t) = SectorTable::compute(robot, &[failed], &set, n_sectors, 1, step) {
                planner
                    .attach_sector_table(t)
                    .map_err(|_| LinearUnavailable::SectorTable)?;
            }
        }
        Ok(Self {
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

    /// Replaces the start-up sector table by one loaded offline (e.g. by
    /// `SectorTable::load`, which already rejects a missing file, another format, another
    /// configuration hash or another failure scenario); a table for another safe point or
    /// tension cap is [`RecoveryError::TableMismatch`]. Start-up only.
    pub fn attach_table(&mut self, table: SectorTable) -> Result<(), RecoveryError> {
        self.planner.attach_sector_table(table)
    }

    /// The sector table the landing uses, if any.
    pub fn sector_table(&self) -> Option<&SectorTable> {
        self.planner.sector_table()
    }

    /// Landing status of the last [`Self::step`] (`NoTable`: this branch holds where braking
    /// ends).
    pub fn landing_status(&self) -> LandingStatus {
        self.planner.report().landing
    }

    /// `true` while the landing is being planned or flown: the platform may be at rest at
    /// the braking stop for a few cycles before the law starts, so a rest detector should
    /// not end the linear recovery then. Allocation-free.
    pub fn landing_in_progress(&self) -> bool {
        matches!(
            self.planner.report().landing,
            LandingStatus::Planning | LandingStatus::Flying { .. }
        )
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
