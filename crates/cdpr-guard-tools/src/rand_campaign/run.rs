//! One randomized run: the draws (plant mismatch, flight, fault) from the run's seed, then
//! the same drive on the same draws flown by each method ([`Method`]: the guard core in
//! lockstep; the drive alone; the oracle, a guard core told the fault at onset), with the
//! endpoints measured on the plant's ground truth.

use cdpr_drive_sim::{
    DriveSim, EncoderModel, Fault, FaultKind, Mismatch, MismatchRanges, Scenario, Waypoint,
    plant::pose_of,
};
use cdpr_guard::wire::{decode_sample, encode_command};
use cdpr_model::kinematics::Kinematics;
use cdpr_model::tension::{DistributionStatus, static_equilibrium};
use cdpr_model::{MAX_CABLES, Robot};
use cdpr_wire::{EncoderSample, TensionCommand};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use supervisor::{CycleInput, CycleOutput, OperatorRequest, RecoveryPlanners, Supervisor};

use super::FaultClass;

/// The core is armed on this drive cycle (as in the lockstep campaigns).
pub const ARM_CYCLE: u64 = 10;
/// A healthy cable slack or above its limit for longer than this loses the platform, s.
pub const TENSION_VIOLATION_S: f64 = 0.020;
/// A cable below this tension is physically slack, N (the model's unilateral cable: exactly 0
/// when slack).
pub const SLACK_N: f64 = 1e-3;
/// Lower-tension endpoint ("slack"): a healthy cable of a robot whose `tension_min > 0` below
/// `max(tension_min - tol, SLACK_N)` for longer than [`TENSION_VIOLATION_S`] loses the
/// platform, with `tol = max(10 % tension_min, 1 % tension_max)` (the tension-equivalent
/// accuracy of a drive under the default mismatch: Coulomb winch friction up to 1 % and torque
/// noise up to 0.5 % of `r tau_max`), so a physically slack cable (< [`SLACK_N`]) always
/// counts there. On a robot whose `tension_min` is 0 (e.g. `stadium_camera`) a cable at 0 N is
/// within its bounds and never counts (it is reported as `slack_1mn`).
pub const LOWER_TOLERANCE_FRACTION: f64 = 0.1;
/// See [`LOWER_TOLERANCE_FRACTION`]: the tolerance's fraction of `tension_max`.
pub const LOWER_TOLERANCE_TMAX_FRACTION: f64 = 0.01;
/// Flight check: sampling step of the inverse-dynamics tensions along each segment, s.
pub const FLIGHT_CHECK_DT_S: f64 = 0.005;
/// Flight check: the lower tension margin the nominal inverse dynamics must keep along a
/// flight is the larger of this fraction of the platform weight `m |g|` and
/// [`FLIGHT_MARGIN_TMAX_FRACTION`] of the cable's `tension_max`. On the segment that leaves
/// home it is capped per cable at that cable's static margin at home (the robot file's start
/// state: `prototype_2dof_200n` starts with cable 0 on its lower bound).
pub const FLIGHT_MARGIN_WEIGHT_FRACTION: f64 = 0.05;
/// Flight check: lower margin as a fraction of `tension_max`: the default mismatch's Coulomb
/// winch friction reaches 1 % of `r tau_max`, i.e. 1 % of `tau_max` of cable tension, which
/// alone can slacken a cable flown closer to its lower bound.
pub const FLIGHT_MARGIN_TMAX_FRACTION: f64 = 0.01;
/// Flight check: redraws of one segment before the flight ends early.
pub const MAX_SEGMENT_REDRAWS: u32 = 40;
/// Fraction of the collision box kept clear around the random waypoints (each side).
pub const BOX_INSET: f64 = 0.15;
/// Time at the end of a run kept free of motion (the platform must come to rest), s.
pub const SETTLE_S: f64 = 4.0;

/// Who supervises the drive in a flight.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The guard core in lockstep over the wire frames.
    Guard,
    /// The drive alone (no command ever).
    NoGuard,
    /// The guard core told the fault at onset: `Supervisor::declare_external_fault(cable,
    /// onset_seq)` before the step of the fault's first sample, so the core takes the break
    /// branch for the faulted cable on that sample (its detector keeps running). Every
    /// fault class is declared as a broken cable (the core's one class).
    Oracle,
}

impl Method {
    /// Name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Guard => "guard",
            Self::NoGuard => "no_guard",
            Self::Oracle => "oracle",
        }
    }
}

/// What one run draws from its seed.
#[derive(Debug, Clone, Serialize)]
pub struct Draw {
    /// Run index.
    pub index: u32,
    /// Seed of the run (drive noise, mismatch, flight, fault).
    pub seed: u64,
    /// Fault class.
    pub class: FaultClass,
    /// Fault cable (None for fault-free runs).
    pub cable: Option<usize>,
    /// Fault time, s.
    pub at_s: Option<f64>,
    /// Effectiveness: fraction of the motor torque reaching the drum; bias: bias, N m.
    pub magnitude: Option<f64>,
    /// Waypoints `(t_s, position_m)`.
    pub waypoints: Vec<(f64, [f64; 3])>,
    /// Peak reference speed of the flight, m/s.
    pub peak_speed_m_s: f64,
    /// Flight segments rejected by the inverse-dynamics check and redrawn.
    pub flight_rejections: u32,
    /// The inverse-dynamics tensions of the nominal robot along the flight drawn.
    pub flight_check: FlightCheck,
    /// Mismatch draws rejected because the mismatched plant had no static equilibrium at home.
    pub mismatch_redraws: u32,
    /// The plant mismatch.
    pub mismatch: Mismatch,
}

/// The tensions the nominal robot's inverse dynamics needs along a flight (the reference's
/// pose, twist and acceleration every [`FLIGHT_CHECK_DT_S`], the wrench `M xi_dot + c - w_ext`
/// distributed by `cdpr_model::tension::distribute_tensions`, the drive controller's
/// feed-forward without its feedback).
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct FlightCheck {
    /// Samples checked.
    pub samples: u32,
    /// Samples at which the distribution found no tensions within the bounds.
    pub infeasible_samples: u32,
    /// Smallest `tau_i - tau_min_i` over the samples and cables, N.
    pub min_lower_margin_n: f64,
    /// Its cable.
    pub lower_cable: usize,
    /// Its time, s.
    pub lower_t_s: f64,
    /// Its reference position, m.
    pub lower_position_m: [f64; 3],
    /// Smallest `tau_max_i - tau_i` over the samples and cables, N.
    pub min_upper_margin_n: f64,
    /// The flight keeps the check's margins (every sample feasible, every cable at or above
    /// its lower threshold and at most 90 % of its range).
    pub passes: bool,
}

/// Inverse-dynamics tension check of flights on the nominal robot (see [`FlightCheck`]).
struct FlightChecker<'a> {
    robot: &'a Robot,
    dynamics: cdpr_model::dynamics::Dynamics,
    /// Per cable: lowest tension allowed along a flight, N.
    lo_n: [f64; MAX_CABLES],
    /// Per cable: lowest tension allowed on the segment leaving home, N.
    lo_home_n: [f64; MAX_CABLES],
    /// Per cable: highest tension allowed along a flight, N.
    hi_n: [f64; MAX_CABLES],
}

impl<'a> FlightChecker<'a> {
    fn new(robot: &'a Robot) -> Self {
        let mut ik = Kinematics::new(robot);
        let h = home(robot);
        let pose = pose_of(robot.motion(), &h, &[0.0; 3]);
        let home_t = static_equilibrium(robot, &mut ik, &pose[..robot.dof()])
            .map(|e| e.tension_n)
            .unwrap_or([0.0; MAX_CABLES]);
        let weight_n = robot.mass_kg() * robot.gravity_in_world_m_s2().norm();
        let mut lo_n = [0.0; MAX_CABLES];
        let mut lo_home_n = [0.0; MAX_CABLES];
        let mut hi_n = [0.0; MAX_CABLES];
        for (i, c) in robot.cables().iter().enumerate().take(MAX_CABLES) {
            let delta = (FLIGHT_MARGIN_WEIGHT_FRACTION * weight_n)
                .max(FLIGHT_MARGIN_TMAX_FRACTION * c.tension_max_n);
            let home_margin = (home_t[i] - c.tension_min_n).max(0.0);
            lo_n[i] = c.tension_min_n + delta;
            lo_home_n[i] = c.tension_min_n + delta.min(home_margin);
            hi_n[i] = c.tension_max_n - 0.1 * (c.tension_max_n - c.tension_min_n);
        }
        Self {
            robot,
            dynamics: cdpr_model::dynamics::Dynamics::new(robot),
            lo_n,
            lo_home_n,
            hi_n,
        }
    }

    /// Checks the reference of `wps` from `t0_s` to `t1_s` (inclusive) into `fc`; samples
    /// before `home_until_s` use the thresholds of the segment leaving home.
    fn check(
        &mut self,
        wps: &[Waypoint],
        t0_s: f64,
        t1_s: f64,
        home_until_s: f64,
        fc: &mut FlightCheck,
    ) {
        let robot = self.robot;
        let (n, m) = (robot.dof(), robot.n_cables());
        let steps = ((t1_s - t0_s) / FLIGHT_CHECK_DT_S).ceil().max(1.0) as u32;
        let zeros = [0.0; MAX_CABLES];
        let all = cdpr_model::dynamics::all_cables(m);
        for k in 0..=steps {
            let t = t0_s + (t1_s - t0_s) * f64::from(k) / f64::from(steps);
            let r = cdpr_drive_sim::trajectory::reference(wps, t);
            let motion = robot.motion();
            let (x, xi, xd) = (r.pose(motion), r.twist(motion), r.twist_rate(motion));
            fc.samples += 1;
            let mut tau_mn = [0.0; MAX_CABLES];
            let mut w = [0.0; cdpr_model::MAX_DOF];
            let mut tau = [0.0; MAX_CABLES];
            let ok = self.dynamics.update(&x[..n], &xi[..n]).is_ok()
                && self
                    .dynamics
                    .tensions_for_motion(
                        &x[..n],
                        &xi[..n],
                        &xd[..n],
                        all,
                        &zeros[..m],
                        &mut tau_mn[..m],
                    )
                    .is_ok()
                && self
                    .dynamics
                    .kinematics()
                    .wrench_from_tensions(&tau_mn[..m], &mut w[..n])
                    .is_ok();
            let status = if ok {
                cdpr_model::tension::distribute_tensions(
                    robot,
                    self.dynamics.kinematics(),
                    &w[..n],
                    &mut tau[..m],
                )
                .ok()
            } else {
                None
            };
            if status != Some(DistributionStatus::Feasible) {
                fc.infeasible_samples += 1;
                fc.passes = false;
                continue;
            }
            let lo_n = if t < home_until_s {
                &self.lo_home_n
            } else {
                &self.lo_n
            };
            for (i, c) in robot.cables().iter().enumerate().take(m) {
                let lo = tau[i] - c.tension_min_n;
                if lo < fc.min_lower_margin_n {
                    fc.min_lower_margin_n = lo;
                    fc.lower_cable = i;
                    fc.lower_t_s = t;
                    fc.lower_position_m = r.p;
                }
                fc.min_upper_margin_n = fc.min_upper_margin_n.min(c.tension_max_n - tau[i]);
                if tau[i] < lo_n[i] - 1e-9 * c.tension_max_n || tau[i] > self.hi_n[i] {
                    fc.passes = false;
                }
            }
        }
    }

    fn fresh() -> FlightCheck {
        FlightCheck {
            min_lower_margin_n: f64::INFINITY,
            min_upper_margin_n: f64::INFINITY,
            passes: true,
            ..FlightCheck::default()
        }
    }

    /// Whether the rest-to-rest segment `a -> b` from `t0_s` lasting `seg_s` keeps the margins
    /// (`first`: the segment leaving home; its end, at rest, needs the full margin).
    fn segment_ok(
        &mut self,
        a: &[f64; 3],
        b: &[f64; 3],
        t0_s: f64,
        seg_s: f64,
        first: bool,
    ) -> bool {
        let wps = [
            Waypoint {
                t_s: t0_s,
                position_in_world_m: *a,
            },
            Waypoint {
                t_s: t0_s + seg_s,
                position_in_world_m: *b,
            },
        ];
        let mut fc = Self::fresh();
        let home_until = if first { t0_s + seg_s } else { t0_s };
        self.check(&wps, t0_s, t0_s + seg_s, home_until, &mut fc);
        fc.passes
    }

    /// The whole flight.
    fn flight(&mut self, wps: &[Waypoint]) -> FlightCheck {
        let mut fc = Self::fresh();
        if let (Some(a), Some(b)) = (wps.first(), wps.last()) {
            let home_until = wps.get(1).map_or(b.t_s, |w| w.t_s);
            self.check(wps, a.t_s, b.t_s, home_until, &mut fc);
        }
        fc
    }
}

/// Settings shared by every run of a campaign.
#[derive(Debug, Clone)]
pub struct RunSettings {
    /// Nominal robot (the guard's and the drive controller's file).
    pub robot: Robot,
    /// Its TOML text (the plant robot is rewritten from it).
    pub robot_toml: String,
    /// Run length, s.
    pub duration_s: f64,
    /// Drive period, s.
    pub period_s: f64,
    /// Peak flight speed limit, m/s.
    pub v_max_m_s: f64,
    /// Encoder model (scaled by the mismatch's encoder noise).
    pub encoder: EncoderModel,
    /// Drive settings.
    pub drive: cdpr_drive_sim::DriveSettings,
    /// Mismatch ranges.
    pub ranges: MismatchRanges,
    /// Recovery planners of the guard (built once).
    pub planners: RecoveryPlanners,
    /// Safe points of the guard.
    pub safe_points: Vec<[f64; 3]>,
    /// Platform at rest: speed below this, m/s.
    pub rest_speed_m_s: f64,
    /// Redraw flight segments the nominal inverse dynamics cannot fly with margin
    /// ([`FlightCheck`]); `false` draws the flights of the campaign before the check (same
    /// random sequence).
    pub flight_check: bool,
}

/// Endpoints of one method on one run.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Outcome {
    /// The platform left the collision box.
    pub left_box: bool,
    /// A healthy cable below its lower bound (see [`LOWER_TOLERANCE_FRACTION`]; never on a
    /// cable whose `tension_min` is 0) for longer than 20 ms.
    pub slack: bool,
    /// The endpoint's earlier definition, reported, not counted in `lost`: a healthy cable
    /// below 1 mN for longer than 20 ms whatever its bounds.
    pub slack_1mn: bool,
    /// First time a healthy cable was below 1 mN for longer than 20 ms: `(cable, t_s, true
    /// position_m)`.
    pub first_slack_1mn: Option<(usize, f64, [f64; 3])>,
    /// A healthy cable above its upper limit for longer than 20 ms.
    pub over_limit: bool,
    /// Not at rest at the end.
    pub not_at_rest: bool,
    /// Any of the above.
    pub lost: bool,
    /// First declaration after arming: `(cable, seq, t_s)`.
    pub declared: Option<(usize, u64, f64)>,
    /// Declared before the fault (or on a fault-free run).
    pub false_alarm: bool,
    /// Declared at or after the onset naming the faulted cable.
    pub right_cable: bool,
    /// Declared at or after the onset naming another cable.
    pub wrong_cable: bool,
    /// Declaration delay, ms (cycles from the first sample measured after the fault to the
    /// declaring one, inclusive, times the period).
    pub delay_ms: Option<f64>,
    /// Armed time without a declaration before the fault (exposure to false alarms), s.
    pub armed_s: f64,
    /// Smallest tension margin of the healthy cables after arming, N
    /// (`min(tau - tau_min, tau_max - tau)`; negative = outside the limits).
    pub min_margin_n: f64,
    /// Time from the fault (fault-free: from the end of the flight) until the platform stays
    /// at rest, s (None when not at rest at the end).
    pub time_to_rest_s: Option<f64>,
    /// Supervisor mode at the end (guard only).
    pub end_mode: Option<&'static str>,
    /// The guard raised its alarm flag at some point.
    pub alarm: bool,
    /// Sequence number of the first sample after the fault.
    pub onset_seq: Option<u64>,
    /// Who made the first declaration: `"break"` (the break detector) or `"actuator"` (the
    /// actuator-fault monitor, `supervisor::actuator`).
    pub declared_by: Option<&'static str>,
    /// First actuator fault named by the guard: `(cable, seq)`.
    pub actuator_named: Option<(usize, u64)>,
    /// Its class once decided: `(class, seq, estimated factor, estimated bias N m)`.
    pub actuator_class: Option<(&'static str, u64, f64, f64)>,
    /// The first declaration after the onset names the faulted cable with the fault's class
    /// (cut: declared by the break detector; effectiveness / bias: named by the actuator
    /// monitor, which later decides that class).
    pub right_class: bool,
    /// Delay to the class (cut: the declaration; effectiveness / bias: the class decision),
    /// ms, counted as `delay_ms`.
    pub class_delay_ms: Option<f64>,
}

/// One run: its draws and every method's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct RunResult {
    /// The draws.
    pub draw: Draw,
    /// Guard in the loop.
    pub guard: Outcome,
    /// The drive alone.
    pub no_guard: Outcome,
    /// The guard told the fault at onset (fault-free runs: the guard's outcome, the oracle
    /// declares nothing and the flight is deterministic, so it is not flown again).
    pub oracle: Outcome,
    /// Wall time of the run (all methods flown), s.
    pub wall_s: f64,
}

impl RunResult {
    /// The outcome of `m`.
    pub fn outcome(&self, m: Method) -> &Outcome {
        match m {
            Method::Guard => &self.guard,
            Method::NoGuard => &self.no_guard,
            Method::Oracle => &self.oracle,
        }
    }
}

/// Seed of run `index` of a campaign seeded `seed` (SplitMix64 of both).
pub fn run_seed(seed: u64, index: u32) -> u64 {
    let mut z = seed ^ (u64::from(index).wrapping_add(1)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn point_dim(robot: &Robot) -> usize {
    robot.motion().point_dim()
}

/// Static tensions at `p` (identity orientation) when every one lies in
/// `[tau_min, tau_max - 10 % of the range]` and none is slack.
fn feasible_at(robot: &Robot, ik: &mut Kinematics, p: &[f64; 3]) -> Option<[f64; MAX_CABLES]> {
    let pose = pose_of(robot.motion(), p, &[0.0; 3]);
    let eq = static_equilibrium(robot, ik, &pose[..robot.dof()]).ok()?;
    if eq.status != DistributionStatus::Feasible {
        return None;
    }
    robot
        .cables()
        .iter()
        .enumerate()
        .all(|(i, c)| {
            // the distribution may put a cable exactly on its lower bound: allowed, but not
            // slack (the drive refuses to start a slack cable)
            let t = eq.tension_n[i];
            t >= c.tension_min_n - 1e-9 * c.tension_max_n
                && t > SLACK_N
                && t <= c.tension_max_n - 0.1 * (c.tension_max_n - c.tension_min_n)
        })
        .then_some(eq.tension_n)
}

fn home(robot: &Robot) -> [f64; 3] {
    let mut h = [0.0; 3];
    let d = point_dim(robot);
    h[..d].copy_from_slice(&robot.home_pose()[..d]);
    h
}

fn random_point<R: Rng + ?Sized>(robot: &Robot, ik: &mut Kinematics, rng: &mut R) -> [f64; 3] {
    let b = robot.collision_box();
    let d = point_dim(robot);
    for _ in 0..400 {
        let mut p = [0.0; 3];
        for (k, pk) in p.iter_mut().enumerate().take(d) {
            let (lo, hi) = (b.min_in_world[k], b.max_in_world[k]);
            let inset = BOX_INSET * (hi - lo);
            *pk = rng.random_range((lo + inset)..=(hi - inset));
        }
        if feasible_at(robot, ik, &p).is_some() {
            return p;
        }
    }
    home(robot)
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// A candidate segment of [`draw_flight`].
enum Candidate {
    /// A point too close to the previous one: the segment slot is skipped.
    Skip,
    /// No room left: the flight ends.
    End,
    /// The next waypoint, the segment's duration (s) and length (m).
    Segment([f64; 3], f64, f64),
}

/// Draws the next segment from `prev` at `t` (the flight ends at `end`).
fn candidate<R: Rng + ?Sized>(
    robot: &Robot,
    ik: &mut Kinematics,
    rng: &mut R,
    prev: &[f64; 3],
    t: f64,
    end: f64,
    v_max_m_s: f64,
) -> Candidate {
    let mut p = random_point(robot, ik, rng);
    let v = v_max_m_s * rng.random_range(0.3..=1.0);
    let mut l = dist(&p, prev);
    if l < 1e-6 {
        return Candidate::Skip;
    }
    let mut seg = (1.875 * l / v).max(0.2);
    if t + seg > end {
        // the last segment: shorten it toward the point so it fits (if long enough)
        let room = end - t;
        if room < 0.3 {
            return Candidate::End;
        }
        let s = (room * v / 1.875 / l).min(1.0);
        let mut q = *prev;
        for k in 0..3 {
            q[k] += s * (p[k] - prev[k]);
        }
        if feasible_at(robot, ik, &q).is_none() {
            return Candidate::End;
        }
        p = q;
        l = dist(&p, prev);
        seg = (1.875 * l / v).max(0.2);
    }
    Candidate::Segment(p, seg, l)
}

/// A random rest-to-rest flight from home through statically feasible points inside the inset
/// box, each segment at a peak speed drawn in [0.3, 1] x `v_max`, ending `SETTLE_S` before
/// the end of the run. With `check`, a segment whose nominal inverse-dynamics tensions leave
/// the margins of [`FlightChecker`] is redrawn (at most [`MAX_SEGMENT_REDRAWS`] times, then the
/// flight ends there). Returns the waypoints, the peak reference speed and the rejections.
fn draw_flight<R: Rng + ?Sized>(
    robot: &Robot,
    rng: &mut R,
    duration_s: f64,
    v_max_m_s: f64,
    mut check: Option<&mut FlightChecker<'_>>,
) -> (Vec<Waypoint>, f64, u32) {
    let mut ik = Kinematics::new(robot);
    let h = home(robot);
    let mut wps = vec![Waypoint {
        t_s: 0.5,
        position_in_world_m: h,
    }];
    let end = (duration_s - SETTLE_S).max(1.0);
    let mut t = 0.5;
    let mut prev = h;
    let mut peak: f64 = 0.0;
    let mut rejections = 0;
    for _ in 0..16 {
        let mut tries = 0;
        let next = loop {
            match candidate(robot, &mut ik, rng, &prev, t, end, v_max_m_s) {
                Candidate::Skip => break Some(None),
                Candidate::End => break None,
                Candidate::Segment(p, seg, l) => {
                    let ok = match check.as_mut() {
                        Some(c) => c.segment_ok(&prev, &p, t, seg, wps.len() == 1),
                        None => true,
                    };
                    if ok {
                        break Some(Some((p, seg, l)));
                    }
                    rejections += 1;
                    tries += 1;
                    if tries > MAX_SEGMENT_REDRAWS {
                        break None;
                    }
                }
            }
        };
        let Some(next) = next else { break };
        let Some((p, seg, l)) = next else { continue };
        t += seg;
        peak = peak.max(1.875 * l / seg);
        wps.push(Waypoint {
            t_s: t,
            position_in_world_m: p,
        });
        prev = p;
        t += rng.random_range(0.05..=0.4);
        if t >= end {
            break;
        }
    }
    (wps, peak, rejections)
}

/// Static torque of cable `i` at home on the nominal robot, N m (`r_i tau_i`).
fn static_torque_nm(robot: &Robot, i: usize) -> f64 {
    let mut ik = Kinematics::new(robot);
    let pose = pose_of(robot.motion(), &home(robot), &[0.0; 3]);
    let tau = static_equilibrium(robot, &mut ik, &pose[..robot.dof()])
        .map(|e| e.tension_n[i])
        .unwrap_or(robot.cables()[i].tension_min_n);
    robot.cables()[i].drum_radius_m * tau
}

/// Draws run `index`: mismatch (redrawn until the plant has a static equilibrium at home),
/// flight and fault of `class`.
///
/// # Errors
/// When the mismatch ranges are invalid or no plant in 50 draws starts at rest.
pub fn draw(
    set: &RunSettings,
    index: u32,
    seed: u64,
    class: FaultClass,
) -> Result<(Draw, Robot, Scenario), String> {
    let robot = &set.robot;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = robot.n_cables();
    let mut checker = FlightChecker::new(robot);
    let (wps, peak, flight_rejections) = draw_flight(
        robot,
        &mut rng,
        set.duration_s,
        set.v_max_m_s,
        set.flight_check.then_some(&mut checker),
    );
    let flight_check = checker.flight(&wps);
    let flight_end = wps.last().map_or(0.5, |w| w.t_s);
    let (cable, at_s, kind, magnitude) = match class {
        FaultClass::None => (None, None, None, None),
        _ => {
            let i = rng.random_range(0..n);
            let at = rng.random_range(0.5..=flight_end.max(0.6));
            let (k, m) = match class {
                FaultClass::Cut => (FaultKind::CutCable { cable: i }, None),
                FaultClass::Effectiveness => {
                    let f = rng.random_range(0.3..=0.8);
                    (
                        FaultKind::SlipCable {
                            cable: i,
                            factor: f,
                        },
                        Some(f),
                    )
                }
                _ => {
                    let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                    let b = sign * rng.random_range(0.1..=0.3) * static_torque_nm(robot, i);
                    (
                        FaultKind::TorqueBias {
                            cable: i,
                            bias_nm: b,
                        },
                        Some(b),
                    )
                }
            };
            (Some(i), Some(at), Some(k), m)
        }
    };
    let mut redraws = 0;
    let (mismatch, plant_robot) = loop {
        let m = Mismatch::draw(robot, &set.ranges, &mut rng).map_err(|e| e.to_string())?;
        let pr = m
            .plant_robot(&set.robot_toml, robot.name())
            .map_err(|e| e.to_string())?;
        let mut ik = Kinematics::new(&pr);
        if feasible_at(&pr, &mut ik, &home(robot)).is_some() {
            break (m, pr);
        }
        redraws += 1;
        if redraws >= 50 {
            return Err(format!(
                "run {index}: no mismatched plant in 50 draws starts at rest at home"
            ));
        }
    };
    let sc = Scenario {
        name: format!("{}_rand_{index}", robot.name()),
        description: String::from("randomized campaign run"),
        robot_path: std::path::PathBuf::from(robot.name()),
        duration_s: set.duration_s,
        period_s: set.period_s,
        seed,
        expected_recovery: None,
        waypoints: wps.clone(),
        waypoint_orientations_rad: Vec::new(),
        encoder: set.encoder,
        drive: set.drive,
        faults: kind
            .zip(at_s)
            .map(|(kind, at_s)| vec![Fault { at_s, kind }])
            .unwrap_or_default(),
    };
    let d = Draw {
        index,
        seed,
        class,
        cable,
        at_s,
        magnitude,
        waypoints: wps.iter().map(|w| (w.t_s, w.position_in_world_m)).collect(),
        peak_speed_m_s: peak,
        flight_rejections,
        flight_check,
        mismatch_redraws: redraws,
        mismatch,
    };
    Ok((d, plant_robot, sc))
}

/// Per-cycle endpoint bookkeeping on the plant's ground truth.
struct Monitor {
    n: usize,
    faulted: Option<usize>,
    tmin: [f64; MAX_CABLES],
    tmax: [f64; MAX_CABLES],
    /// Per cable: below this tension it violates its lower bound, N (`-inf`: never).
    tlow: [f64; MAX_CABLES],
    slack_cycles: [u32; MAX_CABLES],
    slack_1mn_cycles: [u32; MAX_CABLES],
    over_cycles: [u32; MAX_CABLES],
    limit_cycles: u32,
    rest_speed: f64,
    last_moving_s: f64,
    out: Outcome,
}

impl Monitor {
    fn new(robot: &Robot, faulted: Option<usize>, period_s: f64, rest_speed: f64) -> Self {
        let mut tmin = [0.0; MAX_CABLES];
        let mut tmax = [0.0; MAX_CABLES];
        let mut tlow = [f64::NEG_INFINITY; MAX_CABLES];
        for (i, c) in robot.cables().iter().enumerate().take(MAX_CABLES) {
            tmin[i] = c.tension_min_n;
            tmax[i] = c.tension_max_n;
            if c.tension_min_n > 0.0 {
                let tol = (LOWER_TOLERANCE_FRACTION * c.tension_min_n)
                    .max(LOWER_TOLERANCE_TMAX_FRACTION * c.tension_max_n);
                tlow[i] = (c.tension_min_n - tol).max(SLACK_N);
            }
        }
        Self {
            n: robot.n_cables().min(MAX_CABLES),
            faulted,
            tmin,
            tmax,
            tlow,
            slack_cycles: [0; MAX_CABLES],
            slack_1mn_cycles: [0; MAX_CABLES],
            over_cycles: [0; MAX_CABLES],
            limit_cycles: (TENSION_VIOLATION_S / period_s).round() as u32,
            rest_speed,
            last_moving_s: 0.0,
            out: Outcome {
                min_margin_n: f64::INFINITY,
                ..Outcome::default()
            },
        }
    }

    fn observe(&mut self, sim: &DriveSim, robot: &Robot, armed: bool) {
        let st = sim.plant().state();
        let d = robot.motion().point_dim();
        if !robot.collision_box().contains(&st.position_in_world_m[..d]) {
            self.out.left_box = true;
        }
        for i in 0..self.n {
            if st.cut[i] || Some(i) == self.faulted {
                continue;
            }
            let t = st.tension_n[i];
            self.slack_cycles[i] = if t < self.tlow[i] {
                self.slack_cycles[i] + 1
            } else {
                0
            };
            self.slack_1mn_cycles[i] = if t < SLACK_N {
                self.slack_1mn_cycles[i] + 1
            } else {
                0
            };
            if self.slack_1mn_cycles[i] > self.limit_cycles {
                self.out.slack_1mn = true;
                self.out
                    .first_slack_1mn
                    .get_or_insert((i, st.t_s, st.position_in_world_m));
            }
            self.over_cycles[i] = if t > self.tmax[i] {
                self.over_cycles[i] + 1
            } else {
                0
            };
            if self.slack_cycles[i] > self.limit_cycles {
                self.out.slack = true;
            }
            if self.over_cycles[i] > self.limit_cycles {
                self.out.over_limit = true;
            }
            if armed {
                let m = (t - self.tmin[i]).min(self.tmax[i] - t);
                self.out.min_margin_n = self.out.min_margin_n.min(m);
            }
        }
        let v = st.velocity_in_world_m_s;
        let w = st.angular_rate_rad_s;
        let speed = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let rate = w.iter().map(|x| x * x).sum::<f64>().sqrt();
        if speed >= self.rest_speed || rate >= 0.05 {
            self.last_moving_s = st.t_s;
        }
    }

    fn finish(mut self, end_s: f64, from_s: f64, period_s: f64) -> Outcome {
        self.out.not_at_rest = self.last_moving_s >= end_s - 1.5 * period_s;
        self.out.time_to_rest_s =
            (!self.out.not_at_rest).then(|| (self.last_moving_s + period_s - from_s).max(0.0));
        self.out.lost =
            self.out.left_box || self.out.slack || self.out.over_limit || self.out.not_at_rest;
        if !self.out.min_margin_n.is_finite() {
            self.out.min_margin_n = f64::NAN;
        }
        self.out
    }
}

/// Per guard cycle: the injected clock (ns), the core's input and output (a flight recorder).
pub type CycleSink<'a> = &'a mut dyn FnMut(u64, &CycleInput, &CycleOutput);

/// Flies one method ([`Method`]). `record` sees every core cycle (guard and oracle).
pub fn fly(
    set: &RunSettings,
    d: &Draw,
    plant_robot: &Robot,
    sc: &Scenario,
    method: Method,
    mut record: Option<CycleSink<'_>>,
) -> Result<Outcome, String> {
    let guard = method != Method::NoGuard;
    let robot = &set.robot;
    let mut sim = DriveSim::with_mismatch(robot, plant_robot, sc, d.seed, &d.mismatch)
        .map_err(|e| e.to_string())?;
    let mut sup = if guard {
        Some(
            Supervisor::new(
                robot,
                supervisor::SupervisorConfig::default(),
                &set.safe_points,
                set.planners.clone(),
            )
            .map_err(|e| e.to_string())?,
        )
    } else {
        None
    };
    let hash = robot.config_hash();
    let period = sc.period_s;
    let mut mon = Monitor::new(robot, d.cable, period, set.rest_speed_m_s);
    let mut out = CycleOutput::default();
    let mut frame = EncoderSample::ZERO;
    let mut cmd: Option<TensionCommand> = None;
    let mut k = 0u64;
    let mut onset_seq: Option<u64> = None;
    let mut armed_at_s: Option<f64> = None;
    let mut exposure_end_s: Option<f64> = None;
    loop {
        let t_before = sim.t_s();
        let injecting = onset_seq.is_none() && d.at_s.is_some_and(|a| t_before + 1e-12 >= a);
        let rep = sim.step(cmd.as_ref(), &mut frame);
        if injecting {
            onset_seq = Some(frame.header.seq);
            if exposure_end_s.is_none() {
                exposure_end_s = Some(t_before);
            }
            if let (Method::Oracle, Some(sup), Some(i)) = (method, sup.as_mut(), d.cable) {
                sup.declare_external_fault(i, frame.header.seq)
                    .map_err(|e| e.to_string())?;
            }
        }
        let armed = k > ARM_CYCLE;
        if let Some(sup) = sup.as_mut() {
            let (s, chk) = decode_sample(&frame);
            let mut input = CycleInput::with_sample(s);
            if let Some((_, c)) = input.sample.as_mut() {
                *c = chk;
            }
            if k == ARM_CYCLE {
                input.request = OperatorRequest::Arm;
            }
            let now = (rep.t_s * 1e9) as u64 + 200_000;
            sup.step(&input, now, &mut out);
            if k == ARM_CYCLE + 1 {
                armed_at_s = Some(rep.t_s);
            }
            mon.out.alarm |= out.status.alarm;
            let mut first: Option<(usize, &'static str)> = None;
            if let (Some(i), None) = (out.events.break_detected, mon.out.declared) {
                first = Some((i, "break"));
            }
            if let Some(f) = out.status.actuator_fault {
                if mon.out.actuator_named.is_none() {
                    mon.out.actuator_named = Some((f.cable, s.seq));
                    if mon.out.declared.is_none() && first.is_none() {
                        first = Some((f.cable, "actuator"));
                    }
                }
                if let (Some(c), None) = (f.classified_seq, mon.out.actuator_class) {
                    mon.out.actuator_class = Some((f.class.name(), c, f.factor, f.bias_nm));
                }
            }
            if let Some((i, by)) = first {
                mon.out.declared = Some((i, s.seq, rep.t_s));
                mon.out.declared_by = Some(by);
                match onset_seq {
                    Some(o) if s.seq >= o => {
                        if Some(i) == d.cable {
                            mon.out.right_cable = true;
                            mon.out.delay_ms = Some((s.seq + 1 - o) as f64 * period * 1e3);
                        } else {
                            mon.out.wrong_cable = true;
                        }
                    }
                    _ => {
                        mon.out.false_alarm = true;
                        exposure_end_s.get_or_insert(rep.t_s);
                    }
                }
            }
            if let Some(r) = record.as_mut() {
                r(now, &input, &out);
            }
            cmd = Some(encode_command(&out.command, 7, k + 1, now, hash));
        }
        mon.observe(&sim, robot, armed);
        k += 1;
        if rep.done {
            break;
        }
    }
    let end_s = sim.t_s();
    if guard {
        let start = armed_at_s.unwrap_or(end_s);
        mon.out.armed_s = (exposure_end_s.unwrap_or(end_s) - start).max(0.0);
        mon.out.end_mode = sup.as_ref().map(|s| s.mode().name());
    }
    let from = d
        .at_s
        .unwrap_or_else(|| d.waypoints.last().map_or(0.0, |w| w.0));
    mon.out.onset_seq = onset_seq;
    if mon.out.right_cable {
        match d.class {
            FaultClass::Cut => {
                mon.out.right_class = mon.out.declared_by == Some("break");
                mon.out.class_delay_ms = mon.out.delay_ms;
            }
            FaultClass::Effectiveness | FaultClass::Bias => {
                if let (Some("actuator"), Some((c, seq, _, _)), Some(o)) =
                    (mon.out.declared_by, mon.out.actuator_class, onset_seq)
                {
                    mon.out.right_class = c == d.class.name();
                    if mon.out.right_class {
                        mon.out.class_delay_ms = Some((seq + 1 - o) as f64 * period * 1e3);
                    }
                }
            }
            FaultClass::None => {}
        }
    }
    Ok(mon.finish(end_s, from, period))
}

/// Draws and flies run `index` with every method.
///
/// # Errors
/// A message naming the run when a draw or a drive cannot be built.
pub fn run_one(
    set: &RunSettings,
    seed: u64,
    index: u32,
    class: FaultClass,
) -> Result<RunResult, String> {
    let t0 = std::time::Instant::now();
    let s = run_seed(seed, index);
    let (d, pr, sc) = draw(set, index, s, class)?;
    let guard = fly(set, &d, &pr, &sc, Method::Guard, None)?;
    let no_guard = fly(set, &d, &pr, &sc, Method::NoGuard, None)?;
    let oracle = if d.cable.is_some() {
        fly(set, &d, &pr, &sc, Method::Oracle, None)?
    } else {
        guard.clone()
    };
    Ok(RunResult {
        draw: d,
        guard,
        no_guard,
        oracle,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

    use super::*;
    use cdpr_drive_sim::DriveSettings;
    use supervisor::SupervisorError;

    fn settings(name: &str) -> RunSettings {
        let path = format!(
            "{}/../../configs/robots/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let robot = Robot::from_toml_path(&path).unwrap();
        let robot_toml = std::fs::read_to_string(&path).unwrap();
        let (_, safe_points) = supervisor::model::params_from_robot(&robot).unwrap();
        let v_max = super::super::default_v_max_m_s(&robot);
        RunSettings {
            planners: RecoveryPlanners::from_robot(&robot),
            safe_points,
            robot,
            robot_toml,
            duration_s: 6.0,
            period_s: 0.001,
            v_max_m_s: v_max,
            encoder: EncoderModel {
                angle_noise_counts: 0.5,
                rate_noise_rad_s: 0.005,
                measure_tension: false,
                tension_noise_n: 0.0,
            },
            drive: DriveSettings {
                command_timeout_s: 0.02,
                bandwidth_hz: 2.0,
                damping_ratio: 1.0,
            },
            ranges: MismatchRanges::zero(),
            rest_speed_m_s: (0.02 * v_max).max(0.005),
            flight_check: true,
        }
    }

    type Cycles = Vec<(u64, CycleInput, CycleOutput)>;

    /// Runs `f` on a thread with a 64 MiB stack (two or three supervisor cores and a drive
    /// simulator overflow a test thread's default 2 MiB).
    fn big_stack(f: impl FnOnce() + Send + 'static) {
        std::thread::Builder::new()
            .stack_size(64 << 20)
            .spawn(f)
            .unwrap()
            .join()
            .unwrap();
    }

    fn fly_recorded(set: &RunSettings, d: &Draw, pr: &Robot, sc: &Scenario) -> (Outcome, Cycles) {
        let mut cycles = Vec::new();
        let mut sink = |now: u64, i: &CycleInput, o: &CycleOutput| cycles.push((now, *i, *o));
        let o = fly(set, d, pr, sc, Method::Guard, Some(&mut sink)).unwrap();
        (o, cycles)
    }

    fn core(set: &RunSettings) -> Supervisor {
        Supervisor::new(
            &set.robot,
            supervisor::SupervisorConfig::default(),
            &set.safe_points,
            set.planners.clone(),
        )
        .unwrap()
    }

    /// A declaration of a cable the robot does not have is a typed error and stores nothing;
    /// the last cable is accepted.
    #[test]
    fn out_of_range_declaration_is_a_typed_error() {
        big_stack(out_of_range_declaration_is_a_typed_error_body);
    }

    fn out_of_range_declaration_is_a_typed_error_body() {
        let set = settings("prototype_2dof");
        let mut sup = core(&set);
        let n = set.robot.n_cables();
        match sup.declare_external_fault(n, 5) {
            Err(SupervisorError::InvalidParameter { field, cable, .. }) => {
                assert_eq!(field, "external_fault.cable");
                assert_eq!(cable, Some(n));
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(sup.pending_external_fault(), None);
        sup.declare_external_fault(n - 1, 5).unwrap();
        assert_eq!(sup.pending_external_fault(), Some((n - 1, 5)));
    }

    /// The external declaration is the detector's break branch: a fresh core fed the guard's
    /// recorded inputs of a nominal-plant cut, told the cable and sample the detector declared,
    /// writes the guard's outputs on every cycle (commands, events, selection, status); told
    /// the faulted cable at the fault's first sample instead, it declares that cable on that
    /// sample, selects a recovery and enters `Recovery` there; declaring the broken cable
    /// again changes nothing.
    #[test]
    fn declaration_takes_the_detectors_break_branch() {
        big_stack(declaration_takes_the_detectors_break_branch_body);
    }

    fn declaration_takes_the_detectors_break_branch_body() {
        let set = settings("prototype_2dof");
        let mut checked = 0;
        for index in 0..6 {
            let (d, pr, sc) = draw(&set, index, run_seed(3, index), FaultClass::Cut).unwrap();
            let (o, cycles) = fly_recorded(&set, &d, &pr, &sc);
            let Some((cable, seq, _)) = o.declared else {
                continue;
            };
            let mut sup = core(&set);
            sup.declare_external_fault(cable, seq).unwrap();
            let mut out = CycleOutput::default();
            for (k, (now, input, want)) in cycles.iter().enumerate() {
                sup.step(input, *now, &mut out);
                assert_eq!(
                    format!("{out:?}"),
                    format!("{want:?}"),
                    "run {index} cycle {k}"
                );
            }
            assert_eq!(sup.pending_external_fault(), None);
            // at the onset: declared on the fault's first sample
            let onset = o.onset_seq.unwrap();
            assert!(onset < seq, "run {index}: the detector needs samples");
            let cable = d.cable.unwrap();
            let mut sup = core(&set);
            let mut again = core(&set);
            sup.declare_external_fault(cable, onset).unwrap();
            again.declare_external_fault(cable, onset).unwrap();
            let mut out = CycleOutput::default();
            let mut out_again = CycleOutput::default();
            let mut declared_at = None;
            for (now, input, _) in &cycles {
                sup.step(input, *now, &mut out);
                again.step(input, *now, &mut out_again);
                let s = input.sample.map(|x| x.0.seq);
                if s == Some(onset + 3) {
                    again.declare_external_fault(cable, onset + 3).unwrap();
                }
                assert_eq!(format!("{out:?}"), format!("{out_again:?}"), "run {index}");
                if let Some(i) = out.events.break_detected {
                    let s = s.unwrap();
                    declared_at.get_or_insert((i, s, out.events.plan_selected, out.status.mode));
                }
            }
            assert_eq!(
                declared_at,
                Some((cable, onset, true, supervisor::Mode::Recovery(cable))),
                "run {index}"
            );
            checked += 1;
        }
        assert!(checked >= 4, "{checked} runs declared by the guard");
    }

    /// The oracle method on nominal-plant cuts: the faulted cable named on the fault's first
    /// sample (delay one period), no false alarm, and the break branch taken there brings the
    /// platform to rest in `Hold` within its box in most runs. Not asserted: that the oracle
    /// holds whenever the guard does (the guard names these cuts 2 ms after onset; of these
    /// 12 draws the guard holds 9, the oracle 8: on draw 4 the recovery selected on the onset
    /// sample lets cable 2 go slack 22 ms later, the detector declares a second break, safe
    /// stop).
    #[test]
    fn oracle_on_a_cut_recovers_like_the_guard_with_no_delay() {
        big_stack(oracle_on_a_cut_recovers_like_the_guard_with_no_delay_body);
    }

    fn oracle_on_a_cut_recovers_like_the_guard_with_no_delay_body() {
        let set = settings("prototype_2dof");
        let mut held = 0;
        for index in 0..12 {
            let (d, pr, sc) = draw(&set, index, run_seed(3, index), FaultClass::Cut).unwrap();
            let g = fly(&set, &d, &pr, &sc, Method::Guard, None).unwrap();
            let o = fly(&set, &d, &pr, &sc, Method::Oracle, None).unwrap();
            assert!(o.right_cable && !o.false_alarm && !o.wrong_cable, "{o:?}");
            assert_eq!(o.delay_ms, Some(1e3 * set.period_s), "run {index}");
            assert_eq!(o.declared.map(|x| x.1), o.onset_seq);
            assert_eq!(g.onset_seq, o.onset_seq, "same draws, same onset");
            if !o.lost && o.end_mode == Some("Hold") {
                held += 1;
            }
        }
        assert!(held >= 6, "{held} of 12 oracle cuts held at rest");
    }
}

#[cfg(test)]
mod flight_tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

    use super::*;

    fn robot(name: &str) -> Robot {
        let path = format!(
            "{}/../../configs/robots/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        Robot::from_toml_path(&path).unwrap()
    }

    /// Flights drawn with the check keep the margins along the whole reference, recomputed
    /// here for point masses without the checker's inverse-dynamics path: the cable wrench
    /// `m (a - g)` of the quintic reference (differentiated numerically from its positions)
    /// distributed at each position. Every sample is feasible, every cable at least the
    /// weight/`tension_max` margin above its lower bound (the segment leaving home: no closer
    /// than at home) and at most 90 % of its range.
    #[test]
    fn checked_flights_keep_their_tension_margins() {
        for name in ["prototype_2dof", "stadium_camera", "planar_square_4"] {
            let r = robot(name);
            let v_max = super::super::default_v_max_m_s(&r);
            let mut ik = Kinematics::new(&r);
            let m = r.n_cables();
            let dof = r.dof();
            let g = r.gravity_in_world_m_s2();
            let weight = r.mass_kg() * g.norm();
            let pose = pose_of(r.motion(), &home(&r), &[0.0; 3]);
            let home_t = static_equilibrium(&r, &mut ik, &pose[..dof])
                .unwrap()
                .tension_n;
            let mut moved = 0;
            for seed in 0..6u64 {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let mut checker = FlightChecker::new(&r);
                let (wps, _, _) = draw_flight(&r, &mut rng, 12.0, v_max, Some(&mut checker));
                if wps.len() > 1 {
                    moved += 1;
                }
                let first_end = wps.get(1).map_or(0.0, |w| w.t_s);
                let t_end = wps.last().unwrap().t_s;
                let h = 1e-4;
                let pos = |t: f64| cdpr_drive_sim::trajectory::reference(&wps, t).p;
                let mut t = 0.5 + h;
                while t < t_end - h {
                    let (p0, p1, p2) = (pos(t - h), pos(t), pos(t + h));
                    let mut w = [0.0; 3];
                    for k in 0..r.motion().point_dim() {
                        let a = (p2[k] - 2.0 * p1[k] + p0[k]) / (h * h);
                        w[k] = r.mass_kg() * (a - g[k]);
                    }
                    ik.update(&pose_of(r.motion(), &p1, &[0.0; 3])[..dof])
                        .unwrap();
                    let mut tau = [0.0; MAX_CABLES];
                    let st =
                        cdpr_model::tension::distribute_tensions(&r, &ik, &w[..dof], &mut tau[..m])
                            .unwrap();
                    assert_eq!(st, DistributionStatus::Feasible, "{name} {seed} t {t}");
                    for (i, c) in r.cables().iter().enumerate() {
                        let delta = (0.05 * weight).max(0.01 * c.tension_max_n);
                        let lo = if t < first_end - 0.01 {
                            c.tension_min_n + delta.min(home_t[i] - c.tension_min_n)
                        } else {
                            c.tension_min_n + delta
                        };
                        // finite-difference accelerations: 0.5 % of the weight
                        let tol = 0.005 * weight;
                        assert!(
                            tau[i] >= lo - tol,
                            "{name} {seed} t {t}: cable {i} {} < {lo}",
                            tau[i]
                        );
                        let hi = c.tension_max_n - 0.1 * (c.tension_max_n - c.tension_min_n);
                        assert!(tau[i] <= hi + tol, "{name} {seed} t {t}: cable {i}");
                    }
                    t += 0.01;
                }
            }
            assert!(moved >= 4, "{name}: {moved} of 6 flights left home");
        }
    }

    /// The lower-tension endpoint's thresholds from the robot files: none on `stadium_camera`
    /// (`tension_min = 0`), `tension_min - max(10 % tension_min, 1 % tension_max)` where that
    /// is above 1 mN, else 1 mN.
    #[test]
    fn lower_tension_thresholds_follow_the_bounds() {
        for name in ["stadium_camera", "prototype_2dof", "prototype_2dof_200n"] {
            let r = robot(name);
            let mon = Monitor::new(&r, None, 0.001, 0.01);
            for (i, c) in r.cables().iter().enumerate() {
                let (lo, hi) = (c.tension_min_n, c.tension_max_n);
                let want = if lo > 0.0 {
                    (lo - (0.1 * lo).max(0.01 * hi)).max(1e-3)
                } else {
                    f64::NEG_INFINITY
                };
                assert!(
                    mon.tlow[i].to_bits() == want.to_bits(),
                    "{name} cable {i}: {} vs {want}",
                    mon.tlow[i]
                );
            }
        }
    }
}
