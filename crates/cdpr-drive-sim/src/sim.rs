//! [`DriveSim`]: plant + nominal controller + encoder model + faults + watchdog, stepped one
//! drive cycle at a time. Runs in-process (lockstep tests, simulated time) or inside the
//! `cdpr-drive-sim` binary (iceoryx2, wall clock).

use cdpr_model::{MAX_CABLES, Robot};
use cdpr_wire::{CommandMode, DriveState, EncoderSample, Frame, TensionCommand};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::control::NominalController;
use crate::error::{SimError, invalid};
use crate::mismatch::Mismatch;
use crate::plant::{Plant, PlantState, pose_of};
use crate::scenario::{FaultKind, Scenario};
use crate::trajectory::{Reference, reference_pose};
use crate::truth::GroundTruth;

/// A command is fresh if it answers one of the last this many samples.
pub const COMMAND_MAX_AGE_SAMPLES: u64 = 50;

/// What the caller should do with the sample written by [`DriveSim::step`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Publish {
    /// Publish it once.
    Send,
    /// Publish it twice (duplicate fault).
    SendTwice,
    /// Do not publish (stall, drop, restart downtime, or held back by a reorder fault).
    Skip,
}

/// Result of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// Publishing action for the sample.
    pub publish: Publish,
    /// After acting on `publish`, also publish [`DriveSim::late_sample`]: the previous
    /// cycle's sample, held back by a `reorder` fault, now arriving after its successor.
    /// A caller that ignores this sees the held sample as dropped (a sequence gap).
    pub late: bool,
    /// `Some(code)`: the scenario says the drive process exits now.
    pub exit: Option<i32>,
    /// Simulated time after the step, s.
    pub t_s: f64,
    /// Whether the scenario's duration has elapsed.
    pub done: bool,
}

/// The simulated drive around `cdpr-model`'s simulator ([`Plant`]).
#[derive(Debug)]
pub struct DriveSim {
    pub(crate) scenario: Scenario,
    pub(crate) n: usize,
    pub(crate) config_hash: u64,
    pub(crate) rad_per_count: [f64; MAX_CABLES],
    pub(crate) plant: Plant,
    ctrl: NominalController,
    pub(crate) rng: ChaCha8Rng,
    pub(crate) session_id: u64,
    pub(crate) seq: u64,
    cycle: u64,
    pub(crate) next_fault: usize,
    pub(crate) state: DriveState,
    last_cmd: Option<TensionCommand>,
    last_valid_cmd_s: f64,
    /// Nominal reference overridden by a hold pose (after an in-place restart).
    pub(crate) hold_at: Option<Reference>,
    /// Rigid-body platform: the nominal controller is [`NominalController::compute_rigid`].
    rigid: bool,
    /// Tension set-points of the drive's own controller in the last step, N (NaN when the
    /// drive did not run its controller: following the guard, stopped, down).
    setpoint_n: [f64; MAX_CABLES],
    pub(crate) faults: crate::inject::Pending,
    pub(crate) held: EncoderSample,
    pub(crate) truth: GroundTruth,
    /// Plant mismatch effects on the samples (identity for [`DriveSim::new`]).
    pub(crate) sensor: SensorMismatch,
    /// Plant state before the last step (the one-sample sensor delay reads it).
    pub(crate) prev_state: PlantState,
    /// Counterweight cables the drive has released (`FaultKind::ReleaseCounterweight`):
    /// its controller leaves their force out from then on.
    pub(crate) released: [bool; MAX_CABLES],
    /// Counterweight cables (no encoder: their sample slot carries angle 0, rate 0,
    /// torque 0 and tension NaN, "not measured").
    pub(crate) counterweight: [bool; MAX_CABLES],
}

/// The sample-side effects of a [`Mismatch`].
#[derive(Debug, Clone)]
pub(crate) struct SensorMismatch {
    /// Scale of the scenario's angle and rate noise.
    pub(crate) encoder_noise_scale: f64,
    /// Std dev of the motor-torque measurement noise per cable, N m.
    pub(crate) torque_noise_nm: [f64; MAX_CABLES],
    /// Report the previous cycle's angles, rates and tensions.
    pub(crate) delay: bool,
    /// Torque noise stream (separate from the encoder stream).
    pub(crate) rng: ChaCha8Rng,
}

fn check_scenario(robot: &Robot, s: &Scenario) -> Result<(), SimError> {
    let dim = robot.motion().point_dim();
    for (k, w) in s.waypoints.iter().enumerate() {
        if dim == 2 && w.position_in_world_m[2] != 0.0 {
            return Err(invalid(
                format!("trajectory.waypoints[{k}].position_m"),
                "planar robot: give 2 coordinates",
            ));
        }
        if !robot
            .collision_box()
            .contains(&w.position_in_world_m[..dim])
        {
            return Err(invalid(
                format!("trajectory.waypoints[{k}].position_m"),
                "outside the robot's collision box",
            ));
        }
    }
    if !s.waypoint_orientations_rad.is_empty() {
        for (k, th) in s.waypoint_orientations_rad.iter().enumerate() {
            let f = format!("trajectory.waypoints[{k}].orientation_rad");
            if !robot.motion().is_rigid() && th.iter().any(|x| *x != 0.0) {
                return Err(invalid(f, "point-mass robot: no orientation"));
            }
            if robot.motion().is_planar() && (th[0] != 0.0 || th[1] != 0.0) {
                return Err(invalid(f, "planar robot: give the angle about z"));
            }
        }
    }
    for (k, f) in s.faults.iter().enumerate() {
        if let FaultKind::ReleaseCounterweight { cable } = f.kind
            && !robot
                .cables()
                .get(cable)
                .is_some_and(|c| c.is_counterweight())
        {
            return Err(invalid(
                format!("faults[{k}].cable"),
                format!("release_counterweight: cable {cable} is not a counterweight cable"),
            ));
        }
        if let FaultKind::CutCable { cable }
        | FaultKind::SlipCable { cable, .. }
        | FaultKind::TorqueBias { cable, .. } = f.kind
            && robot
                .cables()
                .get(cable)
                .is_some_and(|c| c.is_counterweight())
        {
            return Err(invalid(
                format!("faults[{k}].kind"),
                format!("cable {cable} is a counterweight (no winch): use release_counterweight"),
            ));
        }
        let cable = match f.kind {
            FaultKind::CutCable { cable }
            | FaultKind::ReleaseCounterweight { cable }
            | FaultKind::SlipCable { cable, .. }
            | FaultKind::TorqueBias { cable, .. }
            | FaultKind::BadValue { cable, .. } => Some(cable),
            _ => None,
        };
        if let Some(c) = cable
            && c >= robot.n_cables()
        {
            return Err(invalid(
                format!("faults[{k}].cable"),
                format!("{c} >= {} cables", robot.n_cables()),
            ));
        }
    }
    Ok(())
}

/// Tensions holding the platform at rest at the start pose `pose` (generalised coordinates,
/// first `dof` entries, see `cdpr_model::rotation`), from the model's tension distribution
/// (`cdpr_model::tension::static_equilibrium`).
///
/// # Errors
/// [`SimError::NoStaticEquilibrium`] naming the robot, the cable and its tension range when
/// no tensions within the limits hold the platform there, or when one would start slack
/// (0 N: a robot with `tension_min_n = 0`): the drive would start with the platform falling
/// or a slack cable, which the guard rightly reads as a broken one.
pub fn start_tensions(
    robot: &Robot,
    pose: &[f64; cdpr_model::MAX_DOF],
) -> Result<[f64; MAX_CABLES], SimError> {
    let motion = robot.motion();
    let mut ik = cdpr_model::kinematics::Kinematics::new(robot);
    let eq = cdpr_model::tension::static_equilibrium(robot, &mut ik, &pose[..motion.dof()])?;
    let mut p0 = [0.0; 3];
    p0[..motion.point_dim()].copy_from_slice(&pose[..motion.point_dim()]);
    let orientation_rad = match motion {
        cdpr_model::MotionType::PlanarRigidBody => [0.0, 0.0, pose[2]],
        cdpr_model::MotionType::SpatialRigidBody => [pose[3], pose[4], pose[5]],
        _ => [0.0; 3],
    };
    let fail = |cable: Option<usize>, reason: &'static str| {
        let (lo, hi, t) = cable
            .and_then(|i| robot.cables().get(i).map(|c| (i, c)))
            .map_or((f64::NAN, f64::NAN, f64::NAN), |(i, c)| {
                (c.tension_min_n, c.tension_max_n, eq.tension_n[i])
            });
        SimError::NoStaticEquilibrium(Box::new(crate::error::NoStaticEquilibrium {
            robot: robot.name().to_owned(),
            pose_m: p0,
            orientation_rad,
            cable,
            tension_min_n: lo,
            tension_max_n: hi,
            tension_n: t,
            reason,
        }))
    };
    match eq.status {
        cdpr_model::tension::DistributionStatus::Feasible => {}
        _ => {
            return Err(match eq.blocking {
                Some((i, true)) => fail(Some(i), "would have to be slacker than its lower limit"),
                Some((i, false)) => fail(Some(i), "would have to exceed its upper limit"),
                None => fail(None, "the cable directions do not span the gravity wrench"),
            });
        }
    }
    let n = robot.n_cables().min(MAX_CABLES);
    if let Some(i) = (0..n).find(|i| eq.tension_n[*i] <= 0.0) {
        return Err(fail(Some(i), "would start slack (0 N)"));
    }
    Ok(eq.tension_n)
}

pub(crate) fn nonzero(x: u64) -> u64 {
    if x == 0 { 1 } else { x }
}

impl DriveSim {
    /// Builds the simulator for `robot` and `scenario`: the plant is `cdpr-model`'s simulator
    /// ([`Plant`]) at rest at the first waypoint under the nominal controller's static
    /// tensions. The session id is drawn from the seeded RNG (the binary replaces it with an
    /// OS-random one). Allocates (once).
    pub fn new(robot: &Robot, scenario: &Scenario, seed: u64) -> Result<Self, SimError> {
        Self::with_mismatch(
            robot,
            robot,
            scenario,
            seed,
            &Mismatch::none(robot.n_cables()),
        )
    }

    /// Like [`Self::new`] on a mismatched plant: the drive's own controller, encoder
    /// resolution and config hash are `robot`'s (the nominal file the guard also reads); the
    /// plant is `cdpr-model`'s simulator on `plant_robot` (e.g. [`Mismatch::plant_robot`]),
    /// at rest at the first waypoint under `plant_robot`'s static tensions, with the
    /// mismatch's Coulomb winch friction; the samples get the mismatch's encoder noise scale,
    /// motor-torque noise (on the reported torque, its own seeded stream) and one-sample delay.
    /// `with_mismatch(r, r, s, seed, &Mismatch::none(n))` is [`Self::new`]. Allocates (once).
    ///
    /// # Errors
    /// As [`Self::new`]; [`SimError::Invalid`] when `plant_robot` has another motion type or
    /// cable count than `robot`.
    pub fn with_mismatch(
        robot: &Robot,
        plant_robot: &Robot,
        scenario: &Scenario,
        seed: u64,
        mismatch: &Mismatch,
    ) -> Result<Self, SimError> {
        if plant_robot.motion() != robot.motion() || plant_robot.n_cables() != robot.n_cables() {
            return Err(invalid(
                "plant_robot",
                "must have the motion type and cable count of the nominal robot",
            ));
        }
        check_scenario(robot, scenario)?;
        let d = scenario.drive;
        let ctrl = NominalController::new(robot, d.bandwidth_hz, d.damping_ratio);
        let p0 = scenario.waypoints[0].position_in_world_m;
        let th0 = scenario
            .waypoint_orientations_rad
            .first()
            .copied()
            .unwrap_or([0.0; 3]);
        let pose0 = pose_of(robot.motion(), &p0, &th0);
        let tau0 = start_tensions(plant_robot, &pose0)?;
        let mut plant = Plant::at_pose(plant_robot, &pose0, &tau0, scenario.period_s)?;
        let mut torque_noise_nm = [0.0; MAX_CABLES];
        let mut coulomb_nm = [0.0; MAX_CABLES];
        for (i, c) in mismatch.cables.iter().take(MAX_CABLES).enumerate() {
            torque_noise_nm[i] = c.torque_noise_nm;
            coulomb_nm[i] = c.coulomb_nm;
        }
        plant.set_coulomb_friction(&coulomb_nm);
        let prev_state = *plant.state();
        let n = robot.n_cables().min(MAX_CABLES);
        let mut rad_per_count = [0.0; MAX_CABLES];
        for (i, c) in robot.cables().iter().take(n).enumerate() {
            rad_per_count[i] =
                2.0 * core::f64::consts::PI / f64::from(c.encoder_counts_per_rev.max(1));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let session_id = nonzero(rng.random::<u64>());
        let truth = GroundTruth::new(scenario, robot, seed, session_id, plant.state());
        let mut counterweight = [false; MAX_CABLES];
        for (i, c) in robot.cables().iter().take(n).enumerate() {
            counterweight[i] = c.is_counterweight();
        }
        Ok(Self {
            scenario: scenario.clone(),
            n,
            config_hash: robot.config_hash(),
            rad_per_count,
            plant,
            ctrl,
            rng,
            session_id,
            seq: 0,
            cycle: 0,
            next_fault: 0,
            state: DriveState::Nominal,
            last_cmd: None,
            last_valid_cmd_s: 0.0,
            hold_at: None,
            rigid: robot.motion().is_rigid(),
            setpoint_n: [f64::NAN; MAX_CABLES],
            faults: crate::inject::Pending::default(),
            held: EncoderSample::ZERO,
            truth,
            sensor: SensorMismatch {
                encoder_noise_scale: mismatch.encoder_noise_scale,
                torque_noise_nm,
                delay: mismatch.sensor_delay,
                rng: ChaCha8Rng::seed_from_u64(seed ^ 0x6d69_736d_6174_6368),
            },
            prev_state,
            released: [false; MAX_CABLES],
            counterweight,
        })
    }

    /// Replaces the session id (the binary draws a random one per process start).
    pub fn set_session_id(&mut self, id: u64) {
        self.session_id = nonzero(id);
        self.truth.session_id = self.session_id;
    }

    /// Current session id.
    pub fn session_id(&self) -> u64 {
        self.session_id
    }

    /// Counts one command frame received from the guard when it passes its own frame checks
    /// (`Frame::validate`) into [`GroundTruth::commands_received`]; the receiving loop calls
    /// it for every frame, [`Self::step`] then takes the latest one.
    pub fn count_received(&mut self, c: &TensionCommand) {
        if c.validate().is_ok() {
            self.truth.commands_received += 1;
        }
    }

    /// Ground truth so far.
    pub fn truth(&self) -> &GroundTruth {
        &self.truth
    }

    /// Tension set-points of the drive's own nominal controller in the last step, N (first
    /// `n_cables` entries; NaN when the last step did not run it: following the guard,
    /// stopped or down).
    pub fn tension_setpoint_n(&self) -> &[f64; MAX_CABLES] {
        &self.setpoint_n
    }

    /// The plant (true state).
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// Drive state.
    pub fn drive_state(&self) -> DriveState {
        self.state
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The sample held back by a `reorder` fault; publish it when a step reports
    /// [`StepReport::late`] (after the step's own sample).
    pub fn late_sample(&self) -> &EncoderSample {
        &self.held
    }

    /// Simulated time now, s.
    pub fn t_s(&self) -> f64 {
        self.cycle as f64 * self.scenario.period_s
    }

    /// One drive cycle with simulated time as the sample timestamp
    /// (`t_mono_ns` = simulated ns since start). See [`Self::step_at`].
    pub fn step(&mut self, cmd: Option<&TensionCommand>, out: &mut EncoderSample) -> StepReport {
        let now_ns =
            (self.t_s() * 1e9).round() as u64 + (self.scenario.period_s * 1e9).round() as u64;
        self.step_at(cmd, now_ns, out)
    }

    /// One drive cycle: inject due faults, take `cmd` (the latest command received, if any),
    /// run the watchdog, compute motor torques (own controller in `Nominal`, the command's
    /// torques when following the guard, motors off and brakes on in `LocalStop` and during
    /// a restart's downtime), advance the plant by one period, and write the encoder sample
    /// (stamped `t_mono_ns`) into `out`, sealed. Allocation free (a cut appends to a
    /// pre-reserved vector).
    pub fn step_at(
        &mut self,
        cmd: Option<&TensionCommand>,
        t_mono_ns: u64,
        out: &mut EncoderSample,
    ) -> StepReport {
        let dt = self.scenario.period_s;
        let t = self.t_s();
        let exit = self.inject_faults(t);
        let down = self.faults.restart_left > 0;
        if down {
            self.faults.restart_left -= 1;
        } else {
            if self.faults.coming_up {
                self.come_up(t);
            }
            if let Some(c) = cmd {
                self.take_command(c, t);
            }
        }
        // silence longer than T_cmd (the margin keeps `t` rounding from tripping a cycle early)
        if self.state == DriveState::FollowingGuard
            && t - self.last_valid_cmd_s > self.scenario.drive.command_timeout_s + 1e-6 * dt
        {
            self.truth.watchdog_tripped_at_s.get_or_insert(t);
            self.local_stop(t);
        }
        let st = *self.plant.state();
        self.setpoint_n = [f64::NAN; MAX_CABLES];
        let torque = match self.state {
            _ if down => [0.0; MAX_CABLES],
            DriveState::FollowingGuard => self
                .last_cmd
                .map(|c| c.torque_nm)
                .unwrap_or(st.motor_torque_nm),
            DriveState::LocalStop => [0.0; MAX_CABLES],
            _ => {
                let r = match self.hold_at {
                    Some(h) => h,
                    None => reference_pose(
                        &self.scenario.waypoints,
                        &self.scenario.waypoint_orientations_rad,
                        self.plant.motion(),
                        t + dt,
                    ),
                };
                // a released counterweight carries nothing (the drive released it)
                let skip = self.released;
                let out = if self.rigid {
                    self.ctrl
                        .compute_rigid(&r, &st.pose, &st.twist, &st.beta_rate_rad_s, &skip)
                } else {
                    self.ctrl.compute(
                        &r,
                        &st.position_in_world_m,
                        &st.velocity_in_world_m_s,
                        &st.beta_rate_rad_s,
                        &skip,
                    )
                };
                self.setpoint_n = out.tension_n;
                out.torque_nm
            }
        };
        self.prev_state = *self.plant.state();
        self.plant.step(&torque, dt);
        self.cycle += 1;
        let t_after = self.t_s();
        self.update_truth(t_after);
        let (publish, late, held) = if down {
            (Publish::Skip, false, false)
        } else {
            self.publish(t_mono_ns, out)
        };
        match publish {
            Publish::Skip if held => {} // counted when it goes out late
            Publish::Skip => self.truth.samples_withheld += 1,
            Publish::Send => self.truth.samples_published += 1,
            Publish::SendTwice => self.truth.samples_published += 2,
        }
        if late {
            self.truth.samples_published += 1;
            self.truth.samples_reordered += 1;
        }
        StepReport {
            publish,
            late,
            exit,
            t_s: t_after,
            done: t_after >= self.scenario.duration_s - 0.5 * dt,
        }
    }

    pub(crate) fn local_stop(&mut self, t: f64) {
        self.state = DriveState::LocalStop;
        self.plant.set_brake(true);
        self.truth.local_stop_at_s.get_or_insert(t);
    }

    /// End of an in-place restart: a fresh process with a new session, sequence from 1, no
    /// command memory, its own controller holding the platform where it is.
    pub(crate) fn come_up(&mut self, t: f64) {
        self.session_id = nonzero(self.rng.random::<u64>());
        self.truth.session_id = self.session_id;
        self.truth.restarts += 1;
        self.seq = 0;
        self.last_cmd = None;
        self.last_valid_cmd_s = t;
        self.state = DriveState::Nominal;
        let st = self.plant.state();
        self.hold_at = Some(Reference {
            p: st.position_in_world_m,
            theta_rad: st.orientation_rad,
            ..Reference::default()
        });
        self.plant.set_brake(false);
        self.faults.clear_stream();
    }

    fn take_command(&mut self, c: &TensionCommand, t: f64) {
        if c.validate().is_err() || c.check_robot(self.config_hash, self.n).is_err() {
            self.truth.commands_invalid += 1;
            return;
        }
        if let Some(last) = &self.last_cmd
            && last.header.session_id == c.header.session_id
            && c.header.seq <= last.header.seq
        {
            // the same frame again (or an older one): not a new command
            self.truth.commands_repeated += 1;
            return;
        }
        if c.answers_seq > self.seq || self.seq - c.answers_seq > COMMAND_MAX_AGE_SAMPLES {
            self.truth.commands_stale += 1;
            return;
        }
        self.truth.commands_valid += 1;
        self.truth.first_valid_command_at_s.get_or_insert(t);
        self.truth.last_valid_command_at_s = Some(t);
        self.last_valid_cmd_s = t;
        let Ok(mode) = c.mode() else { return };
        self.last_cmd = Some(*c);
        match (self.state, mode) {
            (DriveState::LocalStop, _) => {}
            (_, CommandMode::SafeStop) => self.local_stop(t),
            (DriveState::Nominal, CommandMode::Monitor) => {}
            (_, _) => {
                if self.state != DriveState::FollowingGuard {
                    self.state = DriveState::FollowingGuard;
                    self.truth.following_since_s = Some(t);
                }
            }
        }
    }
}
