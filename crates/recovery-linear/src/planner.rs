//! The on-line planner: one [`LinearRecovery::step`] per control cycle
//! (thesis 4.2.2-4.3.2, flow chart of 6.2 / Fig. 6.11).
//!
//! 1. **Start** (first cycle): if a force opposing the velocity is exertable
//!    (WEC along `v` has `lambda_min < 0`, test D of 7.1) go straight to braking;
//!    else run the connecting path.
//! 2. **Connecting path**: the exact LP (4.2)/(4.7), or the quadrant rule of 6.2,
//!    until `|v_t| < v_t*` (or the next cycle would reverse `v_t`).
//! 3. **Straight line**: WEC along `d = v/|v|` (or towards the safe point at
//!    rest): force `lambda d` with `lambda = clamp(-m|v|/T_b, lambda_min,
//!    lambda_max)`, i.e. the maximum braking force inside the residual
//!    workspace and the minimum force along `d` (towards the safe point) outside.
//! 4. **Hold**: below the rest speed inside the residual workspace, a feasible
//!    tension distribution (wec-zonotope) for a small PD demand around the rest point.
//! 5. **Landing** (with a sector table attached): at the hold after braking, the
//!    rest-to-rest law of 4.2.3 along the ray to the safe point inside the table's
//!    bounds ([`crate::plan_landing_law`]), tracked with the hold gains, then the
//!    hold at the safe point; out of reach: the nearest point of the ray a law reaches,
//!    with the reason ([`LandingStatus::ShortOfSafePoint`]). Deviation from 4.2.3: the
//!    thesis plans the law at the end of the connecting path with its radial speed;
//!    here it starts at rest after the on-line braking of 6.2 (the law is then linear
//!    in `1/T^2` and planned in one pass, allocation-free, in the cycle the hold starts).
//!
//! Every commanded tension lies in `[tau_min, min(tau_max, cap)]`; broken cables
//! are commanded exactly 0. After [`LinearRecovery::new`], `step` does not
//! allocate, lock or panic.

use crate::error::RecoveryError;
use crate::frames::{PathFrame, path_frame, perpendicular_pair};
use crate::lp::{BoxLp, LpSolution, LpStatus};
use crate::model::{Model, position_in_world};
use crate::motion_law::{LandingGap, StraightLaw, plan_landing_law};
use crate::quadrant::{QuadrantInput, quadrant_rule};
use crate::sectors::SectorTable;
use crate::settings::{ConnectingPathMethod, RecoverySettings};
use crate::{MAX_CABLES, MAX_DOF};
use cdpr_model::lp::BoundedSimplex;
use cdpr_model::{MotionType, Robot};
use nalgebra::Vector3;
use std::sync::Arc;
use wec_zonotope::{DistributionStatus, TensionDistributor};

/// Platform state: generalised pose and velocity (`dof` entries used; see the
/// contract: planar point `[x, y]`, spatial rigid `[x, y, z, rx, ry, rz]`; for
/// rigid bodies the angular velocity is in world, rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlatformState {
    /// Pose (m, rad).
    pub pose: [f64; MAX_DOF],
    /// Velocity (m/s, rad/s).
    pub twist: [f64; MAX_DOF],
}

impl PlatformState {
    /// From slices of length `dof`.
    pub fn from_slices(pose: &[f64], twist: &[f64]) -> Result<Self, RecoveryError> {
        if pose.len() > MAX_DOF || twist.len() != pose.len() {
            return Err(RecoveryError::SizeMismatch {
                input: "twist",
                found: twist.len(),
                required: pose.len(),
            });
        }
        let mut s = Self::default();
        s.pose[..pose.len()].copy_from_slice(pose);
        s.twist[..twist.len()].copy_from_slice(twist);
        Ok(s)
    }
}

/// Phase of the recovery commanded in this cycle (the outcome, a status).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Steering the velocity towards the safe point (LP (4.2)/(4.7) or quadrant rule).
    ConnectingPath,
    /// Braking / approaching along the straight line (on-line WEC along `v`).
    StraightLine,
    /// At rest inside the residual workspace: static hold.
    Hold,
    /// No feasible tensions for this cycle's problem: fallback tensions (still
    /// inside the limits) were commanded; the next cycle retries.
    Infeasible,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Start,
    Connecting,
    Brake,
    Straight,
    Hold,
    /// Flying the landing law of 4.2.3 to the safe point (reported as `StraightLine`).
    Land,
}

/// Where the landing (Fig. 4.2 flow after braking: sector table, polynomial law of
/// 4.2.3, rest at the safe point) stands.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum LandingStatus {
    /// No sector table attached: the recovery holds where braking ends (chapter 6.2 flow).
    #[default]
    NoTable,
    /// Braking or steering: the landing has not started.
    NotStarted,
    /// At rest after braking: looking for the law (one target per cycle, holding meanwhile).
    Planning,
    /// Flying the landing law (`duration_s`, from `start_distance_m` to `target_distance_m`).
    Flying {
        /// Law duration (s).
        duration_s: f64,
        /// Distance to the safe point where the law starts (m).
        start_distance_m: f64,
        /// Distance to the safe point where it ends (m; 0: the safe point).
        target_distance_m: f64,
    },
    /// The law has ended: holding at the safe point.
    AtSafePoint,
    /// The safe point is out of reach (the reason): holding at the nearest point of the
    /// ray to the safe point that the table admits a law to (or where braking ended).
    ShortOfSafePoint {
        /// Distance from the hold point to the safe point (m).
        distance_m: f64,
        /// Why the safe point itself is not reachable.
        reason: LandingGap,
    },
}

/// Landing state (the attached table and the law in flight).
#[derive(Debug, Clone)]
struct Landing {
    /// Shared: cloning a planner does not copy the table.
    table: Arc<SectorTable>,
    status: LandingStatus,
    /// Law in flight (valid in [`Mode::Land`]).
    law: StraightLaw,
    /// Unit vector from the safe point to the law's start point (world).
    dir_out: Vector3<f64>,
    /// Time since the law started (s).
    t_s: f64,
    /// Next target distance index of the search (target `k * distance_step_m`).
    next_k: usize,
    /// Why the safe point (`k = 0`) failed, once it did.
    first_gap: Option<LandingGap>,
}

/// Diagnostics of the last cycle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepReport {
    /// Tangential velocity `v_t` (m/s).
    pub v_t_m_s: f64,
    /// Radial velocity `v_r` (m/s).
    pub v_r_m_s: f64,
    /// Distance to the safe point (m).
    pub distance_m: f64,
    /// WEC along the straight-line direction: `lambda_min` (N), NaN if not computed.
    pub lambda_min_n: f64,
    /// WEC along the straight-line direction: `lambda_max` (N), NaN if not computed.
    pub lambda_max_n: f64,
    /// Commanded force along the straight line (N), NaN outside that phase.
    pub lambda_cmd_n: f64,
    /// Whether static equilibrium is feasible at this pose (residual workspace).
    pub in_residual_workspace: bool,
    /// The quadrant rule's tensions pushed away from the safe point (`f_r < 0`,
    /// condition 1 of 6.2) or did not brake `v_t` (condition 2), both with the weight
    /// included, and the exact LP (4.2) was used instead.
    pub quadrant_rule_overridden: bool,
    /// Landing status after this cycle.
    pub landing: LandingStatus,
}

/// The linear recovery planner for one failure scenario (broken cables).
#[derive(Debug, Clone)]
pub struct LinearRecovery {
    model: Model,
    settings: RecoverySettings,
    broken: [bool; MAX_CABLES],
    active: [usize; MAX_CABLES],
    n_active: usize,
    lo: [f64; MAX_CABLES],
    hi: [f64; MAX_CABLES],
    mode: Mode,
    hold_point: Vector3<f64>,
    speed_at_failure: f64,
    distributor: TensionDistributor,
    report: StepReport,
    /// Config hash of the robot (checked against an attached sector table).
    config_hash: u64,
    /// Landing with an attached sector table (None: hold where braking ends).
    landing: Option<Landing>,
    /// Workspaces of the LP engine, one per recurring LP of a cycle (indexed by [`LpRole`]),
    /// warm-started from that LP's previous basis.
    engines: [BoundedSimplex; LpRole::COUNT],
}

/// The recurring LPs of a cycle, each with its own warm-started engine workspace.
#[derive(Debug, Clone, Copy)]
enum LpRole {
    /// The WEC along a line, maximum.
    LineMax = 0,
    /// The WEC along a line, minimum.
    LineMin = 1,
    /// The connecting-path LP with the radial force cap.
    ConnectingPathCapped = 2,
    /// The connecting-path LP without the cap (or without the range row).
    ConnectingPath = 3,
    /// Static equilibrium and the braking fallback.
    Other = 4,
}

impl LpRole {
    const COUNT: usize = 5;
}

#[derive(Clone, Copy)]
struct Line {
    lmin: f64,
    lmax: f64,
    tmin: [f64; MAX_CABLES],
    tmax: [f64; MAX_CABLES],
}

impl LinearRecovery {
    /// Planner for `robot` with the cables `broken` (indices from 0) failed.
    /// Allocates its workspaces here, never in [`Self::step`].
    pub fn new(
        robot: &Robot,
        broken: &[usize],
        settings: RecoverySettings,
    ) -> Result<Self, RecoveryError> {
        settings.validate()?;
        let model = Model::new(robot);
        let m = model.m();
        let mut is_broken = [false; MAX_CABLES];
        for &b in broken {
            if b >= m {
                return Err(RecoveryError::CableIndex {
                    index: b,
                    n_cables: m,
                });
            }
            is_broken[b] = true;
        }
        let mut active = [0usize; MAX_CABLES];
        let mut n_active = 0;
        let mut lo = [0.0; MAX_CABLES];
        let mut hi = [0.0; MAX_CABLES];
        for (i, c) in robot.cables().iter().enumerate().take(m) {
            if is_broken[i] {
                continue;
            }
            active[n_active] = i;
            n_active += 1;
            lo[i] = c.tension_min_n;
            hi[i] = settings
                .tension_max_after_failure_n
                .map_or(c.tension_max_n, |cap| c.tension_max_n.min(cap));
            if hi[i] < lo[i] {
                return Err(RecoveryError::Setting {
                    setting: "tension_max_after_failure_n",
                    rule: "must not be below a cable's tension_min_n",
                });
            }
        }
        let nb = m - n_active;
        if n_active < 2 || nb == 0 {
            return Err(RecoveryError::TooFewCables {
                broken: nb,
                remaining: n_active,
                dof: model.dof(),
            });
        }
        if matches!(settings.method, ConnectingPathMethod::QuadrantRule { .. })
            && !model.motion().is_planar()
        {
            return Err(RecoveryError::Setting {
                setting: "method",
                rule: "the quadrant rule is for planar robots",
            });
        }
        let distributor = TensionDistributor::new(model.dof(), m)?;
        Ok(Self {
            model,
            settings,
            broken: is_broken,
            active,
            n_active,
            lo,
            hi,
            mode: Mode::Start,
            hold_point: Vector3::zeros(),
            speed_at_failure: 0.0,
            distributor,
            report: StepReport::default(),
            config_hash: robot.config_hash(),
            landing: None,
            engines: std::array::from_fn(|_| {
                let mut e = BoundedSimplex::new();
                e.set_warm_start(true);
                e
            }),
        })
    }

    /// After-failure lower tension limits, all cables (N; 0 for broken ones).
    #[must_use]
    pub fn tension_min_n(&self) -> &[f64] {
        &self.lo[..self.model.m()]
    }

    /// After-failure upper tension limits, all cables (N; 0 for broken ones).
    #[must_use]
    pub fn tension_max_n(&self) -> &[f64] {
        &self.hi[..self.model.m()]
    }

    /// Whether cable `i` is broken in this scenario.
    #[must_use]
    pub fn is_broken(&self, i: usize) -> bool {
        self.broken.get(i).copied().unwrap_or(false)
    }

    /// Diagnostics of the last [`Self::step`].
    #[must_use]
    pub fn report(&self) -> &StepReport {
        &self.report
    }

    /// Settings in use.
    #[must_use]
    pub fn settings(&self) -> &RecoverySettings {
        &self.settings
    }

    /// The straight line the next [`Self::step`] continues, if any: `Some(true)` for the
    /// braking from the failure instant on (test D of 7.1: a braking force existed then,
    /// it steers once none is left), `Some(false)` for the straight line entered later
    /// (it steers again outside the residual workspace when it misses the safe point),
    /// `None` in the other phases (steering, hold, landing). Allocation-free.
    #[must_use]
    pub fn straight_line_mode(&self) -> Option<bool> {
        match self.mode {
            Mode::Brake => Some(true),
            Mode::Straight => Some(false),
            _ => None,
        }
    }

    /// Restarts the recovery (next step is the failure instant).
    pub fn reset(&mut self) {
        self.mode = Mode::Start;
        if let Some(l) = &mut self.landing {
            l.status = LandingStatus::NotStarted;
            l.next_k = 0;
            l.first_gap = None;
        }
    }

    /// Attaches the offline sector table of this failure scenario (4.2.1): after
    /// braking the recovery flies the landing law of 4.2.3 inside the table's bounds
    /// to the safe point and holds there (Fig. 4.2 flow). The table must be for this
    /// robot ([`RecoveryError::StaleTable`]), these broken cables
    /// ([`RecoveryError::ScenarioMismatch`]), this safe point and this tension cap
    /// ([`RecoveryError::TableMismatch`]). Start-up only (moves the table in).
    pub fn attach_sector_table(&mut self, table: SectorTable) -> Result<(), RecoveryError> {
        self.attach_shared_sector_table(Arc::new(table))
    }

    /// [`Self::attach_sector_table`] with a shared table (planners of the same scenario,
    /// or clones of one, read the same table). Start-up only.
    pub fn attach_shared_sector_table(
        &mut self,
        table: Arc<SectorTable>,
    ) -> Result<(), RecoveryError> {
        if table.format != crate::sectors::SECTOR_TABLE_FORMAT {
            return Err(RecoveryError::TableFormat {
                found: table.format,
                expected: crate::sectors::SECTOR_TABLE_FORMAT,
            });
        }
        if table.config_hash != self.config_hash {
            return Err(RecoveryError::StaleTable {
                table: table.config_hash,
                robot: self.config_hash,
            });
        }
        let mut a = table.broken_cables.clone();
        a.sort_unstable();
        let b: Vec<usize> = (0..self.model.m()).filter(|i| self.broken[*i]).collect();
        if a != b {
            return Err(RecoveryError::ScenarioMismatch {
                table: table.broken_cables.clone(),
                requested: b,
            });
        }
        let (_, _, sp) = self.points(&PlatformState::default());
        let ts = Vector3::from(table.safe_point_in_world_m);
        if (sp - ts).norm() > 1e-9 {
            return Err(RecoveryError::TableMismatch {
                field: "safe_point_in_world_m",
            });
        }
        if table.tension_max_after_failure_n != self.settings.tension_max_after_failure_n {
            return Err(RecoveryError::TableMismatch {
                field: "tension_max_after_failure_n",
            });
        }
        if table.sectors.is_empty()
            || table.distance_step_m.is_nan()
            || table.distance_step_m <= 0.0
        {
            return Err(RecoveryError::TableMismatch { field: "sectors" });
        }
        self.landing = Some(Landing {
            table,
            status: LandingStatus::NotStarted,
            law: StraightLaw {
                duration_s: 0.0,
                coeffs: [0.0; 6],
                sector: 0,
            },
            dir_out: Vector3::zeros(),
            t_s: 0.0,
            next_k: 0,
            first_gap: None,
        });
        Ok(())
    }

    /// The attached sector table, if any.
    #[must_use]
    pub fn sector_table(&self) -> Option<&SectorTable> {
        self.landing.as_ref().map(|l| l.table.as_ref())
    }

    /// The landing law in flight or last flown, with the unit vector from the safe point
    /// to its start point (world): the reference is `SP + dir * d(t)`.
    #[must_use]
    pub fn landing_law(&self) -> Option<(StraightLaw, [f64; 3])> {
        let l = self.landing.as_ref()?;
        (l.law.duration_s > 0.0).then_some((l.law, l.dir_out.into()))
    }

    /// One control cycle: writes the commanded tensions of all `m` cables (N)
    /// into `tensions_out` and returns the phase. Allocation-free, no panics.
    /// The landing law (with a sector table attached) is reported as
    /// [`Phase::StraightLine`]; [`StepReport::landing`] tells it apart.
    pub fn step(
        &mut self,
        state: &PlatformState,
        tensions_out: &mut [f64],
    ) -> Result<Phase, RecoveryError> {
        let r = self.step_inner(state, tensions_out);
        self.report.landing = self
            .landing
            .as_ref()
            .map_or(LandingStatus::NoTable, |l| l.status);
        r
    }

    fn step_inner(
        &mut self,
        state: &PlatformState,
        tensions_out: &mut [f64],
    ) -> Result<Phase, RecoveryError> {
        let m = self.model.m();
        let dof = self.model.dof();
        if tensions_out.len() != m {
            return Err(RecoveryError::SizeMismatch {
                input: "tensions_out",
                found: tensions_out.len(),
                required: m,
            });
        }
        if !state.pose[..dof]
            .iter()
            .chain(state.twist[..dof].iter())
            .all(|v| v.is_finite())
        {
            return Err(RecoveryError::NonFinite { input: "state" });
        }
        if !self.model.update(&state.pose) {
            return Err(RecoveryError::NonFinite {
                input: "state.pose (attachment at an anchor)",
            });
        }
        let (p, v, sp) = self.points(state);
        let speed = v.norm();
        let frame = path_frame(&p, &v, &sp, self.model.motion().is_planar());
        self.report = StepReport {
            lambda_min_n: f64::NAN,
            lambda_max_n: f64::NAN,
            lambda_cmd_n: f64::NAN,
            ..StepReport::default()
        };
        if let Some(f) = &frame {
            self.report.v_t_m_s = f.v_t;
            self.report.v_r_m_s = f.v_r;
            self.report.distance_m = f.distance_m;
        }
        let moment = self.moment_demand(state);
        let mass = self.model.mass_kg();

        let rest = self.settings.rest_speed_m_s;
        let vt_star = self.settings.v_t_threshold_m_s;
        // the WEC along a direction already solved this cycle (the braking test of the first
        // cycle): the straight line of the same cycle along the same direction reuses it
        let mut solved: Option<(Vector3<f64>, Option<Line>)> = None;
        if self.mode == Mode::Start {
            self.speed_at_failure = speed;
            self.mode = Mode::Connecting;
            match v.try_normalize(1e-9) {
                Some(d) if speed >= rest => {
                    if self.settings.brake_first_if_possible {
                        let l = self.line_wec(&d, &moment);
                        if l.as_ref().is_some_and(|l| l.lmin < 0.0) {
                            self.mode = Mode::Brake; // a braking force exists (6.2 phase 1, test D)
                        }
                        solved = Some((d, l));
                    }
                }
                _ => self.mode = Mode::Straight,
            }
        }
        if self.mode == Mode::Land {
            return Ok(self.land(&p, &v, &sp, &moment, tensions_out));
        }
        // transitions
        if self.mode == Mode::Brake && speed < rest {
            self.mode = Mode::Straight;
        }
        if self.mode == Mode::Connecting && frame.is_none_or(|f| f.v_t.abs() < vt_star) {
            self.mode = Mode::Straight;
        }
        // residual-workspace membership, not needed while steering. On the straight line it
        // comes free with the WEC along the line: static equilibrium is lambda = 0 in
        // [lambda_min, lambda_max] (no force along the line exertable: not inside).
        let dir = if speed >= rest {
            v.try_normalize(1e-12)
        } else {
            frame.map(|f| f.r)
        };
        let mut line = None;
        let inside = match (self.mode, dir) {
            (Mode::Straight | Mode::Brake, Some(d)) => {
                line = self.line_wec_once(&d, &moment, &mut solved);
                line.as_ref()
                    .is_some_and(|l| l.lmin <= 0.0 && l.lmax >= 0.0)
            }
            (Mode::Connecting, _) => false,
            _ => self.static_feasible(&moment),
        };
        self.report.in_residual_workspace = inside;
        if self.mode == Mode::Straight && speed >= rest && !inside {
            // outside the residual workspace the straight line must aim at the safe point
            if frame.is_some_and(|f| f.v_t.abs() > 10.0 * vt_star || f.v_r < 0.0) {
                self.mode = Mode::Connecting;
            }
        }
        let mut entered_hold = false;
        if matches!(self.mode, Mode::Straight | Mode::Brake) && speed < rest && inside {
            entered_hold = true;
            self.mode = Mode::Hold;
            self.hold_point = p;
            if let Some(l) = &mut self.landing
                && l.status == LandingStatus::NotStarted
            {
                l.status = LandingStatus::Planning;
                l.next_k = 0;
                l.first_gap = None;
            }
        }
        if self.mode == Mode::Connecting {
            if let Some(f) = frame {
                let (ok, phase) = self.connecting(&f, &moment, tensions_out);
                if !ok {
                    self.fallback_brake(&v, frame.as_ref(), tensions_out);
                    return Ok(Phase::Infeasible);
                }
                // would the next cycle reverse v_t? then the straight line starts next cycle
                let a_t = self.force_along(&f.t, tensions_out) / mass;
                let v_t_next = f.v_t + a_t * self.settings.cycle_s;
                if f.v_t.abs() >= vt_star && v_t_next * f.v_t <= 0.0 {
                    self.mode = Mode::Straight;
                }
                return Ok(phase);
            }
            self.mode = Mode::Straight;
        }
        if self.mode == Mode::Hold {
            // the search starts the cycle after the hold starts and a law found starts the
            // cycle after the search (each cycle does one of: braking end, search, law):
            // holding meanwhile, at rest where the law starts
            if !entered_hold
                && self
                    .landing
                    .as_ref()
                    .is_some_and(|l| l.status == LandingStatus::Planning)
            {
                self.landing_search(&p, &sp);
            }
            let found = self.mode == Mode::Land;
            self.mode = Mode::Hold;
            let phase = self.hold(&p, &v, &moment, tensions_out);
            if found {
                if self.mode == Mode::Hold {
                    self.mode = Mode::Land; // the law's t = 0 is the next cycle
                } else if let Some(l) = &mut self.landing {
                    // not holdable here after all: braking resumes, the landing is planned
                    // again at the next hold
                    l.status = LandingStatus::NotStarted;
                }
            }
            return Ok(phase);
        }
        // straight line (or the initial braking): along v, or towards the safe point at rest
        let Some(dir) = dir else {
            return Ok(self.hold(&p, &v, &moment, tensions_out));
        };
        if line.is_none() {
            line = self.line_wec_once(&dir, &moment, &mut solved);
        }
        let Some(line) = line else {
            // no force along the line is exertable: steer with the LP, else maximum deceleration
            if let Some(f) = frame
                && self.connecting(&f, &moment, tensions_out).0
            {
                self.mode = Mode::Connecting;
                return Ok(Phase::ConnectingPath);
            }
            self.fallback_brake(&v, frame.as_ref(), tensions_out);
            return Ok(Phase::Infeasible);
        };
        if self.mode == Mode::Brake && line.lmin >= 0.0 {
            self.mode = Mode::Connecting; // braking no longer possible: steer instead
        }
        let target = -mass * speed / self.settings.brake_time_constant_s;
        let lambda = target.clamp(line.lmin, line.lmax);
        self.report.lambda_min_n = line.lmin;
        self.report.lambda_max_n = line.lmax;
        self.report.lambda_cmd_n = lambda;
        let span = line.lmax - line.lmin;
        let a = if span > 1e-12 {
            (lambda - line.lmin) / span
        } else {
            0.0
        };
        for t in tensions_out.iter_mut() {
            *t = 0.0;
        }
        for k in 0..self.n_active {
            let i = self.active[k];
            let t = line.tmin[k] + a * (line.tmax[k] - line.tmin[k]);
            tensions_out[i] = t.clamp(self.lo[i], self.hi[i]);
        }
        Ok(Phase::StraightLine)
    }

    /// WEC along the force direction `d` (unit, world) at `state`'s pose with the
    /// after-failure limits: `(lambda_min, lambda_max)` in N, `None` if no force
    /// along `d` is exertable. Allocation-free.
    pub fn wec_along(&mut self, state: &PlatformState, d: &[f64; 3]) -> Option<(f64, f64)> {
        if !self.model.update(&state.pose) {
            return None;
        }
        let moment = self.moment_demand(state);
        self.line_wec(&Vector3::from(*d), &moment)
            .map(|l| (l.lmin, l.lmax))
    }

    /// Position, velocity and safe point (world; `z = 0` planar) of `state`.
    fn points(&self, state: &PlatformState) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let motion = self.model.motion();
        let mut sp = Vector3::from(self.settings.safe_point_in_world_m);
        if motion.is_planar() {
            sp.z = 0.0;
        }
        (
            position_in_world(motion, &state.pose),
            position_in_world(motion, &state.twist),
            sp,
        )
    }

    /// Moment demand for rigid bodies (angular damping), zero otherwise.
    /// Uses the rotation of the last [`Model::update`] (the pose of `st`).
    fn moment_demand(&self, st: &PlatformState) -> [f64; 3] {
        let kd = self.settings.attitude_kd_1_s;
        let inertia = self.model.inertia_in_platform_kg_m2();
        match self.model.motion() {
            MotionType::PlanarRigidBody => [-kd * inertia[(2, 2)] * st.twist[2], 0.0, 0.0],
            MotionType::SpatialRigidBody => {
                let r = self.model.rotation();
                let w = Vector3::new(st.twist[3], st.twist[4], st.twist[5]);
                let iwv = r * inertia * r.transpose() * w; // I_world w, I_world = R I R^T
                (-kd * iwv + w.cross(&iwv)).into()
            }
            _ => [0.0; 3],
        }
    }

    fn n_moment(&self) -> usize {
        self.model.dof() - self.model.n_force()
    }

    /// Row `dir^T S_f` over the active cables and `dir^T w_f`.
    fn force_row(&self, dir: &Vector3<f64>) -> ([f64; MAX_CABLES], f64) {
        let nf = self.model.n_force();
        let mut row = [0.0; MAX_CABLES];
        for k in 0..self.n_active {
            let col = self.model.column(self.active[k]);
            row[k] = (0..nf).map(|r| dir[r] * col[r]).sum();
        }
        let w_ext = self.model.w_ext();
        let w = (0..nf).map(|r| dir[r] * w_ext[r]).sum();
        (row, w)
    }

    /// Cable force along `dir` plus the external force along `dir` (N), all-cable tensions.
    fn force_along(&self, dir: &Vector3<f64>, tau: &[f64]) -> f64 {
        let nf = self.model.n_force();
        let mut f = 0.0;
        for r in 0..nf {
            let mut s = self.model.w_ext()[r];
            for (i, t) in tau.iter().enumerate().take(self.model.m()) {
                s += self.model.s(r, i) * t;
            }
            f += dir[r] * s;
        }
        f
    }

    fn base_lp(&self, moment: &[f64; 3]) -> BoxLp {
        let mut lp = BoxLp::with_vars(self.n_active);
        self.fill_base_lp(moment, &mut lp);
        lp
    }

    /// [`Self::base_lp`] written into `lp` (a fresh [`BoxLp::with_vars`] of the active
    /// cables): the per-cycle LPs are built in place, not moved through return values.
    fn fill_base_lp(&self, moment: &[f64; 3], lp: &mut BoxLp) {
        for k in 0..self.n_active {
            let i = self.active[k];
            lp.lo[k] = self.lo[i];
            lp.hi[k] = self.hi[i];
        }
        let nf = self.model.n_force();
        for j in 0..self.n_moment() {
            let r = nf + j;
            let mut row = [0.0; MAX_CABLES];
            for k in 0..self.n_active {
                row[k] = self.model.s(r, self.active[k]);
            }
            lp.push_eq(&row[..self.n_active], moment[j] - self.model.w_ext()[r]);
        }
    }

    fn scatter(&self, x: &[f64; MAX_CABLES], out: &mut [f64]) {
        for t in out.iter_mut() {
            *t = 0.0;
        }
        for k in 0..self.n_active {
            let i = self.active[k];
            out[i] = x[k].clamp(self.lo[i], self.hi[i]);
        }
    }

    /// Always-feasible fallback: the box-only LP maximising the deceleration
    /// `-v^T S_f tau` (or the force towards the safe point when at rest).
    fn fallback_brake(&mut self, v: &Vector3<f64>, frame: Option<&PathFrame>, out: &mut [f64]) {
        let dir = match (v.try_normalize(1e-12), frame) {
            (Some(d), _) if v.norm() >= self.settings.rest_speed_m_s => -d,
            (_, Some(f)) => f.r,
            (Some(d), None) => -d,
            (None, None) => {
                self.fallback(out);
                return;
            }
        };
        let (row, _) = self.force_row(&dir);
        let mut lp = BoxLp::with_vars(self.n_active);
        for k in 0..self.n_active {
            let i = self.active[k];
            lp.lo[k] = self.lo[i];
            lp.hi[k] = self.hi[i];
            lp.c[k] = row[k];
        }
        let sol = self.solve(&lp, LpRole::Other);
        if sol.status == LpStatus::Optimal {
            self.scatter(&sol.x, out);
        } else {
            self.fallback(out);
        }
    }

    fn fallback(&self, out: &mut [f64]) {
        for (i, t) in out.iter_mut().enumerate() {
            *t = if self.broken[i] { 0.0 } else { self.lo[i] };
        }
    }

    /// The connecting-path LP (4.2) planar / (4.7) spatial at `f` (without the optional radial cap).
    fn build_cp_lp(&self, f: &PathFrame, moment: &[f64; 3]) -> BoxLp {
        let mut lp = self.base_lp(moment);
        let sgn = if f.v_t >= 0.0 { 1.0 } else { -1.0 };
        let (trow, _) = self.force_row(&f.t);
        let (rrow, rw) = self.force_row(&f.r);
        let radial = f.v_t.abs() < self.settings.v_t_threshold_m_s;
        let sgn_r = if f.v_r >= 0.0 { 1.0 } else { -1.0 };
        for k in 0..self.n_active {
            // (4.2)/(4.7): maximise -sgn(v_t) f_t; moving straight away (v_t ~ 0, v_r < 0): maximise f_r
            lp.c[k] = if radial {
                -sgn_r * rrow[k]
            } else {
                -sgn * trow[k]
            };
        }
        if !self.model.motion().is_planar() {
            let (zrow, zw) = self.force_row(&f.z);
            lp.push_eq(&zrow[..self.n_active], -zw); // motion plane (4.7)
        }
        lp.has_ineq = true;
        lp.g_ineq = rrow;
        lp.h_ineq = -rw; // r^T (S tau + w_ext) >= 0
        lp
    }

    /// The connecting-path LP (4.2)/(4.7) this planner would solve at `state`
    /// (variables: the intact cables in index order), e.g. to compare with a
    /// reference solver. `None` at the safe point. Allocation-free.
    pub fn connecting_path_lp(&mut self, state: &PlatformState) -> Option<BoxLp> {
        if !self.model.update(&state.pose) {
            return None;
        }
        let (p, v, sp) = self.points(state);
        let f = path_frame(&p, &v, &sp, self.model.motion().is_planar())?;
        let moment = self.moment_demand(state);
        Some(self.build_cp_lp(&f, &moment))
    }

    /// Connecting-path tensions; `(feasible, phase)`.
    fn connecting(&mut self, f: &PathFrame, moment: &[f64; 3], out: &mut [f64]) -> (bool, Phase) {
        if let ConnectingPathMethod::QuadrantRule { v_max_m_s } = self.settings.method {
            let mut units = [[0.0; 3]; MAX_CABLES];
            let mut tmin = [0.0; MAX_CABLES];
            let mut tmax = [0.0; MAX_CABLES];
            for k in 0..self.n_active {
                let i = self.active[k];
                units[k] = [self.model.s(0, i), self.model.s(1, i), 0.0];
                tmin[k] = self.lo[i];
                tmax[k] = self.hi[i];
            }
            let w_ext = self.model.w_ext();
            let inp = QuadrantInput {
                unit_vectors: &units[..self.n_active],
                tau_min: &tmin[..self.n_active],
                tau_max: &tmax[..self.n_active],
                weight_n: [w_ext[0], w_ext[1], 0.0],
                d: f.r.into(),
                o: f.t.into(),
                v_o: f.v_t,
                speed_at_failure_m_s: self.speed_at_failure,
                v_max_m_s,
            };
            let mut x = [0.0; MAX_CABLES];
            let _ = quadrant_rule(&inp, &mut x[..self.n_active]);
            self.scatter(&x, out);
            // where the law fails, the exact LP: condition 1 of 6.2 (f_d >= 0, with the weight)
            // or condition 2 (the total f_o brakes v_o, with the weight) violated
            let sgn = if f.v_t >= 0.0 { 1.0 } else { -1.0 };
            if self.force_along(&f.r, out) >= 0.0 && -sgn * self.force_along(&f.t, out) > 0.0 {
                return (true, Phase::ConnectingPath);
            }
            self.report.quadrant_rule_overridden = true;
        }
        let mut lp = self.build_cp_lp(f, moment);
        let rw = self.force_row(&f.r).1;
        if let Some(cap) = self.settings.radial_force_max_n {
            lp.h_ineq_hi = cap - rw;
            let sol = self.solve(&lp, LpRole::ConnectingPathCapped);
            if sol.status == LpStatus::Optimal {
                self.scatter(&sol.x, out);
                return (true, Phase::ConnectingPath);
            }
            lp.h_ineq_hi = f64::INFINITY;
        }
        let sol = self.solve(&lp, LpRole::ConnectingPath);
        if sol.status == LpStatus::Optimal {
            self.scatter(&sol.x, out);
            return (true, Phase::ConnectingPath);
        }
        // fallback: maximal braking without the radial constraint, else lower bounds
        lp.has_ineq = false;
        let sol = self.solve(&lp, LpRole::ConnectingPath);
        if sol.status == LpStatus::Optimal {
            self.scatter(&sol.x, out);
        } else {
            self.fallback(out);
        }
        (false, Phase::Infeasible)
    }

    /// [`Self::line_wec`] along `d`, or the answer already in `solved` when it is for the
    /// same direction (same cycle, same pose, same LPs); the answer is kept in `solved`.
    fn line_wec_once(
        &mut self,
        d: &Vector3<f64>,
        moment: &[f64; 3],
        solved: &mut Option<(Vector3<f64>, Option<Line>)>,
    ) -> Option<Line> {
        if let Some((dir, line)) = solved
            && dir == d
        {
            return *line;
        }
        let line = self.line_wec(d, moment);
        *solved = Some((*d, line));
        line
    }

    /// WEC along `d` (force space) with the moment rows fixed: `lambda` range and tensions.
    fn line_wec(&mut self, d: &Vector3<f64>, moment: &[f64; 3]) -> Option<Line> {
        let mut lp = BoxLp::with_vars(self.n_active);
        let dw = self.fill_line_lp(d, moment, &mut lp);
        let drow = lp.c;
        let smax = self.solve(&lp, LpRole::LineMax);
        if smax.status != LpStatus::Optimal {
            return None;
        }
        for k in 0..self.n_active {
            lp.c[k] = -drow[k];
        }
        let smin = self.solve(&lp, LpRole::LineMin);
        if smin.status != LpStatus::Optimal {
            return None;
        }
        let val =
            |x: &[f64; MAX_CABLES]| (0..self.n_active).map(|k| drow[k] * x[k]).sum::<f64>() + dw;
        Some(Line {
            lmin: val(&smin.x),
            lmax: val(&smax.x),
            tmin: smin.x,
            tmax: smax.x,
        })
    }

    /// The LP of the WEC along `d` (maximising `lambda - d^T w_ext`, i.e. `c = d^T S_f`;
    /// its minimum is the same LP with `-c`), written into `lp` (a fresh
    /// [`BoxLp::with_vars`] of the active cables); returns `d^T w_ext` (N).
    fn fill_line_lp(&self, d: &Vector3<f64>, moment: &[f64; 3], lp: &mut BoxLp) -> f64 {
        self.fill_base_lp(moment, lp);
        if self.model.motion().is_planar() {
            let e = Vector3::new(-d.y, d.x, 0.0);
            let (row, w) = self.force_row(&e);
            lp.push_eq(&row[..self.n_active], -w);
        } else {
            let (e1, e2) = perpendicular_pair(d);
            let (row, w) = self.force_row(&e1);
            lp.push_eq(&row[..self.n_active], -w);
            let (row, w) = self.force_row(&e2);
            lp.push_eq(&row[..self.n_active], -w);
        }
        let (drow, dw) = self.force_row(d);
        lp.c[..self.n_active].copy_from_slice(&drow[..self.n_active]);
        dw
    }

    /// Static equilibrium feasible at the current pose (residual workspace membership).
    fn static_feasible(&mut self, moment: &[f64; 3]) -> bool {
        let lp = self.build_static_lp(moment);
        self.solve(&lp, LpRole::Other).status == LpStatus::Optimal
    }

    /// The static tension distribution `S tau + w_ext = [0; moment]` in the box (zero objective).
    fn build_static_lp(&self, moment: &[f64; 3]) -> BoxLp {
        let mut lp = self.base_lp(moment);
        for r in 0..self.model.n_force() {
            let mut e = Vector3::zeros();
            e[r] = 1.0;
            let (row, w) = self.force_row(&e);
            lp.push_eq(&row[..self.n_active], -w);
        }
        lp
    }

    /// The LP of the WEC along the force direction `d_in_world` (unit) at `state`:
    /// maximise `d^T S_f tau` (= `lambda_max - d^T w_ext`; `lambda_min` is the minimum,
    /// the same LP with `-c`) with the force off the line and the moment demand fixed
    /// (variables: the intact cables in index order), and `d^T w_ext` (N). E.g. to
    /// compare with a reference solver. `None` when the pose is invalid. Allocation-free.
    pub fn line_wec_lp(
        &mut self,
        state: &PlatformState,
        d_in_world: &[f64; 3],
    ) -> Option<(BoxLp, f64)> {
        if !self.model.update(&state.pose) {
            return None;
        }
        let moment = self.moment_demand(state);
        let mut lp = BoxLp::with_vars(self.n_active);
        let dw = self.fill_line_lp(&Vector3::from(*d_in_world), &moment, &mut lp);
        Some((lp, dw))
    }

    /// The static-equilibrium LP (residual-workspace membership: feasible or not, zero
    /// objective) this planner would solve at `state` (variables: the intact cables in
    /// index order). `None` when the pose is invalid. Allocation-free.
    pub fn static_equilibrium_lp(&mut self, state: &PlatformState) -> Option<BoxLp> {
        if !self.model.update(&state.pose) {
            return None;
        }
        let moment = self.moment_demand(state);
        Some(self.build_static_lp(&moment))
    }

    /// Solves `lp` with the planner's engine workspace for `role`. The planner's LPs are
    /// built from finite, validated data; should the engine still reject one, the
    /// solution is reported not optimal and the caller falls back to safe tensions.
    fn solve(&mut self, lp: &BoxLp, role: LpRole) -> LpSolution {
        lp.solve_with(&mut self.engines[role as usize])
            .unwrap_or(LpSolution {
                status: LpStatus::Infeasible,
                x: lp.lo,
                objective: f64::NAN,
                ineq_active: false,
            })
    }

    /// One target of the landing search (Fig. 4.2 after braking): the safe point first
    /// (`k = 0`), then points of the ray `k * distance_step_m` from it, nearest first;
    /// the first with a rest-to-rest law inside the table's bounds is flown.
    fn landing_search(&mut self, p: &Vector3<f64>, sp: &Vector3<f64>) {
        let mass = self.model.mass_kg();
        let margin = self.settings.landing_margin_fraction;
        let Some(l) = &mut self.landing else {
            return;
        };
        let off = p - sp;
        let d0 = off.norm();
        if d0 < self.settings.landing_tolerance_m {
            l.status = LandingStatus::AtSafePoint;
            self.hold_point = *sp;
            return;
        }
        let d_t = l.next_k as f64 * l.table.distance_step_m;
        if d_t >= d0 - self.settings.landing_tolerance_m {
            // no law from here: the braking stop point (inside the residual workspace) is
            // the nearest point of the ray the table admits
            l.status = LandingStatus::ShortOfSafePoint {
                distance_m: d0,
                reason: l.first_gap.unwrap_or(LandingGap::ForceBoundsExcludeLaw),
            };
            return;
        }
        let pos = [p.x, p.y, p.z];
        let sector = l.table.sector_of(&pos);
        match plan_landing_law(&l.table, sector, d0, d_t, mass, margin) {
            Ok(law) => {
                l.law = law;
                l.dir_out = off / d0;
                l.t_s = 0.0;
                l.status = LandingStatus::Flying {
                    duration_s: law.duration_s,
                    start_distance_m: d0,
                    target_distance_m: d_t,
                };
                self.mode = Mode::Land;
            }
            Err(g) => {
                if l.next_k == 0 {
                    l.first_gap = Some(g);
                }
                l.next_k += 1;
            }
        }
    }

    /// One cycle of the landing law: reference `SP + dir d(t)` with its speed and
    /// acceleration, acceleration demand `a_ref + kp (p_ref - p) + kd (v_ref - v)` (the
    /// hold gains), tensions by the tension distributor (weight included); when that
    /// demand is not exertable, the WEC along the ray clamps the force along it (zero
    /// force across). At the law's end: hold at its end point.
    fn land(
        &mut self,
        p: &Vector3<f64>,
        v: &Vector3<f64>,
        sp: &Vector3<f64>,
        moment: &[f64; 3],
        out: &mut [f64],
    ) -> Phase {
        let Some(l) = &self.landing else {
            self.mode = Mode::Hold;
            return self.hold(p, v, moment, out);
        };
        let (law, dir, t) = (l.law, l.dir_out, l.t_s);
        let (d, dd, ddd) = law.sample(t);
        let p_ref = sp + dir * d;
        let v_ref = dir * dd;
        let a_ref = dir * ddd;
        let (m, dof, nf) = (self.model.m(), self.model.dof(), self.model.n_force());
        let (kp, kd, mass) = (
            self.settings.hold_kp_1_s2,
            self.settings.hold_kd_1_s,
            self.model.mass_kg(),
        );
        let a_des = a_ref + kp * (p_ref - p) + kd * (v_ref - v);
        let mut w_req = [0.0; MAX_DOF];
        for r in 0..nf {
            w_req[r] = mass * a_des[r];
        }
        w_req[nf..dof].copy_from_slice(&moment[..dof - nf]);
        let toward = -dir;
        self.report.lambda_cmd_n = mass * a_des.dot(&toward);
        let mut tau = [0.0; MAX_CABLES];
        let res = self.distributor.distribute(
            self.model.structure_matrix(),
            &self.lo[..m],
            &self.hi[..m],
            &w_req[..dof],
            Some(self.model.w_ext()),
            &mut tau[..m],
        );
        let mut phase = Phase::StraightLine;
        if let Ok(r) = res
            && r.status == DistributionStatus::Feasible
        {
            for i in 0..m {
                out[i] = if self.broken[i] {
                    0.0
                } else {
                    tau[i].clamp(self.lo[i], self.hi[i])
                };
            }
        } else if let Some(line) = self.line_wec(&toward, moment) {
            let lambda = self.report.lambda_cmd_n.clamp(line.lmin, line.lmax);
            self.report.lambda_min_n = line.lmin;
            self.report.lambda_max_n = line.lmax;
            self.report.lambda_cmd_n = lambda;
            self.interpolate(&line, lambda, out);
        } else {
            self.fallback_brake(v, None, out);
            phase = Phase::Infeasible;
        }
        let cycle = self.settings.cycle_s;
        let Some(l) = &mut self.landing else {
            return phase;
        };
        l.t_s = t + cycle;
        if l.t_s >= law.duration_s {
            let (d_end, _, _) = law.sample(law.duration_s);
            self.hold_point = sp + dir * d_end;
            l.status = if d_end <= self.settings.landing_tolerance_m {
                LandingStatus::AtSafePoint
            } else {
                LandingStatus::ShortOfSafePoint {
                    distance_m: d_end,
                    reason: l.first_gap.unwrap_or(LandingGap::ForceBoundsExcludeLaw),
                }
            };
            self.mode = Mode::Hold;
        }
        phase
    }

    /// Tensions of the force `lambda` along the line of `line` (interpolated between the
    /// two WEC extremes: exact, in bounds by convexity).
    fn interpolate(&self, line: &Line, lambda: f64, out: &mut [f64]) {
        let span = line.lmax - line.lmin;
        let a = if span > 1e-12 {
            (lambda - line.lmin) / span
        } else {
            0.0
        };
        for t in out.iter_mut() {
            *t = 0.0;
        }
        for k in 0..self.n_active {
            let i = self.active[k];
            let t = line.tmin[k] + a * (line.tmax[k] - line.tmin[k]);
            out[i] = t.clamp(self.lo[i], self.hi[i]);
        }
    }

    fn hold(
        &mut self,
        p: &Vector3<f64>,
        v: &Vector3<f64>,
        moment: &[f64; 3],
        out: &mut [f64],
    ) -> Phase {
        let (m, dof, nf) = (self.model.m(), self.model.dof(), self.model.n_force());
        let (kp, kd, mass) = (
            self.settings.hold_kp_1_s2,
            self.settings.hold_kd_1_s,
            self.model.mass_kg(),
        );
        let mut w_req = [0.0; MAX_DOF];
        for r in 0..nf {
            w_req[r] = mass * (-kp * (p[r] - self.hold_point[r]) - kd * v[r]);
        }
        w_req[nf..dof].copy_from_slice(&moment[..dof - nf]);
        let mut tau = [0.0; MAX_CABLES];
        for scale in [1.0, 0.0] {
            for r in 0..nf {
                w_req[r] *= scale;
            }
            let res = self.distributor.distribute(
                self.model.structure_matrix(),
                &self.lo[..m],
                &self.hi[..m],
                &w_req[..dof],
                Some(self.model.w_ext()),
                &mut tau[..m],
            );
            if let Ok(r) = res
                && r.status == DistributionStatus::Feasible
            {
                for i in 0..m {
                    out[i] = if self.broken[i] {
                        0.0
                    } else {
                        tau[i].clamp(self.lo[i], self.hi[i])
                    };
                }
                return Phase::Hold;
            }
        }
        // not holdable here: keep braking along the straight line next cycle
        self.mode = Mode::Straight;
        self.fallback(out);
        Phase::Infeasible
    }
}
