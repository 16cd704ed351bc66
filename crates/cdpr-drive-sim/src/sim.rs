//! [`DriveSim`]: plant + nominal controller + encoder model + faults + watchdog, stepped one
//! drive cycle at a time. Runs in-process (lockstep tests, simulated time) or inside the
//! `cdpr-drive-sim` binary (iceoryx2, wall clock).

use cdpr_model::{MAX_CABLES, Robot};
use cdpr_wire::{
    CommandMode, DriveState, EncoderSample, FLAG_TENSION_MEASURED, Frame, FrameHeader, FrameKind,
    TensionCommand,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::control::NominalController;
use crate::error::{SimError, invalid};
use crate::plant::{Plant, PointMassPlant};
use crate::scenario::{BadValue, FaultKind, SampleField, Scenario};
use crate::trajectory::reference;
use crate::truth::{CutEvent, GroundTruth};

/// A command is fresh if it answers one of the last this many samples.
pub const COMMAND_MAX_AGE_SAMPLES: u64 = 50;

/// What the caller should do with the sample written by [`DriveSim::step`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Publish {
    /// Publish it once.
    Send,
    /// Publish it twice (duplicate fault).
    SendTwice,
    /// Do not publish (stall or drop fault).
    Skip,
}

/// Result of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// Publishing action for the sample.
    pub publish: Publish,
    /// `Some(code)`: the scenario says the drive process exits now.
    pub exit: Option<i32>,
    /// Simulated time after the step, s.
    pub t_s: f64,
    /// Whether the scenario's duration has elapsed.
    pub done: bool,
}

#[derive(Debug, Clone, Copy)]
struct ActiveBad {
    field: SampleField,
    cable: usize,
    value: BadValue,
    left: u32,
}

const MAX_ACTIVE_BAD: usize = 8;

/// The simulated drive.
#[derive(Debug)]
pub struct DriveSim<P: Plant = PointMassPlant> {
    scenario: Scenario,
    n: usize,
    config_hash: u64,
    rad_per_count: [f64; MAX_CABLES],
    plant: P,
    ctrl: NominalController,
    rng: ChaCha8Rng,
    session_id: u64,
    seq: u64,
    cycle: u64,
    next_fault: usize,
    state: DriveState,
    last_cmd: Option<TensionCommand>,
    last_valid_cmd_s: f64,
    stall_left: u64,
    drop_left: u32,
    dup_left: u32,
    flip_left: u32,
    wrong_hash_left: u32,
    bad: [Option<ActiveBad>; MAX_ACTIVE_BAD],
    truth: GroundTruth,
}

impl DriveSim<PointMassPlant> {
    /// Builds the simulator for `robot` and `scenario` with the built-in point-mass plant,
    /// at rest at the first waypoint under static tensions. Allocates (once).
    pub fn new(robot: &Robot, scenario: &Scenario, seed: u64) -> Result<Self, SimError> {
        check_scenario(robot, scenario)?;
        let d = scenario.drive;
        let ctrl = NominalController::new(robot, d.bandwidth_hz, d.damping_ratio);
        let p0 = scenario.waypoints[0].position_in_world_m;
        let tau0 = ctrl.static_tensions(&p0);
        let plant = PointMassPlant::new(robot, p0, &tau0)?;
        Ok(Self::with_plant(robot, scenario, seed, plant, ctrl))
    }
}

impl DriveSim<crate::model_plant::ModelPlant> {
    /// Like [`DriveSim::new`] but the plant is `cdpr-model`'s forward simulator (RK4,
    /// 0.1 ms steps) through [`crate::ModelPlant`].
    pub fn with_model_simulator(
        robot: &Robot,
        scenario: &Scenario,
        seed: u64,
    ) -> Result<Self, SimError> {
        check_scenario(robot, scenario)?;
        let d = scenario.drive;
        let ctrl = NominalController::new(robot, d.bandwidth_hz, d.damping_ratio);
        let p0 = scenario.waypoints[0].position_in_world_m;
        let tau0 = ctrl.static_tensions(&p0);
        let plant = crate::model_plant::ModelPlant::new(robot, p0, &tau0)?;
        Ok(Self::with_plant(robot, scenario, seed, plant, ctrl))
    }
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
    for (k, f) in s.faults.iter().enumerate() {
        let cable = match f.kind {
            FaultKind::CutCable { cable } | FaultKind::BadValue { cable, .. } => Some(cable),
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

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    // Box-Muller
    let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * core::f64::consts::PI * u2).cos()
}

fn nonzero(x: u64) -> u64 {
    if x == 0 { 1 } else { x }
}

impl<P: Plant> DriveSim<P> {
    /// Builds the simulator around any [`Plant`] (e.g. the `cdpr-model` simulator).
    pub fn with_plant(
        robot: &Robot,
        scenario: &Scenario,
        seed: u64,
        plant: P,
        ctrl: NominalController,
    ) -> Self {
        let n = robot.n_cables().min(MAX_CABLES);
        let mut rad_per_count = [0.0; MAX_CABLES];
        for (i, c) in robot.cables().iter().take(n).enumerate() {
            rad_per_count[i] =
                2.0 * core::f64::consts::PI / f64::from(c.encoder_counts_per_rev.max(1));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let session_id = nonzero(rng.random::<u64>());
        let st = *plant.state();
        let truth = GroundTruth {
            scenario: scenario.name.clone(),
            robot: robot.name().to_owned(),
            config_hash: robot.config_hash(),
            seed,
            session_id,
            cycles: 0,
            t_s: 0.0,
            cuts: Vec::with_capacity(MAX_CABLES),
            position_in_world_m: st.position_in_world_m,
            velocity_in_world_m_s: st.velocity_in_world_m_s,
            tension_n: st.tension_n,
            tension_min_after_cut_n: [f64::NAN; MAX_CABLES],
            tension_max_after_cut_n: [f64::NAN; MAX_CABLES],
            drive_state: "nominal",
            following_since_s: None,
            watchdog_tripped_at_s: None,
            local_stop_at_s: None,
            samples_published: 0,
            samples_withheld: 0,
            commands_valid: 0,
            commands_invalid: 0,
            commands_stale: 0,
        };
        Self {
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
            stall_left: 0,
            drop_left: 0,
            dup_left: 0,
            flip_left: 0,
            wrong_hash_left: 0,
            bad: [None; MAX_ACTIVE_BAD],
            truth,
        }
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

    /// Ground truth so far.
    pub fn truth(&self) -> &GroundTruth {
        &self.truth
    }

    /// The plant (true state).
    pub fn plant(&self) -> &P {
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
    /// torques when following the guard, brakes in `LocalStop`), advance the plant by one
    /// period, and write the encoder sample (stamped `t_mono_ns`) into `out`, sealed.
    /// Allocation free (a cut appends to a pre-reserved vector).
    pub fn step_at(
        &mut self,
        cmd: Option<&TensionCommand>,
        t_mono_ns: u64,
        out: &mut EncoderSample,
    ) -> StepReport {
        let dt = self.scenario.period_s;
        let t = self.t_s();
        let exit = self.inject_faults(t);
        if let Some(c) = cmd {
            self.take_command(c, t);
        }
        if self.state == DriveState::FollowingGuard
            && t - self.last_valid_cmd_s > self.scenario.drive.command_timeout_s
        {
            self.truth.watchdog_tripped_at_s.get_or_insert(t);
            self.local_stop(t);
        }
        let st = *self.plant.state();
        let torque = match self.state {
            DriveState::FollowingGuard => self
                .last_cmd
                .map(|c| c.torque_nm)
                .unwrap_or(st.motor_torque_nm),
            DriveState::LocalStop => [0.0; MAX_CABLES],
            _ => {
                let r = reference(&self.scenario.waypoints, t + dt);
                self.ctrl
                    .compute(
                        &r,
                        &st.position_in_world_m,
                        &st.velocity_in_world_m_s,
                        &st.beta_rate_rad_s,
                        &[false; MAX_CABLES],
                    )
                    .torque_nm
            }
        };
        self.plant.step(&torque, dt);
        self.cycle += 1;
        let t_after = self.t_s();
        self.update_truth(t_after);

        let publish = if self.stall_left > 0 {
            self.stall_left -= 1;
            Publish::Skip
        } else {
            self.seq += 1;
            self.write_sample(t_mono_ns, out);
            if self.drop_left > 0 {
                self.drop_left -= 1;
                Publish::Skip
            } else if self.dup_left > 0 {
                self.dup_left -= 1;
                Publish::SendTwice
            } else {
                Publish::Send
            }
        };
        match publish {
            Publish::Skip => self.truth.samples_withheld += 1,
            Publish::Send => self.truth.samples_published += 1,
            Publish::SendTwice => self.truth.samples_published += 2,
        }
        StepReport {
            publish,
            exit,
            t_s: t_after,
            done: t_after >= self.scenario.duration_s - 0.5 * dt,
        }
    }

    fn local_stop(&mut self, t: f64) {
        self.state = DriveState::LocalStop;
        self.plant.set_brake(true);
        self.truth.local_stop_at_s.get_or_insert(t);
    }

    fn take_command(&mut self, c: &TensionCommand, t: f64) {
        if c.validate().is_err() || c.check_robot(self.config_hash, self.n).is_err() {
            self.truth.commands_invalid += 1;
            return;
        }
        if c.answers_seq > self.seq || self.seq - c.answers_seq > COMMAND_MAX_AGE_SAMPLES {
            self.truth.commands_stale += 1;
            return;
        }
        self.truth.commands_valid += 1;
        self.last_valid_cmd_s = t;
        let Ok(mode) = c.mode() else { return };
        match (self.state, mode) {
            (DriveState::LocalStop, _) => {}
            (_, CommandMode::SafeStop) => self.local_stop(t),
            (DriveState::Nominal, CommandMode::Monitor) => {}
            (_, _) => {
                if self.state != DriveState::FollowingGuard {
                    self.state = DriveState::FollowingGuard;
                    self.truth.following_since_s = Some(t);
                }
                self.last_cmd = Some(*c);
            }
        }
    }

    fn inject_faults(&mut self, t: f64) -> Option<i32> {
        let mut exit = None;
        while let Some(f) = self.scenario.faults.get(self.next_fault).copied() {
            if f.at_s > t + 1e-12 {
                break;
            }
            self.next_fault += 1;
            match f.kind {
                FaultKind::CutCable { cable } => {
                    self.plant.cut_cable(cable);
                    if self.truth.cuts.len() < self.truth.cuts.capacity() {
                        self.truth.cuts.push(CutEvent {
                            cable,
                            at_s: t,
                            first_seq_after: self.seq + 1,
                        });
                    }
                }
                FaultKind::BadValue {
                    field,
                    cable,
                    value,
                    count,
                } => {
                    if let Some(slot) = self.bad.iter_mut().find(|s| s.is_none()) {
                        *slot = Some(ActiveBad {
                            field,
                            cable,
                            value,
                            left: count,
                        });
                    }
                }
                FaultKind::Stall { duration_s } => {
                    self.stall_left +=
                        (duration_s / self.scenario.period_s).round().max(1.0) as u64;
                }
                FaultKind::Drop { count } => self.drop_left += count,
                FaultKind::Duplicate { count } => self.dup_left += count,
                FaultKind::BitFlip { count } => self.flip_left += count,
                FaultKind::WrongConfigHash { count } => self.wrong_hash_left += count,
                FaultKind::NewSession => {
                    self.session_id = nonzero(self.rng.random::<u64>());
                    self.truth.session_id = self.session_id;
                    self.seq = 0;
                }
                FaultKind::Exit { exit_code } => exit = Some(exit_code),
            }
        }
        exit
    }

    fn update_truth(&mut self, t: f64) {
        let st = self.plant.state();
        let tr = &mut self.truth;
        tr.cycles = self.cycle;
        tr.t_s = t;
        tr.position_in_world_m = st.position_in_world_m;
        tr.velocity_in_world_m_s = st.velocity_in_world_m_s;
        tr.tension_n = st.tension_n;
        tr.drive_state = match self.state {
            DriveState::FollowingGuard => "following_guard",
            DriveState::LocalStop => "local_stop",
            _ => "nominal",
        };
        if !tr.cuts.is_empty() {
            for i in 0..self.n {
                let x = st.tension_n[i];
                tr.tension_min_after_cut_n[i] = if tr.tension_min_after_cut_n[i].is_nan() {
                    x
                } else {
                    tr.tension_min_after_cut_n[i].min(x)
                };
                tr.tension_max_after_cut_n[i] = if tr.tension_max_after_cut_n[i].is_nan() {
                    x
                } else {
                    tr.tension_max_after_cut_n[i].max(x)
                };
            }
        }
    }

    fn write_sample(&mut self, t_mono_ns: u64, out: &mut EncoderSample) {
        let st = *self.plant.state();
        let enc = self.scenario.encoder;
        *out = EncoderSample::ZERO;
        out.header = FrameHeader::new(
            FrameKind::EncoderSample,
            self.session_id,
            self.seq,
            t_mono_ns,
            self.config_hash,
        );
        out.n_cables = self.n as u32;
        out.drive_state = self.state as u32;
        if enc.measure_tension {
            out.header.flags |= FLAG_TENSION_MEASURED;
        }
        for i in 0..self.n {
            let q = self.rad_per_count[i];
            let noisy = st.beta_rad[i] + enc.angle_noise_counts * q * gauss(&mut self.rng);
            out.angle_rad[i] = (noisy / q).round() * q;
            out.rate_rad_s[i] = st.beta_rate_rad_s[i] + enc.rate_noise_rad_s * gauss(&mut self.rng);
            out.tension_n[i] = if enc.measure_tension {
                st.tension_n[i] + enc.tension_noise_n * gauss(&mut self.rng)
            } else {
                f64::NAN
            };
            out.torque_nm[i] = st.motor_torque_nm[i];
        }
        for slot in &mut self.bad {
            let Some(b) = slot else { continue };
            let arr = match b.field {
                SampleField::Angle => &mut out.angle_rad,
                SampleField::Rate => &mut out.rate_rad_s,
                SampleField::Tension => &mut out.tension_n,
                SampleField::Torque => &mut out.torque_nm,
            };
            arr[b.cable] = match b.value {
                BadValue::Nan => f64::NAN,
                BadValue::Inf => f64::INFINITY,
                BadValue::Huge => 1e308,
                BadValue::Subnormal => f64::from_bits(1),
                BadValue::Step(d) => arr[b.cable] + d,
            };
            b.left -= 1;
            if b.left == 0 {
                *slot = None;
            }
        }
        if self.wrong_hash_left > 0 {
            self.wrong_hash_left -= 1;
            out.header.config_hash = !self.config_hash;
        }
        out.seal();
        if self.flip_left > 0 {
            self.flip_left -= 1;
            // flip one angle bit after sealing: the CRC no longer matches
            out.angle_rad[0] = f64::from_bits(out.angle_rad[0].to_bits() ^ (1 << 20));
        }
    }
}
