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
//! Break cycle ([`LinearBranch::admit`]): the linear flow is predicted from the failure state
//! on a point mass under the remaining cables' tensions and the weight (the planner's own
//! tensions, coarse steps of [`PREDICT_STEP_S`], at most [`PREDICT_HORIZON_S`], the straight
//! line integrated along the line between planner steps); the branch is
//! refused (a status, logged per strategy) when the prediction leaves the collision box or does
//! not come to rest inside it, and the chain goes on to the fallback and its alarm.
//!
//! Per cycle ([`LinearBranch::step`]): the planner's tensions for the current estimate, already
//! within the after-failure limits; allocation-free, lock-free, panic-free.

use nalgebra::Vector3;
use recovery_linear::{
    ConnectingPathMethod, LandingStatus, LinearRecovery, Phase, PlatformState, RecoveryError,
    RecoverySettings, ScenarioAnalyzer, SectorTable,
};

use crate::output::LinearRefusal;
use crate::params::MAX_CABLES;

/// Grid resolution (points per axis) of the offline residual-workspace scan, planar robots.
pub(crate) const WORKSPACE_GRID_PLANAR: usize = 15;
/// Grid resolution (points per axis) of the offline residual-workspace scan, spatial robots.
pub(crate) const WORKSPACE_GRID_SPATIAL: usize = 7;

/// Least distance of a computed safe point from the intact anchors, suspended robots left
/// with as many cables as DOF, m.
pub(crate) const SAFE_POINT_ANCHOR_CLEARANCE_M: f64 = 0.2;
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

/// Cap on every remaining cable's tension in the landing flow of a suspended robot left with
/// n = dof cables, in platform weights (`m |g|`); the core's degraded bound applies when lower.
pub const LANDING_TENSION_CAP_WEIGHTS: f64 = 2.0;
/// Step of the break-cycle prediction of the linear flow ([`LinearBranch::admit`]), s.
pub const PREDICT_STEP_S: f64 = 0.0025;
/// Longest predicted flight from the failure state to rest ([`LinearBranch::admit`]), s.
pub const PREDICT_HORIZON_S: f64 = 3.0;

/// Longest straight segment of free braking the break-cycle admission jumps along between
/// two planner steps ([`LinearBranch::admit`]), as a fraction of the collision box's largest
/// side (prototype: 1.1 cm).
pub const PREDICT_JUMP_MAX_FRACTION: f64 = 0.025;

/// Margin of the admission's jumps to a change of the straight line's regime, as a fraction
/// of the WEC's width `lambda_max - lambda_min`: a jump goes on while the commanded force
/// is this far from the bound it crosses and the bounds this far from 0.
const JUMP_FORCE_MARGIN: f64 = 0.01;

/// Least predicted clearance to the collision box's walls of an admitted flow, as a fraction
/// of the box's largest side (prototype: 3.2 cm): the point-mass prediction ignores the
/// drive's tension lag and the cables' elasticity, and on the prototype flows predicted to pass
/// the wall by less than that left the box or came within 1-3 cm of it (lockstep grid).
pub const ADMIT_CLEARANCE_FRACTION: f64 = 0.03;

/// Fastest failure state or predicted flight the linear landing flow is admitted for, m/s:
/// on the prototype, flows that swung faster (1.3-1.7 m/s) towards the anchors slackened both
/// elastic cables and the platform fell (lockstep grid), which the point-mass prediction with
/// ideal cables does not see. Landing branches only.
pub const ADMIT_SPEED_MAX_M_S: f64 = 1.2;

/// Time constant of the landing branches' estimate of the unmodelled force on the platform
/// (a mass error, a cable's offset), s: the force is the measured acceleration times the
/// nominal mass minus the commanded cable force and the nominal weight, low-pass filtered
/// (a disturbance observer). 30 times the drive's tension lag (~10 ms), so the lag and the
/// winch inertia's transients barely enter it; a bandwidth of 1 / (2 pi 0.3 s) = 0.53 Hz.
pub const FORCE_OBSERVER_TIME_CONSTANT_S: f64 = 0.3;
/// Largest unmodelled force the landing branches compensate, in platform weights (`m |g|`):
/// a mass error of up to 20 % (the campaign draws +-10 %).
pub const FORCE_OBSERVER_MAX_WEIGHTS: f64 = 0.2;

/// The compensation of the unmodelled force lowers no cable's tension below its lower bound
/// plus this many platform weights (a cable the planner already commands lower keeps the
/// planner's tension): the plant's elastic cables and heavier winches overshoot the command.
/// The same pad below the upper bound lost two more runs of the seed-14 campaign (24 vs 22
/// of 52), so it is not applied there.
pub const FORCE_OBSERVER_FLOOR_WEIGHTS: f64 = 0.1;

/// Where the sector table of a landing branch comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableSource {
    /// No table: the branch holds where braking ends (redundant robots, or a table that could
    /// not be computed: landing status `NoTable`).
    None,
    /// Computed at start-up (no table file was loaded).
    StartUp,
    /// Loaded from an offline table file ([`LinearBranch::attach_table`]).
    Loaded,
}

/// Result of [`LinearBranch::admit`] when the linear flow is accepted: the predicted rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Admission {
    /// Predicted time from the failure state to rest (braking end), s.
    pub rest_after_s: f64,
    /// Predicted rest point (world), m.
    pub rest_point_m: Vector3<f64>,
    /// Smallest predicted clearance to the collision box's walls on the way, m.
    pub min_box_clearance_m: f64,
}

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
    /// The sector table in use (landing branches of suspended robots left with n = dof
    /// cables).
    pub table_source: TableSource,
    /// Planner of the break-cycle prediction (step [`PREDICT_STEP_S`], no table).
    predictor: LinearRecovery,
    /// Anchors (world, m) and attachment offsets (platform, m) of all cables.
    anchors_m: [Vector3<f64>; MAX_CABLES],
    attach_m: [Vector3<f64>; MAX_CABLES],
    mass_kg: f64,
    gravity_m_s2: Vector3<f64>,
    box_min_m: Vector3<f64>,
    box_max_m: Vector3<f64>,
    planar: bool,
    /// `true`: the gravity-aware flow with landing (suspended, n = dof cables left).
    landing_branch: bool,
    /// Least predicted clearance to the box's walls of an admitted flow, m.
    admit_clearance_m: f64,
    /// Longest free-braking segment the admission jumps along, m.
    jump_max_m: f64,
    /// Planner steps of the last prediction.
    prediction_steps: usize,
    /// WEC evaluations of the last prediction's jump checks.
    prediction_lps: usize,
    /// The last WEC bounds ahead on a line of the prediction: point (m), unit direction,
    /// `lambda_min`, `lambda_max` (N).
    jump_far: Option<(Vector3<f64>, Vector3<f64>, f64, f64)>,
    /// Landing branches: the estimated unmodelled force on the platform, world, N.
    observed_force_n: Vector3<f64>,
    /// Velocity estimate of the previous cycle, m/s (`None` on the failure cycle).
    observer_v_prev: Option<Vector3<f64>>,
    /// Tensions commanded on the previous cycle, N.
    observer_tau_prev: [f64; MAX_CABLES],
    /// The broken cable of this scenario.
    failed: usize,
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
        let suspended = robot.gravity_in_world_m_s2().norm() > 0.0;
        if suspended && n - 1 < robot.dof() {
            // fewer cables than DOF under gravity: no static hold anywhere
            return Err(LinearUnavailable::Planner);
        }
        let suspended_exact = suspended && n - 1 == robot.dof();
        // the landing flow's tensions stay below LANDING_TENSION_CAP_WEIGHTS weights: with
        // the 200 N prototype's bounds the braking LP pulled 45 N on the 1 kg platform, threw
        // it at 2.5 m/s and slackened both cables (lockstep grid); the 20 N prototype lands
        let tension_cap_n = if suspended_exact {
            let w = LANDING_TENSION_CAP_WEIGHTS
                * robot.mass_kg()
                * robot.gravity_in_world_m_s2().norm();
            Some(tension_cap_n.map_or(w, |c| c.min(w)))
        } else {
            tension_cap_n
        };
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
        if suspended_exact {
            // the exact LP (4.2) / (4.7) with the weight, the radial force capped at half the
            // weight (the LP's bang-bang at the tension limits slackens the elastic cables of
            // a light platform). The quadrant rule of 6.2 with (6.43)
            // (`ConnectingPathMethod::QuadrantRule`, tested in recovery-linear) is not used in
            // the daemon: on the prototype its connecting path built up 1.6 m/s towards the
            // safe point after a cut of cable 1 and overshot it by 0.13 m (lockstep grid),
            // where the capped LP lands
            set.method = ConnectingPathMethod::ExactLp;
            set.radial_force_max_n =
                Some(0.5 * robot.mass_kg() * robot.gravity_in_world_m_s2().norm());
        }
        let mut planner =
            LinearRecovery::new(robot, &[failed], set).map_err(|_| LinearUnavailable::Planner)?;
        let mut pset = set;
        pset.cycle_s = PREDICT_STEP_S;
        let predictor =
            LinearRecovery::new(robot, &[failed], pset).map_err(|_| LinearUnavailable::Planner)?;
        let mut table_source = TableSource::None;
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
                table_source = TableSource::StartUp;
            }
        }
        let mut anchors_m = [Vector3::zeros(); MAX_CABLES];
        let mut attach_m = [Vector3::zeros(); MAX_CABLES];
        for (i, c) in robot.cables().iter().enumerate().take(MAX_CABLES) {
            anchors_m[i] = c.anchor_in_world;
            attach_m[i] = c.attachment_in_platform;
        }
        let bx = robot.collision_box();
        Ok(Self {
            planner,
            dof: robot.dof(),
            n_cables: n,
            safe_point_m: Vector3::from(sp),
            capacity_margin_n: margin,
            residual_fraction,
            table_source,
            predictor,
            anchors_m,
            attach_m,
            mass_kg: robot.mass_kg(),
            gravity_m_s2: robot.gravity_in_world_m_s2(),
            box_min_m: bx.min_in_world,
            box_max_m: bx.max_in_world,
            planar,
            landing_branch: suspended_exact,
            admit_clearance_m: ADMIT_CLEARANCE_FRACTION
                * (0..if planar { 2 } else { 3 })
                    .map(|d| bx.max_in_world[d] - bx.min_in_world[d])
                    .fold(0.0, f64::max),
            jump_max_m: PREDICT_JUMP_MAX_FRACTION
                * (0..if planar { 2 } else { 3 })
                    .map(|d| bx.max_in_world[d] - bx.min_in_world[d])
                    .fold(0.0, f64::max),
            prediction_steps: 0,
            prediction_lps: 0,
            jump_far: None,
            observed_force_n: Vector3::zeros(),
            observer_v_prev: None,
            observer_tau_prev: [0.0; MAX_CABLES],
            failed,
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
        self.observed_force_n = Vector3::zeros();
        self.observer_v_prev = None;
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
        let phase = self
            .planner
            .step(&s, &mut tension_n[..self.n_cables])
            .ok()?;
        if self.landing_branch {
            self.compensate(p, v, tension_n);
        }
        Some(phase)
    }

    /// The estimated unmodelled force on the platform (landing branches), world, N.
    pub fn observed_force_n(&self) -> Vector3<f64> {
        self.observed_force_n
    }

    /// Landing branches (as many remaining cables as DOF, the structure matrix square):
    /// updates the estimate of the unmodelled force `d = m a - S tau_prev - m g` (nominal
    /// mass `m`, the measured acceleration from the velocity estimates, the tensions
    /// commanded on the previous cycle), low-pass filtered over
    /// [`FORCE_OBSERVER_TIME_CONSTANT_S`] and bounded by [`FORCE_OBSERVER_MAX_WEIGHTS`], and
    /// adds the tensions `S^-1 (-d)` that cancel it to the planner's, clamped to the
    /// planner's (degraded, capped) tension bounds. The planner's braking, landing and hold
    /// laws are designed for the nominal mass; with a heavier platform their velocity-only
    /// braking settled at a steady sinking speed above the rest threshold (campaign: 12 of
    /// 17 cuts of cable 0 still braking at 16 s). Allocation-free.
    fn compensate(
        &mut self,
        p: &Vector3<f64>,
        v: &Vector3<f64>,
        tension_n: &mut [f64; MAX_CABLES],
    ) {
        let dt = self.planner.settings().cycle_s;
        let dims = if self.planar { 2 } else { 3 };
        let mut u = [Vector3::zeros(); MAX_CABLES];
        for i in 0..self.n_cables {
            let r = self.anchors_m[i] - (p + self.attach_m[i]);
            match r.try_normalize(1e-9) {
                Some(d) => u[i] = d,
                None => return,
            }
        }
        let weight_n = self.gravity_m_s2.norm() * self.mass_kg;
        if let Some(vp) = self.observer_v_prev
            && dt > 0.0
        {
            let mut f = self.gravity_m_s2 * self.mass_kg;
            for i in 0..self.n_cables {
                if i != self.failed {
                    f += u[i] * self.observer_tau_prev[i];
                }
            }
            let mut d_raw = (v - vp) * (self.mass_kg / dt) - f;
            if self.planar {
                d_raw.z = 0.0;
            }
            let alpha = (dt / FORCE_OBSERVER_TIME_CONSTANT_S).min(1.0);
            let mut d = self.observed_force_n + (d_raw - self.observed_force_n) * alpha;
            let cap = FORCE_OBSERVER_MAX_WEIGHTS * weight_n;
            if d.norm() > cap && cap > 0.0 {
                d *= cap / d.norm();
            }
            if d.iter().all(|x| x.is_finite()) {
                self.observed_force_n = d;
            }
        }
        self.observer_v_prev = Some(*v);
        // S (dims x dims) of the remaining cables
        let mut idx = [0usize; 3];
        let mut k = 0;
        for i in 0..self.n_cables {
            if i != self.failed && k < 3 {
                idx[k] = i;
                k += 1;
            }
        }
        let target = -self.observed_force_n;
        let mut dtau = [0.0; 3];
        if k == dims && dims == 2 {
            let m = nalgebra::Matrix2::new(u[idx[0]].x, u[idx[1]].x, u[idx[0]].y, u[idx[1]].y);
            if let Some(inv) = m.try_inverse() {
                let t = inv * nalgebra::Vector2::new(target.x, target.y);
                dtau[..2].copy_from_slice(t.as_slice());
            }
        } else if k == dims && dims == 3 {
            let m = nalgebra::Matrix3::from_columns(&[u[idx[0]], u[idx[1]], u[idx[2]]]);
            if let Some(inv) = m.try_inverse() {
                let t = inv * target;
                dtau.copy_from_slice(t.as_slice());
            }
        }
        let (lo, hi) = (self.planner.tension_min_n(), self.planner.tension_max_n());
        for j in 0..k.min(dims) {
            let i = idx[j];
            if dtau[j].is_finite() && i < lo.len() && i < hi.len() {
                let hi_i = hi[i].max(lo[i]);
                let mut t = (tension_n[i] + dtau[j]).clamp(lo[i], hi_i);
                if dtau[j] < 0.0 {
                    // the compensation does not unload a cable towards its lower bound
                    let floor = (lo[i] + FORCE_OBSERVER_FLOOR_WEIGHTS * weight_n).min(hi_i);
                    t = t.max(tension_n[i].min(floor));
                }
                tension_n[i] = t;
            }
        }
        self.observer_tau_prev = *tension_n;
    }

    /// Replaces the start-up sector table by one loaded offline (e.g. by
    /// `SectorTable::load`, which already rejects a missing file, another format, another
    /// configuration hash or another failure scenario); a table for another safe point or
    /// tension cap is [`RecoveryError::TableMismatch`]. Start-up only.
    pub fn attach_table(&mut self, table: SectorTable) -> Result<(), RecoveryError> {
        self.planner.attach_sector_table(table)?;
        self.table_source = TableSource::Loaded;
        Ok(())
    }

    /// `true` for a planar robot.
    pub fn is_planar(&self) -> bool {
        self.planar
    }

    /// `true` for the gravity-aware flow with landing (a suspended robot left with as many
    /// cables as DOF).
    pub fn is_landing_branch(&self) -> bool {
        self.landing_branch
    }

    /// Break-cycle admission: predicts the linear flow from the failure state `(p_f, v_f)`
    /// (world, m and m/s) on a point mass driven by the planner's own tensions (the degraded
    /// bounds) and the weight, in steps of [`PREDICT_STEP_S`] for at most
    /// [`PREDICT_HORIZON_S`]; accepted when the prediction comes to rest (the planner's
    /// hold, which it enters only inside the residual static workspace) without coming
    /// closer than [`ADMIT_CLEARANCE_FRACTION`] of the box's largest side to its walls, else
    /// the reason; a landing branch also refuses a flow faster than [`ADMIT_SPEED_MAX_M_S`].
    /// The prediction's unit vectors are built here from the robot's anchors, not by the
    /// planner. Allocation-free.
    ///
    /// The same prediction as [`Self::admit_full_prediction`] (the reference: one planner
    /// step per prediction step) except on the straight line: there the force stays along
    /// the velocity (`lambda = clamp(-m |v| / T_b, lambda_min, lambda_max)` of the WEC along
    /// it), the flow is one-dimensional, and the prediction integrates the reference's own
    /// steps along the line with the WEC bounds interpolated linearly between the planner
    /// step's point and one WEC evaluation [`PREDICT_JUMP_MAX_FRACTION`] of the box ahead,
    /// as long as the regime stays (free or the same bound binding, inside or outside the
    /// residual workspace, the planner's steering and rest conditions not met, with a
    /// margin), then steps the planner again one step short of a change. The box clearance
    /// of a straight segment is least at an end point, where it is checked; what the jump
    /// does not see exactly is the WEC between the two points it interpolates. Measured
    /// against the reference over 4600 random failure states (the supervisor crate's
    /// `tests/admit_agreement.rs`): the same decision in all but 3, at the landing speed
    /// limit; 4.2-6.5x fewer planner steps.
    pub fn admit(
        &mut self,
        p_f: &Vector3<f64>,
        v_f: &Vector3<f64>,
    ) -> Result<Admission, LinearRefusal> {
        self.predict(p_f, v_f, true)
    }

    /// The reference of [`Self::admit`]: the same prediction with one planner step per
    /// prediction step of [`PREDICT_STEP_S`] all the way (up to 1200 planner steps; about
    /// 0.25 ms on the planar square, BENCHMARKS.md "Issue 13"). Not used by the core; kept
    /// as the oracle of the admission's tests. Allocation-free.
    pub fn admit_full_prediction(
        &mut self,
        p_f: &Vector3<f64>,
        v_f: &Vector3<f64>,
    ) -> Result<Admission, LinearRefusal> {
        self.predict(p_f, v_f, false)
    }

    /// The prediction of [`Self::admit`] (`jump`: along freely braking straight segments)
    /// or of [`Self::admit_full_prediction`] (`!jump`).
    fn predict(
        &mut self,
        p_f: &Vector3<f64>,
        v_f: &Vector3<f64>,
        jump: bool,
    ) -> Result<Admission, LinearRefusal> {
        self.predictor.reset();
        self.prediction_steps = 0;
        self.prediction_lps = 0;
        self.jump_far = None;
        let (mut p, mut v) = (*p_f, *v_f);
        if self.planar {
            p.z = 0.0;
            v.z = 0.0;
        }
        let dims = if self.planar { 2 } else { 3 };
        let mut clearance = f64::INFINITY;
        let mut tau = [0.0; MAX_CABLES];
        let steps = (PREDICT_HORIZON_S / PREDICT_STEP_S).ceil() as usize;
        let mut k = 0;
        while k < steps {
            for d in 0..dims {
                clearance = clearance
                    .min(p[d] - self.box_min_m[d])
                    .min(self.box_max_m[d] - p[d]);
            }
            if clearance < self.admit_clearance_m {
                return Err(LinearRefusal::LeavesBox);
            }
            let speed = v.norm();
            if self.landing_branch && speed > ADMIT_SPEED_MAX_M_S {
                return Err(LinearRefusal::TooFast);
            }
            let s = self.state(&p, &v);
            self.prediction_steps += 1;
            let phase = self
                .predictor
                .step(&s, &mut tau[..self.n_cables])
                .map_err(|_| LinearRefusal::StateRejected)?;
            if phase == Phase::Hold {
                return Ok(Admission {
                    rest_after_s: k as f64 * PREDICT_STEP_S,
                    rest_point_m: p,
                    min_box_clearance_m: clearance,
                });
            }
            let mut f = self.gravity_m_s2 * self.mass_kg;
            for i in 0..self.n_cables {
                let u = self.anchors_m[i] - (p + self.attach_m[i]);
                let l = u.norm();
                if l < 1e-9 {
                    return Err(LinearRefusal::StateRejected);
                }
                f += u * (tau[i] / l);
            }
            let mut a = f / self.mass_kg;
            if self.planar {
                a.z = 0.0;
            }
            let v_before = v;
            v += a * PREDICT_STEP_S;
            p += v * PREDICT_STEP_S;
            k += 1;
            if jump && phase == Phase::StraightLine && k + 1 < steps {
                let m = self.straight_line_jump(&mut p, &mut v, &v_before, &a, steps - 1 - k);
                k += m;
            }
        }
        Err(LinearRefusal::NoRestWithinHorizon)
    }

    /// After a straight-line step of the prediction at the velocity `v_prev` (m/s) that gave
    /// the acceleration `a` (m/s^2) and moved the point mass to `(p, v)`: integrates the
    /// reference's next steps in one dimension along the line (the force stays along the
    /// velocity: `s' = lambda / m`, `lambda = clamp(-m s / T_b, lambda_min(x),
    /// lambda_max(x))`) with the WEC bounds interpolated linearly between the step's point
    /// and one WEC evaluation [`PREDICT_JUMP_MAX_FRACTION`] of the box ahead, as long as
    /// every step stays in the step's regime (free, or the same bound binding; inside or
    /// outside the residual workspace; the planner's steering and rest conditions not
    /// reached) with a margin, and one step short of where it would not. Moves `(p, v)`
    /// along and returns the number of reference steps skipped (at most `max_steps`; 0: no
    /// jump). The box clearance along the straight segment is least at its end points,
    /// where the prediction checks it.
    fn straight_line_jump(
        &mut self,
        p: &mut Vector3<f64>,
        v: &mut Vector3<f64>,
        v_prev: &Vector3<f64>,
        a: &Vector3<f64>,
        max_steps: usize,
    ) -> usize {
        let set = *self.predictor.settings();
        let (tb, rest, vt_star) = (
            set.brake_time_constant_s,
            set.rest_speed_m_s,
            set.v_t_threshold_m_s,
        );
        let speed_prev = v_prev.norm();
        if speed_prev < rest || tb <= 0.0 {
            return 0;
        }
        let r = *self.predictor.report();
        let (lmin0, lmax0, cmd) = (r.lambda_min_n, r.lambda_max_n, r.lambda_cmd_n);
        if !(lmin0.is_finite() && lmax0.is_finite() && cmd.is_finite()) {
            return 0;
        }
        let d = v_prev / speed_prev;
        // the tensions exerted the commanded force along the line and nothing across it
        let expected = d * (cmd / self.mass_kg);
        if (a - expected).norm() > 1e-6 * (1.0 + expected.norm()) {
            return 0;
        }
        let Some(brake_mode) = self.predictor.straight_line_mode() else {
            return 0;
        };
        let m_kg = self.mass_kg;
        let regime = |lmin: f64, lmax: f64, s: f64| -> Option<(i8, bool)> {
            // (binding bound: -1 lower, 0 none, 1 upper; inside), None within the margin
            let margin = JUMP_FORCE_MARGIN * (lmax - lmin).abs() + 1e-9;
            let target = -m_kg * s / tb;
            let bound = if target < lmin - margin {
                -1
            } else if target > lmax + margin {
                1
            } else if target > lmin + margin && target < lmax - margin {
                0
            } else {
                return None;
            };
            let inside = if lmin < -margin && lmax > margin {
                true
            } else if lmin > margin || lmax < -margin {
                false
            } else {
                return None;
            };
            Some((bound, inside))
        };
        let sp = if self.planar {
            Vector3::new(self.safe_point_m.x, self.safe_point_m.y, 0.0)
        } else {
            self.safe_point_m
        };
        // the planner's straight line outside the workspace steers again when
        // |v_t| > 10 v_t* or v_r < 0 (here with a margin)
        let aims_at_safe_point = |q: &Vector3<f64>, vv: &Vector3<f64>| -> bool {
            match (sp - q).try_normalize(1e-9) {
                Some(rr) => {
                    let v_r = rr.dot(vv);
                    v_r > 0.0 && (vv - rr * v_r).norm() < 0.9 * 10.0 * vt_star
                }
                None => false,
            }
        };
        let Some(r0) = regime(lmin0, lmax0, speed_prev) else {
            return 0;
        };
        // the state after the step, with the step's own bounds: no jump when it leaves the
        // regime already (no WEC evaluated ahead)
        let s_now = v.norm();
        if s_now < rest * (1.0 + 1e-6)
            || regime(lmin0, lmax0, s_now) != Some(r0)
            || (!brake_mode && !r0.1 && !aims_at_safe_point(p, v))
        {
            return 0;
        }
        // the WEC along the line at a point ahead of the step's point: the last one of this
        // line while it is still ahead by a tenth of the jump length, else a new one a jump
        // length ahead
        let p_prev = *p - *v * PREDICT_STEP_S; // the step's point
        let ahead = self
            .jump_far
            .filter(|(q, dq, _, _)| *dq == d && (q - p_prev).dot(&d) > 0.1 * self.jump_max_m);
        let (p_far, lmin1, lmax1) = match ahead {
            Some((q, _, lo, hi)) => (q, lo, hi),
            None => {
                let q = p_prev + d * self.jump_max_m;
                let s_far = self.state(&q, v);
                self.prediction_lps += 1;
                let Some((lo, hi)) = self.predictor.wec_along(&s_far, &[d.x, d.y, d.z]) else {
                    self.jump_far = None;
                    return 0;
                };
                self.jump_far = Some((q, d, lo, hi));
                (q, lo, hi)
            }
        };
        let len = (p_far - p_prev).dot(&d);
        // 1-D state along the line from the step's point: x (m), s (m/s)
        let mut x = (*p - p_prev).dot(&d);
        let mut s = v.dot(&d);
        // (x, s, steps) of the last state whose step stayed in the regime, and of the state
        // after it
        let mut prev_ok: Option<(f64, f64, usize)> = None;
        let mut last = (x, s, 0usize);
        let mut beyond = false;
        for j in 0..max_steps {
            // the state at the top of reference step k + j: does it stay in the regime?
            let t = x / len;
            if !(0.0..=1.0).contains(&t) {
                beyond = true; // past the interpolated stretch: not a change of regime
                break;
            }
            if s < rest * (1.0 + 1e-6) || (self.landing_branch && s > ADMIT_SPEED_MAX_M_S) {
                break;
            }
            let lmin = lmin0 + (lmin1 - lmin0) * t;
            let lmax = lmax0 + (lmax1 - lmax0) * t;
            if regime(lmin, lmax, s) != Some(r0) {
                break;
            }
            if brake_mode && lmin >= -JUMP_FORCE_MARGIN * (lmax - lmin).abs() {
                break; // the initial braking steers once no braking force is left
            }
            if !brake_mode && !r0.1 && !aims_at_safe_point(&(p_prev + d * x), &(d * s)) {
                break; // the straight line outside the workspace steers when it misses it
            }
            // one reference step along the line
            prev_ok = Some(last);
            let lambda = (-m_kg * s / tb).clamp(lmin, lmax);
            s += lambda / m_kg * PREDICT_STEP_S;
            x += s * PREDICT_STEP_S;
            last = (x, s, j + 1);
        }
        // up to the last state in the regime's interpolated stretch, else one step short of
        // the first state out of the regime
        let end = if beyond || last.2 == max_steps {
            Some(last)
        } else {
            prev_ok
        };
        let Some((xe, se, n)) = end else {
            return 0;
        };
        if n == 0 {
            return 0;
        }
        *p = p_prev + d * xe;
        *v = d * se;
        if self.planar {
            p.z = 0.0;
            v.z = 0.0;
        }
        n
    }

    /// Planner steps and extra WEC evaluations (jump checks) of the last prediction
    /// ([`Self::admit`] or [`Self::admit_full_prediction`]), for the tests and benches.
    pub fn prediction_work(&self) -> (usize, usize) {
        (self.prediction_steps, self.prediction_lps)
    }

    /// `true` while the landing has not ended: a table is attached and the landing is not
    /// yet at the safe point nor reported short of it (braking, planning or flying). The
    /// core's rest detection waits for it. Allocation-free.
    pub fn landing_pending(&self) -> bool {
        self.landing_branch
            && matches!(
                self.planner.report().landing,
                LandingStatus::NotStarted | LandingStatus::Planning | LandingStatus::Flying { .. }
            )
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

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    /// The 2-DOF prototype after a cut of cable 0 with a platform 10 % heavier than the
    /// robot file's (the campaign's mismatch): the branch's tensions drive a point mass
    /// integrated here (Newton's law with ideal cables, the true mass). It must come to rest
    /// at the safe point, and the observer's force must be the weight error `0.1 m g`
    /// (the physical oracle: at rest the cables carry the true weight).
    #[test]
    fn landing_comes_to_rest_at_the_safe_point_with_a_heavier_platform() {
        let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../configs/robots/prototype_2dof.toml");
        let robot = cdpr_model::Robot::from_toml_path(path).unwrap();
        let mut b = LinearBranch::try_build(&robot, 0, None, &[[0.65, 0.85, 0.0]]).unwrap();
        assert!(b.is_landing_branch());
        let m_true = 1.1 * robot.mass_kg();
        let g = robot.gravity_in_world_m_s2();
        let mut p = Vector3::new(0.643, 0.768, 0.0);
        let mut v = Vector3::new(-0.02, -0.21, 0.0);
        let dt = 1e-3;
        let mut tau = [0.0; MAX_CABLES];
        let cables = robot.cables();
        for _ in 0..8000 {
            b.step(&p, &v, &mut tau).unwrap();
            let mut f = g * m_true;
            for (i, c) in cables.iter().enumerate() {
                let t = tau[i];
                if i == 0 {
                    assert!(t.abs() < 1e-12, "the cut cable carries nothing");
                    continue;
                }
                assert!(t >= c.tension_min_n - 1e-9 && t <= c.tension_max_n + 1e-9);
                f += (c.anchor_in_world - p).try_normalize(1e-12).unwrap() * t;
            }
            v += f / m_true * dt;
            v.z = 0.0;
            p += v * dt;
        }
        let dist = (p - b.safe_point_m).norm();
        assert!(v.norm() < 5e-3, "speed {:.4} m/s after 8 s", v.norm());
        assert!(dist < 0.01, "{dist:.4} m from the safe point");
        let expected = g * (m_true - robot.mass_kg());
        let err = (b.observed_force_n() - expected).norm();
        assert!(
            err < 0.05,
            "observed {:?} vs {expected:?}",
            b.observed_force_n()
        );
    }
}
