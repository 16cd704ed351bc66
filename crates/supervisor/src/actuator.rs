//! Actuator faults that are not cuts: loss of effectiveness (only a fraction `k` of the
//! motor torque reaches the drum) and a motor torque bias (a constant `b` adds at the drum
//! while the drive reports the commanded torque). Point-mass robots; motor encoders and
//! reported motor torques only (no load cells).
//!
//! # Residual
//!
//! The winch equation (thesis 2.10, [`cdpr_model::winch::Winch::tension_n`]) gives the
//! tension estimate `T_hat_i = (T_i - I_i beta_dd_i - C_i beta_d_i) / r_i` from the reported
//! torque `T_i`; the platform's inverse dynamics (`cdpr_model::dynamics::Dynamics`: mass
//! matrix and gravity wrench) gives the cable wrench the motion needs, `w_req = M a - w_ext`.
//! The wrench-balance residual is
//!
//! ```text
//! r_w = S(q) T_hat - w_req            (dof vector, N)
//! ```
//!
//! To avoid differentiating measured rates twice, every signal goes through the same
//! first-order low-pass `F` (time constant [`FILTER_TIME_S`]) and the filtered derivative is
//! taken as the rate of change of the filtered signal, `F(x_dot) = d/dt F(x)`: `beta_dd`
//! becomes `d/dt F(beta_d)`, the platform acceleration `d/dt F(v)`.
//!
//! A fault on cable `i` (true drum torque `k T_i + b_i` instead of `T_i`) puts the residual
//! along `S_i` with the magnitude `delta_i = (1 - k) T_i / r_i - b_i / r_i`: proportional to
//! the reported torque for a loss of effectiveness (`b = 0`), constant for a bias (`k = 1`).
//!
//! # Baseline
//!
//! Plant mismatch (mass, winch inertia and friction, anchors, drum radius) makes the
//! residual non-zero without a fault. Its part that the model can express is estimated on
//! line by a Kalman filter on the linear regression `r_w = Phi theta + noise` with the
//! parameters (random walks): the mass error (column `a - g`), per winch the inertia,
//! viscous and Coulomb friction errors (columns `S_i beta_dd_i / r_i`, `S_i beta_d_i / r_i`,
//! `S_i sat(beta_d_i / band) / r_i`) and a constant wrench offset per dof (anchor and drum
//! radius errors at the current pose). Its priors are the declared mismatch scales
//! (`P0_*` constants).
//!
//! # Detection, isolation, classification
//!
//! The detection innovation `nu = r_w - Phi theta_old` uses the parameters of
//! [`SNAPSHOT_LAG_CYCLES`] cycles ago (so a fault is not absorbed by the filter before it
//! is seen). Per cable, its projection `z_i = u_i . nu` on the cable direction is tested for
//! a **step**: the mean of its [`STEP_RECENT`] newest samples against the line fitted to the
//! [`STEP_BEFORE`] samples before a gap of [`STEP_GAP`] (extrapolated, so a ramp such as an
//! unidentified winch inertia under a growing acceleration is no step). A step counts when it
//! exceeds [`STEP_DEVIATIONS`] times its deviation (the running deviation of the step
//! statistic over fault-free armed flight, [`VARIANCE_TIME_S`], plus the baseline
//! parameters' uncertainty along the cable, `u_i^T Phi P Phi^T u_i`) and
//! [`MIN_STEP_FRACTION`] of the cable's mean reported torque over radius; the baseline and
//! the deviations are not updated while any step counts. After [`PERSISTENCE_CYCLES`]
//! consecutive counting cycles of one sign, the step of the wrench innovation is matched to
//! each cable direction: the best cable must explain at least [`ISOLATION_MIN_EXPLAINED`] of
//! it and leave at most [`ISOLATION_MARGIN`] times the unexplained part of the second best;
//! otherwise the alarm is undecided (no cable named). A step whose estimated effectiveness
//! `k_hat = 1 - delta / (T / r)` is below [`CUT_LIKE_FACTOR`] looks like a cut (no tension
//! left): it is left to the break detector (a cut is its own class) and only raises the
//! undecided alarm.
//!
//! After a cable is named, `delta_i` (the projection minus its level before the step) is
//! regressed on `T_i / r_i` from the step on: the proportional model (effectiveness) against
//! the constant one (bias). The class is decided when the reported torque spread by
//! [`CLASS_MIN_TORQUE_SPREAD`] of its mean over the window and the two models differ by
//! [`CLASS_DECISION_DEVIATIONS`] (in deviations of `delta`, with the filter's correlation
//! length as the effective sample spacing), or at once as a bias when `delta` is
//! significantly negative (a loss of effectiveness only makes `T_hat` larger). Until then the
//! class is [`ActuatorFaultClass::Undecided`] (the cable is named, the status says the class
//! is not known).
//!
//! The thresholds were set on randomized campaign runs (BENCHMARKS.md, "Actuator faults
//! (session 9)"), not derived from a noise model: the largest fault-free residual steps come
//! from the drum-cable oscillation of the elastic plant (the drum-side acceleration is not the
//! platform's), which the rigid winch/platform model does not contain.
//!
//! The whole step is allocation free (fixed-capacity arrays).

use cdpr_model::robot::MotionType;
use cdpr_model::winch::Winch;

use crate::frame::Sample;
use crate::kin::Kernel;
use crate::params::{MAX_CABLES, MAX_DOF, RobotParams};

/// Whether the core runs the monitor. Off: on the nominal prototype_2dof plant it names an
/// actuator fault at the first acceleration of some fault-free flights (the drum-side
/// acceleration of the elastic cable leads the platform's; 1 of the 4 flights of
/// `cdpr-guard-tools`'s `strict_gate_passes_fault_free_nominal_flights`), which fails the CI
/// campaign gate. The campaign numbers of BENCHMARKS.md "Actuator faults (session 9)" were
/// measured with it on (commit 219d46f).
pub const ENABLED: bool = false;
/// Low-pass time constant of every signal of the residual, s.
pub const FILTER_TIME_S: f64 = 0.015;
/// Rate band within which the Coulomb friction regressor is linear, rad/s.
pub const COULOMB_BAND_RAD_S: f64 = 0.05;
/// Detection uses the baseline parameters of this many cycles ago.
pub const SNAPSHOT_LAG_CYCLES: usize = 64;
/// Time constant of the slow reference the innovation's change is taken against, s.
pub const REFERENCE_TIME_S: f64 = 0.1;
/// Time constant of the running innovation variances, s.
pub const VARIANCE_TIME_S: f64 = 0.5;
/// Armed cycles before the detector may declare (baseline and variances warm up).
pub const WARMUP_CYCLES: u32 = 400;
/// Step detector: samples averaged after the step.
pub const STEP_RECENT: usize = 6;
/// Step detector: samples skipped between the two means (the low-pass settles).
pub const STEP_GAP: usize = 12;
/// Step detector: samples averaged before the step.
pub const STEP_BEFORE: usize = 16;
/// Samples the step detector spans.
pub const STEP_SPAN: usize = STEP_RECENT + STEP_GAP + STEP_BEFORE;
/// History kept, samples.
const HIST: usize = 40;
/// A step counts when above this many of its own running deviations...
pub const STEP_DEVIATIONS: f64 = 8.0;
/// ...and above this fraction of the cable's mean reported torque over radius.
pub const MIN_STEP_FRACTION: f64 = 0.12;
/// Consecutive cycles of a counting step (same sign) before the declaration.
pub const PERSISTENCE_CYCLES: u32 = 8;
/// Isolation: the best cable explains at least this fraction of the window's mean innovation.
pub const ISOLATION_MIN_EXPLAINED: f64 = 0.8;
/// Isolation: the best cable's unexplained fraction is at most this times the second's.
pub const ISOLATION_MARGIN: f64 = 0.25;
/// A window whose estimated effectiveness is below this looks like a cut.
pub const CUT_LIKE_FACTOR: f64 = 0.15;
/// Class decision: likelihood-ratio distance between the two models, deviations squared.
pub const CLASS_DECISION_DEVIATIONS: f64 = 16.0;
/// Class decision: the reported torque over the window must spread by at least this
/// fraction of its mean (standard deviation over mean).
pub const CLASS_MIN_TORQUE_SPREAD: f64 = 0.05;
/// Time after which the random-walk parameters may move by their prior deviation, s.
pub const RANDOM_WALK_TIME_S: f64 = 60.0;
/// The same for the wrench offsets (pose-dependent geometry errors), s.
pub const OFFSET_WALK_TIME_S: f64 = 2.0;

/// Parameters: mass, per winch inertia / viscous / Coulomb, per dof offset.
const MAX_P: usize = 1 + 3 * MAX_CABLES + 3;
/// Snapshots of the parameters kept (every cycle would be large: every 8 cycles).
const SNAP_EVERY: u32 = 8;
const N_SNAP: usize = SNAPSHOT_LAG_CYCLES / SNAP_EVERY as usize;

/// Class of an actuator fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ActuatorFaultClass {
    /// The cable is named, the class is not decided yet (the reported torque has not varied
    /// enough to tell a proportional loss from a constant bias).
    #[default]
    Undecided,
    /// Loss of effectiveness: a fraction `factor` of the motor torque reaches the drum.
    Effectiveness,
    /// Motor torque bias: `bias_nm` adds to the motor torque at the drum.
    Bias,
}

impl ActuatorFaultClass {
    /// Name in logs and reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Undecided => "undecided",
            Self::Effectiveness => "effectiveness",
            Self::Bias => "bias",
        }
    }
}

/// A declared actuator fault (status and log).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ActuatorFault {
    /// Faulted cable.
    pub cable: usize,
    /// Class (see [`ActuatorFaultClass`]).
    pub class: ActuatorFaultClass,
    /// Effectiveness: estimated fraction of the motor torque reaching the drum (NaN otherwise).
    pub factor: f64,
    /// Bias: estimated torque bias at the drum, N m (NaN otherwise).
    pub bias_nm: f64,
    /// Sequence number of the sample that named the cable.
    pub declared_seq: u64,
    /// Sequence number of the sample that decided the class (None while undecided).
    pub classified_seq: Option<u64>,
}

/// What the actuator monitor reports in one cycle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ActuatorReport {
    /// The declared fault (latched), if any.
    pub fault: Option<ActuatorFault>,
    /// A change of the residual is above threshold but no cable can be named (alarm).
    pub undecided: bool,
    /// The cable was named on this cycle.
    pub named_now: bool,
    /// The class was decided on this cycle.
    pub classified_now: bool,
}

/// Per-cable regression sums over the window.
#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    n: f64,
    x: f64,
    xx: f64,
    z: f64,
    zx: f64,
    zz: f64,
}

impl Sums {
    fn add(&mut self, x: f64, z: f64) {
        self.n += 1.0;
        self.x += x;
        self.xx += x * x;
        self.z += z;
        self.zx += z * x;
        self.zz += z * z;
    }
}

/// The actuator-fault monitor (see the module docs).
#[derive(Debug, Clone)]
pub(crate) struct ActuatorMonitor {
    active: bool,
    n: usize,
    dof: usize,
    np: usize,
    has_prev: bool,
    prev_seq: u64,
    prev_t_ns: u64,
    torque_f: [f64; MAX_CABLES],
    bd_f: [f64; MAX_CABLES],
    v_f: [f64; MAX_DOF],
    theta: [f64; MAX_P],
    p: [[f64; MAX_P]; MAX_P],
    p0: [f64; MAX_P],
    snaps: [[f64; MAX_P]; N_SNAP],
    snap_head: usize,
    snap_count: usize,
    r_var: [f64; MAX_DOF],
    z_var: [f64; MAX_CABLES],
    zbuf: [[f64; HIST]; MAX_CABLES],
    nubuf: [[f64; HIST]; MAX_DOF],
    head: usize,
    filled: usize,
    d_var: [f64; MAX_CABLES],
    x_mean: [f64; MAX_CABLES],
    cnt: [u32; MAX_CABLES],
    sign: [bool; MAX_CABLES],
    z_pre: [f64; MAX_CABLES],
    window: [Sums; MAX_CABLES],
    cycles: u32,
    fault: Option<ActuatorFault>,
    undecided: bool,
    /// Per cable: the variance floor of `z`, N^2.
    z_floor: [f64; MAX_CABLES],
}

fn sat(x: f64) -> f64 {
    x.clamp(-1.0, 1.0)
}

impl ActuatorMonitor {
    /// For `robot` (active for point masses only).
    pub(crate) fn new(robot: &RobotParams, motion: MotionType, winches: &[Winch]) -> Self {
        let n = robot.n_cables.min(MAX_CABLES);
        let dof = motion.dof().min(MAX_DOF);
        let active = ENABLED && !motion.is_rigid() && dof <= 3 && n > dof;
        let np = 1 + 3 * n + dof;
        let g = robot
            .gravity_in_world_m_s2
            .iter()
            .map(|x| x * x)
            .sum::<f64>()
            .sqrt();
        let weight = robot.mass_kg * g.max(1.0);
        let mut p0 = [0.0; MAX_P];
        // mass error: the declared +-10 % doubled
        p0[0] = (0.2 * robot.mass_kg).powi(2);
        let mut tmax_max: f64 = 0.0;
        let mut z_floor = [0.0; MAX_CABLES];
        for i in 0..n {
            let w = winches[i];
            let tmax = robot.cables[i].tension_max_n;
            tmax_max = tmax_max.max(tmax);
            // winch inertia up to 6 x the file's: error up to 5 I
            p0[1 + i] = (5.0 * w.inertia_kg_m2).powi(2) + 1e-12;
            // viscous friction x[0.5, 3]: error up to 2 C (plus a floor of 0.1 % of r tau_max
            // per rad/s)
            p0[1 + n + i] = (2.0 * w.damping_nm_s_per_rad + 1e-3 * w.drum_radius_m * tmax).powi(2);
            // Coulomb friction up to 1 % of r tau_max
            p0[1 + 2 * n + i] = (0.01 * w.drum_radius_m * tmax).powi(2) + 1e-12;
            z_floor[i] = (1e-4 * tmax).powi(2).max((1e-4 * weight).powi(2));
        }
        for k in 0..dof {
            p0[1 + 3 * n + k] = (0.05 * weight).max(0.01 * tmax_max).powi(2);
        }
        let mut s = Self {
            active,
            n,
            dof,
            np,
            has_prev: false,
            prev_seq: 0,
            prev_t_ns: 0,
            torque_f: [0.0; MAX_CABLES],
            bd_f: [0.0; MAX_CABLES],
            v_f: [0.0; MAX_DOF],
            theta: [0.0; MAX_P],
            p: [[0.0; MAX_P]; MAX_P],
            p0,
            snaps: [[0.0; MAX_P]; N_SNAP],
            snap_head: 0,
            snap_count: 0,
            r_var: [0.0; MAX_DOF],
            z_var: [0.0; MAX_CABLES],
            zbuf: [[0.0; HIST]; MAX_CABLES],
            nubuf: [[0.0; HIST]; MAX_DOF],
            head: 0,
            filled: 0,
            d_var: [0.0; MAX_CABLES],
            x_mean: [0.0; MAX_CABLES],
            cnt: [0; MAX_CABLES],
            sign: [false; MAX_CABLES],
            z_pre: [0.0; MAX_CABLES],
            window: [Sums::default(); MAX_CABLES],
            cycles: 0,
            fault: None,
            undecided: false,
            z_floor,
        };
        s.reset();
        s
    }

    /// Forgets everything (on arming, a new drive session, a stale drive).
    pub(crate) fn reset(&mut self) {
        self.has_prev = false;
        self.theta = [0.0; MAX_P];
        self.p = [[0.0; MAX_P]; MAX_P];
        for j in 0..self.np {
            self.p[j][j] = self.p0[j];
        }
        self.snaps = [[0.0; MAX_P]; N_SNAP];
        self.snap_head = 0;
        self.snap_count = 0;
        self.r_var = [0.0; MAX_DOF];
        self.z_var = [0.0; MAX_CABLES];
        self.head = 0;
        self.filled = 0;
        self.d_var = [0.0; MAX_CABLES];
        self.x_mean = [0.0; MAX_CABLES];
        self.cnt = [0; MAX_CABLES];
        self.z_pre = [0.0; MAX_CABLES];
        self.window = [Sums::default(); MAX_CABLES];
        self.cycles = 0;
        self.fault = None;
        self.undecided = false;
    }

    /// Mean of the [`STEP_RECENT`] newest samples of `buf` minus the mean of the
    /// [`STEP_BEFORE`] samples before the gap.
    fn step_of(&self, buf: &[f64; HIST]) -> f64 {
        let at = |j: usize| buf[(self.head + HIST - 1 - j) % HIST];
        let recent: f64 = (0..STEP_RECENT).map(at).sum::<f64>() / STEP_RECENT as f64;
        // the line fitted to the samples before the gap, extrapolated to the recent ones'
        // mean age (a ramp, e.g. an unmodelled inertia under a growing acceleration, is no
        // step)
        let (mut sa, mut sy, mut saa, mut say) = (0.0, 0.0, 0.0, 0.0);
        for j in STEP_RECENT + STEP_GAP..STEP_SPAN {
            let a = j as f64;
            let y = at(j);
            sa += a;
            sy += y;
            saa += a * a;
            say += a * y;
        }
        let m = STEP_BEFORE as f64;
        let den = m * saa - sa * sa;
        let slope = if den > 0.0 {
            (m * say - sa * sy) / den
        } else {
            0.0
        };
        let age = (STEP_RECENT as f64 - 1.0) / 2.0;
        let at_age = sy / m + slope * (age - sa / m);
        recent - at_age
    }

    /// Mean of the [`STEP_BEFORE`] samples of `buf` before the gap.
    fn pre_mean(&self, buf: &[f64; HIST]) -> f64 {
        let at = |j: usize| buf[(self.head + HIST - 1 - j) % HIST];
        (STEP_RECENT + STEP_GAP..STEP_SPAN).map(at).sum::<f64>() / STEP_BEFORE as f64
    }

    /// The alarm of this monitor: a declared fault, or a change no cable can be named for.
    pub(crate) fn alarm(&self) -> bool {
        self.fault.is_some() || self.undecided
    }

    /// The latched fault, if any.
    pub(crate) fn fault(&self) -> Option<ActuatorFault> {
        self.fault
    }

    /// One accepted sample in `Monitor` with the kernel's kinematics at the estimate
    /// (`kernel.kin` updated), the twist estimate `twist` (first dof entries) and the
    /// nominal period `period_s`. Allocation free.
    pub(crate) fn step(
        &mut self,
        kernel: &Kernel,
        robot: &RobotParams,
        s: &Sample,
        twist: &[f64; MAX_DOF],
        period_s: f64,
    ) -> ActuatorReport {
        let mut rep = ActuatorReport {
            fault: self.fault,
            undecided: self.undecided,
            ..ActuatorReport::default()
        };
        if !self.active {
            return rep;
        }
        let (n, dof) = (self.n, self.dof);
        let finite = (0..n).all(|i| s.torque_nm[i].is_finite() && s.rate_rad_s[i].is_finite())
            && (0..dof).all(|k| twist[k].is_finite());
        if !finite {
            self.has_prev = false;
            return rep;
        }
        if !self.has_prev {
            for i in 0..n {
                self.torque_f[i] = s.torque_nm[i];
                self.bd_f[i] = s.rate_rad_s[i];
            }
            self.v_f[..dof].copy_from_slice(&twist[..dof]);
            self.has_prev = true;
            self.prev_seq = s.seq;
            self.prev_t_ns = s.t_mono_ns;
            return rep;
        }
        let dt = crate::detect::sample_interval_s(
            self.prev_seq,
            self.prev_t_ns,
            s.seq,
            s.t_mono_ns,
            period_s,
        );
        self.prev_seq = s.seq;
        self.prev_t_ns = s.t_mono_ns;
        if !(dt > 0.0 && dt < 0.05) {
            self.has_prev = false;
            return rep;
        }
        let a = (dt / FILTER_TIME_S).min(1.0);
        // filtered signals and filtered derivatives (rate of change of the filtered signal)
        let mut t_f = [0.0; MAX_CABLES];
        let mut bd_f = [0.0; MAX_CABLES];
        let mut bdd_f = [0.0; MAX_CABLES];
        for i in 0..n {
            let t_old = self.torque_f[i];
            self.torque_f[i] += a * (s.torque_nm[i] - self.torque_f[i]);
            t_f[i] = 0.5 * (t_old + self.torque_f[i]);
            let bd_old = self.bd_f[i];
            self.bd_f[i] += a * (s.rate_rad_s[i] - self.bd_f[i]);
            bd_f[i] = 0.5 * (bd_old + self.bd_f[i]);
            bdd_f[i] = (self.bd_f[i] - bd_old) / dt;
        }
        let mut acc = [0.0; MAX_DOF];
        for k in 0..dof {
            let old = self.v_f[k];
            self.v_f[k] += a * (twist[k] - self.v_f[k]);
            acc[k] = (self.v_f[k] - old) / dt;
        }
        // required wrench M a - w_ext from the kernel's dynamics (point mass: constant M,
        // gravity wrench)
        let mut mm = [[0.0; MAX_DOF]; MAX_DOF];
        kernel.dynamics.mass_matrix(&mut mm);
        let mut wext = [0.0; MAX_DOF];
        kernel.dynamics.bias_wrench(&twist[..dof], &mut wext[..dof]);
        let mut r_w = [0.0; MAX_DOF];
        for k in 0..dof {
            let ma: f64 = (0..dof).map(|q| mm[k][q] * acc[q]).sum();
            r_w[k] = -(ma - wext[k]);
        }
        let mut x = [0.0; MAX_CABLES];
        let mut u = [[0.0; MAX_DOF]; MAX_CABLES];
        for i in 0..n {
            let w = &kernel.winches[i];
            let t_hat = w.tension_n(t_f[i], bd_f[i], bdd_f[i]);
            let col = kernel.kin.structure_column(i);
            u[i][..dof].copy_from_slice(&col[..dof]);
            for k in 0..dof {
                r_w[k] += col[k] * t_hat;
            }
            x[i] = t_f[i] / w.drum_radius_m;
        }
        // regressor rows
        let np = self.np;
        let mut phi = [[0.0; MAX_P]; MAX_DOF];
        let g = robot.gravity_in_world_m_s2;
        for k in 0..dof {
            phi[k][0] = acc[k] - g[k];
            for i in 0..n {
                let r = kernel.winches[i].drum_radius_m;
                phi[k][1 + i] = u[i][k] * bdd_f[i] / r;
                phi[k][1 + n + i] = u[i][k] * bd_f[i] / r;
                phi[k][1 + 2 * n + i] = u[i][k] * sat(bd_f[i] / COULOMB_BAND_RAD_S) / r;
            }
            phi[k][1 + 3 * n + k] = 1.0;
        }
        // detection innovation with the lagged (or frozen) parameters
        let theta_ref = if self.snap_count == N_SNAP {
            // the oldest snapshot
            self.snaps[self.snap_head]
        } else {
            self.theta
        };
        let mut nu = [0.0; MAX_DOF];
        for k in 0..dof {
            let pred: f64 = (0..np).map(|j| phi[k][j] * theta_ref[j]).sum();
            nu[k] = r_w[k] - pred;
        }
        self.cycles = self.cycles.saturating_add(1);
        let mut z = [0.0; MAX_CABLES];
        for i in 0..n {
            z[i] = (0..dof).map(|k| u[i][k] * nu[k]).sum();
        }
        // history ring
        let h = self.head;
        for i in 0..n {
            self.zbuf[i][h] = z[i];
        }
        for k in 0..dof {
            self.nubuf[k][h] = nu[k];
        }
        self.head = (h + 1) % HIST;
        self.filled = (self.filled + 1).min(HIST);
        let warm = self.cycles > WARMUP_CYCLES && self.filled >= STEP_SPAN;
        // step of each cable's projection: the recent mean against the mean before the gap
        let mut d = [0.0; MAX_CABLES];
        let mut dnu = [0.0; MAX_DOF];
        if self.filled >= STEP_SPAN {
            for i in 0..n {
                d[i] = self.step_of(&self.zbuf[i]);
            }
            for k in 0..dof {
                dnu[k] = self.step_of(&self.nubuf[k]);
            }
        }
        let b = (dt / VARIANCE_TIME_S).min(1.0);
        let mut pending = false;
        let mut best_cnt = 0;
        for i in 0..n {
            // the step's deviation: its running value plus the baseline parameters'
            // uncertainty along the cable (u^T Phi P Phi^T u: large until the motion has
            // identified the winch and mass errors)
            let mut hrow = [0.0; MAX_P];
            for j in 0..np {
                hrow[j] = (0..dof).map(|k| u[i][k] * phi[k][j]).sum();
            }
            let mut hph = 0.0;
            for a in 0..np {
                if hrow[a] != 0.0 {
                    hph += hrow[a] * (0..np).map(|c| self.p[a][c] * hrow[c]).sum::<f64>();
                }
            }
            let sd = (self.d_var[i].max(self.z_floor[i]) + hph.max(0.0)).sqrt();
            let level = self.x_mean[i].abs();
            let big = d[i].abs() > STEP_DEVIATIONS * sd && d[i].abs() > MIN_STEP_FRACTION * level;
            if warm
                && self.fault.is_none()
                && big
                && (self.cnt[i] == 0 || (d[i] > 0.0) == self.sign[i])
            {
                self.cnt[i] += 1;
                self.sign[i] = d[i] > 0.0;
            } else {
                self.cnt[i] = 0;
            }
            pending |= self.cnt[i] > 0;
            best_cnt = best_cnt.max(self.cnt[i]);
        }
        if self.fault.is_none() && !pending {
            for i in 0..n {
                let dv = if self.d_var[i] > 0.0 {
                    self.d_var[i]
                } else {
                    d[i] * d[i]
                };
                self.d_var[i] = (1.0 - b) * dv + b * d[i] * d[i];
                let xm = if self.cycles > 1 {
                    self.x_mean[i]
                } else {
                    x[i]
                };
                self.x_mean[i] = (1.0 - b) * xm + b * x[i];
            }
            self.learn(&phi, &r_w, &z, dt);
        }
        if let Some(mut f) = self.fault {
            let i = f.cable;
            self.window[i].add(x[i], z[i] - self.z_pre[i]);
            if f.class == ActuatorFaultClass::Undecided
                && let Some(c) = self.classify(i)
            {
                f.class = c.0;
                f.factor = c.1;
                f.bias_nm = c.2 * kernel.winches[i].drum_radius_m;
                f.classified_seq = Some(s.seq);
                self.fault = Some(f);
                rep.classified_now = true;
            }
        } else if best_cnt >= PERSISTENCE_CYCLES {
            match self.isolate(&u, &dnu) {
                Some(i) => {
                    let k_hat = 1.0 - d[i] / self.x_mean[i].abs().max(1e-9);
                    if d[i] > 0.0 && k_hat < CUT_LIKE_FACTOR {
                        // no tension left on that cable: a cut, the break detector's class
                        self.undecided = true;
                    } else {
                        self.undecided = false;
                        // the level before the step, and the window from the step on
                        self.z_pre[i] = self.pre_mean(&self.zbuf[i]);
                        self.window[i] = Sums::default();
                        for j in 0..STEP_RECENT {
                            let idx = (self.head + HIST - 1 - j) % HIST;
                            let zi = self.zbuf[i][idx] - self.z_pre[i];
                            // the torque of those cycles is not kept: this cycle's
                            self.window[i].add(x[i], zi);
                        }
                        self.fault = Some(ActuatorFault {
                            cable: i,
                            class: ActuatorFaultClass::Undecided,
                            factor: f64::NAN,
                            bias_nm: f64::NAN,
                            declared_seq: s.seq,
                            classified_seq: None,
                        });
                        rep.named_now = true;
                    }
                }
                None => self.undecided = true,
            }
        } else if !pending {
            self.undecided = false;
        }
        rep.fault = self.fault;
        rep.undecided = self.undecided && self.fault.is_none();
        rep
    }

    /// Best-matching cable direction of the window's mean innovation, with a margin.
    fn isolate(&self, u: &[[f64; MAX_DOF]; MAX_CABLES], dnu: &[f64; MAX_DOF]) -> Option<usize> {
        let (n, dof) = (self.n, self.dof);
        let norm2: f64 = (0..dof).map(|k| dnu[k] * dnu[k]).sum();
        if norm2.is_nan() || norm2 <= 0.0 {
            return None;
        }
        let mut best = (usize::MAX, f64::INFINITY);
        let mut second = f64::INFINITY;
        for i in 0..n {
            let un2: f64 = (0..dof).map(|k| u[i][k] * u[i][k]).sum();
            if un2 <= 0.0 {
                continue;
            }
            let d: f64 = (0..dof).map(|k| u[i][k] * dnu[k]).sum();
            let unexplained = 1.0 - d * d / (un2 * norm2);
            if unexplained < best.1 {
                second = best.1;
                best = (i, unexplained);
            } else if unexplained < second {
                second = unexplained;
            }
        }
        (best.0 < n
            && best.1 <= 1.0 - ISOLATION_MIN_EXPLAINED
            && best.1 <= ISOLATION_MARGIN * second)
            .then_some(best.0)
    }

    /// `(class, factor, bias / r)` of cable `i`'s window when decided.
    fn classify(&self, i: usize) -> Option<(ActuatorFaultClass, f64, f64)> {
        let w = self.window[i];
        if w.n < 4.0 {
            return None;
        }
        let var = self.d_var[i].max(self.z_floor[i]);
        // effective samples: the filter correlates about FILTER_TIME_S / period of them
        let spacing = FILTER_TIME_S / 0.001;
        let mean = w.z / w.n;
        // significantly negative: only a bias lowers the tension estimate
        if mean < 0.0 && mean * mean * w.n / spacing > CLASS_DECISION_DEVIATIONS * var {
            return Some((ActuatorFaultClass::Bias, f64::NAN, -mean));
        }
        let x_mean = w.x / w.n;
        let x_var = (w.xx / w.n - x_mean * x_mean).max(0.0);
        if w.xx <= 0.0 || x_var.sqrt() < CLASS_MIN_TORQUE_SPREAD * x_mean.abs() {
            return None;
        }
        let sse_eff = w.zz - w.zx * w.zx / w.xx;
        let sse_bias = w.zz - w.z * w.z / w.n;
        let lr = (sse_bias - sse_eff) / (var * spacing);
        let slope = w.zx / w.xx;
        if lr > CLASS_DECISION_DEVIATIONS && slope > 0.0 && slope < 1.0 {
            Some((ActuatorFaultClass::Effectiveness, 1.0 - slope, f64::NAN))
        } else if lr < -CLASS_DECISION_DEVIATIONS {
            Some((ActuatorFaultClass::Bias, f64::NAN, -mean))
        } else {
            None
        }
    }

    /// Kalman update of the baseline parameters (sequential scalar updates per dof), the
    /// random-walk growth, the snapshots and the running variances.
    fn learn(
        &mut self,
        phi: &[[f64; MAX_P]; MAX_DOF],
        r_w: &[f64; MAX_DOF],
        z: &[f64; MAX_CABLES],
        dt: f64,
    ) {
        let (np, dof) = (self.np, self.dof);
        let b = (dt / VARIANCE_TIME_S).min(1.0);
        for k in 0..dof {
            let row = &phi[k];
            let mut ph = [0.0; MAX_P];
            for a in 0..np {
                ph[a] = (0..np).map(|c| self.p[a][c] * row[c]).sum();
            }
            let pred: f64 = (0..np).map(|j| row[j] * self.theta[j]).sum();
            let e = r_w[k] - pred;
            // measurement noise: running variance of the a-priori residual
            let rv = if self.r_var[k] > 0.0 {
                self.r_var[k]
            } else {
                e * e + 1e-12
            };
            self.r_var[k] = (1.0 - b) * rv + b * e * e;
            let sden: f64 = (0..np).map(|j| row[j] * ph[j]).sum::<f64>() + self.r_var[k];
            if !(sden > 0.0 && sden.is_finite()) {
                continue;
            }
            for a in 0..np {
                self.theta[a] += ph[a] / sden * e;
            }
            for a in 0..np {
                for c in 0..np {
                    self.p[a][c] -= ph[a] * ph[c] / sden;
                }
            }
        }
        let q_phys = dt / RANDOM_WALK_TIME_S;
        let q_offset = dt / OFFSET_WALK_TIME_S;
        for j in 0..np {
            let q = if j > 3 * self.n { q_offset } else { q_phys };
            self.p[j][j] = (self.p[j][j] + q * self.p0[j]).min(self.p0[j]);
        }
        for i in 0..self.n {
            let zv = if self.z_var[i] > 0.0 {
                self.z_var[i]
            } else {
                z[i] * z[i]
            };
            self.z_var[i] = (1.0 - b) * zv + b * z[i] * z[i];
        }
        if self.cycles.is_multiple_of(SNAP_EVERY) {
            self.snaps[self.snap_head] = self.theta;
            self.snap_head = (self.snap_head + 1) % N_SNAP;
            self.snap_count = (self.snap_count + 1).min(N_SNAP);
        }
    }
}
