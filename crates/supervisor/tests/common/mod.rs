//! Closed loop of the supervisor core with `cdpr_model::sim::Simulator` as the plant (rigid-body
//! robots). The plant, the test's nominal controller (computed torque in task space with the
//! kernel's dynamics and tension distribution, winch velocity damping) and the oracles are the
//! test's own: nothing here is built from supervisor code.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(clippy::needless_range_loop, clippy::cast_lossless, clippy::float_cmp)]
#![allow(dead_code)]

use cdpr_model::dynamics::Dynamics;
use cdpr_model::rotation::{apply_twist, twist_between};
use cdpr_model::sim::{SimParams, Simulator, static_drum_force_n};
use cdpr_model::tension::{DistributionStatus, TensionDistributor};
use cdpr_model::winch::{Winch, winches};
use cdpr_model::{MAX_CABLES, MAX_DOF, MotionType, Robot};
use supervisor::{CycleInput, CycleOutput, OperatorRequest, Sample, Supervisor};

/// Robot file of the repository's `configs/robots`.
pub fn robot(name: &str) -> Robot {
    let path = format!("{}/../../configs/robots/{name}", env!("CARGO_MANIFEST_DIR"));
    Robot::from_toml_path(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The flight reference: from the home pose, a translation and a rotation with zero start
/// velocity (`1 - cos` profiles), amplitudes scaled to the collision box.
pub struct Flight {
    motion: MotionType,
    home: [f64; MAX_DOF],
    amp: [f64; MAX_DOF],
    freq: [f64; MAX_DOF],
}

impl Flight {
    pub fn new(robot: &Robot, start: &[f64; MAX_DOF], scale: f64) -> Self {
        let motion = robot.motion();
        let home = *start;
        let b = robot.collision_box();
        let mut amp = [0.0; MAX_DOF];
        let mut freq = [0.0; MAX_DOF];
        let pd = motion.point_dim();
        for k in 0..pd {
            amp[k] = scale * 0.12 * (b.max_in_world[k] - b.min_in_world[k]);
            freq[k] = 2.0 + 0.37 * k as f64;
        }
        for k in pd..robot.dof() {
            // rotations relatively larger than translations (at most 0.15 rad)
            amp[k] = (3.0 * scale * 0.12).min(0.15);
            freq[k] = 1.7 + 0.41 * (k - pd) as f64;
        }
        Self {
            motion,
            home,
            amp,
            freq,
        }
    }

    /// Pose at `t`, s.
    pub fn pose(&self, t: f64) -> [f64; MAX_DOF] {
        let mut x = self.home;
        let mut d = [0.0; MAX_DOF];
        for k in 0..self.motion.dof() {
            d[k] = self.amp[k] * (1.0 - (self.freq[k] * t).cos());
        }
        // positions add; the rotation vector offset composes on the home orientation
        let dof = self.motion.dof();
        let mut out = [0.0; MAX_DOF];
        apply_twist(self.motion, &x[..dof], &d[..dof], &mut out[..dof]);
        x[..dof].copy_from_slice(&out[..dof]);
        x
    }

    /// Pose, twist (world angular velocity) and twist derivative at `t`, by central
    /// differences of [`Flight::pose`].
    pub fn sample(&self, t: f64) -> ([f64; MAX_DOF], [f64; MAX_DOF], [f64; MAX_DOF]) {
        let h = 1e-4;
        let dof = self.motion.dof();
        let tw = |a: f64, b: f64| {
            let mut d = [0.0; MAX_DOF];
            twist_between(
                self.motion,
                &self.pose(a)[..dof],
                &self.pose(b)[..dof],
                &mut d[..dof],
            );
            for v in d.iter_mut() {
                *v /= b - a;
            }
            d
        };
        let xi = tw(t - h, t + h);
        let (xa, xb) = (tw(t - 2.0 * h, t), tw(t, t + 2.0 * h));
        let mut xd = [0.0; MAX_DOF];
        for k in 0..dof {
            xd[k] = (xb[k] - xa[k]) / (2.0 * h);
        }
        (self.pose(t), xi, xd)
    }
}

/// The test's nominal drive controller: `xi_dot = xi_dot_ref + kp e + kd (xi_ref - xi)`, the
/// cable wrench `M xi_dot - (w_ext - c)`, the tension distribution within the robot's limits,
/// and the winch equation with the cable's drum-side force plus winch velocity damping.
pub struct Nominal {
    motion: MotionType,
    dof: usize,
    m: usize,
    dynamics: Dynamics,
    dist: TensionDistributor,
    winch: [Winch; MAX_CABLES],
    ea: [f64; MAX_CABLES],
    kw: [f64; MAX_CABLES],
    lo: [f64; MAX_CABLES],
    hi: [f64; MAX_CABLES],
    kp: f64,
    kd: f64,
}

impl Nominal {
    pub fn new(robot: &Robot) -> Self {
        let m = robot.n_cables();
        let mut ea = [0.0; MAX_CABLES];
        let mut kw = [0.0; MAX_CABLES];
        let mut lo = [0.0; MAX_CABLES];
        let mut hi = [0.0; MAX_CABLES];
        let mut ik = cdpr_model::kinematics::Kinematics::new(robot);
        ik.update(robot.home_pose()).unwrap();
        for (i, c) in robot.cables().iter().enumerate() {
            ea[i] = c.axial_stiffness_n;
            let l = ik.lengths_m()[i];
            let k_rot = c.axial_stiffness_n / l * c.drum_radius_m * c.drum_radius_m;
            kw[i] = 1.4 * (k_rot * c.winch_inertia_kg_m2).sqrt();
            lo[i] = c.tension_min_n;
            hi[i] = c.tension_max_n;
        }
        let w = 2.0 * std::f64::consts::PI * 2.0;
        Self {
            motion: robot.motion(),
            dof: robot.dof(),
            m,
            dynamics: Dynamics::new(robot),
            dist: TensionDistributor::new(robot.dof(), m).unwrap(),
            winch: winches(robot),
            ea,
            kw,
            lo,
            hi,
            kp: w * w,
            kd: 2.0 * w,
        }
    }

    /// Tensions at rest at pose `x` (gravity only), within the limits.
    pub fn static_tensions(&mut self, robot: &Robot, x: &[f64; MAX_DOF]) -> [f64; MAX_CABLES] {
        let (n, m) = (self.dof, self.m);
        self.dynamics.update(&x[..n], &[0.0; MAX_DOF][..n]).unwrap();
        let g = robot.gravity_in_world_m_s2() * robot.mass_kg();
        let mut w = [0.0; MAX_DOF];
        for k in 0..self.motion.point_dim() {
            w[k] = -g[k];
        }
        let mut tau = [0.0; MAX_CABLES];
        let r = self
            .dist
            .distribute_slice(
                self.dynamics.kinematics().structure_slice(),
                &self.lo[..m],
                &self.hi[..m],
                &w[..n],
                u16::MAX,
                &mut tau[..m],
            )
            .unwrap();
        assert_eq!(r.status, DistributionStatus::Feasible, "static start");
        tau
    }

    /// Motor torques for the reference `(xr, xir, xidr)` at the true state `(x, xi)`.
    #[allow(clippy::too_many_arguments)]
    pub fn torques(
        &mut self,
        x: &[f64; MAX_DOF],
        xi: &[f64; MAX_DOF],
        xr: &[f64; MAX_DOF],
        xir: &[f64; MAX_DOF],
        xidr: &[f64; MAX_DOF],
        beta_rate: &[f64],
    ) -> [f64; MAX_CABLES] {
        let (n, m) = (self.dof, self.m);
        let mut e = [0.0; MAX_DOF];
        twist_between(self.motion, &x[..n], &xr[..n], &mut e[..n]);
        let mut xd = [0.0; MAX_DOF];
        for k in 0..n {
            xd[k] = xidr[k] + self.kp * e[k] + self.kd * (xir[k] - xi[k]);
        }
        self.dynamics.update(&x[..n], &xi[..n]).unwrap();
        let mut mm = [[0.0; MAX_DOF]; MAX_DOF];
        self.dynamics.mass_matrix(&mut mm);
        let mut bias = [0.0; MAX_DOF];
        self.dynamics.bias_wrench(&xi[..n], &mut bias[..n]);
        let mut w = [0.0; MAX_DOF];
        for p in 0..n {
            w[p] = (0..n).map(|q| mm[p][q] * xd[q]).sum::<f64>() - bias[p];
        }
        let mut tau = [0.0; MAX_CABLES];
        let _ = self.dist.distribute_slice(
            self.dynamics.kinematics().structure_slice(),
            &self.lo[..m],
            &self.hi[..m],
            &w[..n],
            u16::MAX,
            &mut tau[..m],
        );
        let jac = self.dynamics.jacobian();
        let mut bd = [0.0; MAX_CABLES];
        let mut bdd = [0.0; MAX_CABLES];
        jac.pulley_rates(&xir[..n], &mut bd[..m]).unwrap();
        jac.pulley_accelerations(&xi[..n], &xd[..n], &mut bdd[..m])
            .unwrap();
        let mut t = [0.0; MAX_CABLES];
        for i in 0..m {
            let tt = tau[i].clamp(self.lo[i], self.hi[i]);
            let f = static_drum_force_n(tt, self.ea[i]);
            t[i] = self.winch[i].motor_torque_nm(f, beta_rate[i], bdd[i])
                + self.kw[i] * (bd[i] - beta_rate[i]);
        }
        t
    }
}

/// What one closed-loop flight observed.
#[derive(Debug, Default)]
pub struct FlightLog {
    /// Cycle of the cut (the plant cut the cable after that cycle's step).
    pub cut_cycle: usize,
    /// First cycle with a break declared, and the cable named.
    pub detected: Option<(usize, usize)>,
    /// Breaks declared before the cut (false alarms).
    pub early_breaks: usize,
    /// Every break declared: (cycle, cable).
    pub breaks: Vec<(usize, usize)>,
    /// Largest violation of the degraded bounds by a healthy cable's commanded tension, N
    /// (<= 0: inside), over the cycles after the detection.
    pub worst_bound_violation_n: f64,
    /// Smallest distance of a commanded healthy tension to its degraded bounds, N.
    pub min_tension_margin_n: f64,
    /// Largest distance of the true position outside the collision box over the flight, m.
    pub worst_box_violation_m: f64,
    /// First cycle in `Hold`.
    pub hold_cycle: Option<usize>,
    /// True speed and angular rate at the end, m/s and rad/s.
    pub end_speed_m_s: f64,
    pub end_rate_rad_s: f64,
    /// Mode, plan kind name, selection and alarm at the end.
    pub end: Option<CycleOutput>,
    /// Selection of the break cycle.
    pub selection: Option<supervisor::output::Selection>,
    /// Wrench clamps counted by the core.
    pub wrench_clamps: u64,
    /// SafeStop seen.
    pub safe_stop: bool,
    /// Largest violation of the degraded bounds by a tension the core commands non-zero
    /// (the cables it treats as healthy) on an applied command (not Monitor), N.
    pub core_bound_violation_n: f64,
    /// Largest true speed and angular rate before the cut, m/s and rad/s.
    pub max_speed_before_cut_m_s: f64,
    pub max_rate_before_cut_rad_s: f64,
    /// Plan kinds and modes seen (names), for coverage checks.
    pub plan_kinds: Vec<&'static str>,
    pub modes: Vec<&'static str>,
    /// A cycle raised the alarm after the break was declared.
    pub alarm_after_break: bool,
    /// Cycles in `Monitor` before the cut, and those of them with the alarm raised (the
    /// readiness monitor's warning: a cut of some cable would not be recoverable).
    pub monitor_cycles_before_cut: usize,
    pub alarm_cycles_before_cut: usize,
}

/// Runs a flight: nominal controller until the cut of `cut` at `t_cut_s` (none: no cut), the
/// guard's torques from the first non-Monitor command on, `t_end_s` in total. `on_step` sees
/// every cycle's output (for extra checks); `step` wraps the core's step (e.g. to count
/// allocations).
#[allow(clippy::too_many_arguments)]
pub fn fly(
    robot: &Robot,
    sup: &mut Supervisor,
    start: Option<[f64; MAX_DOF]>,
    scale: f64,
    cut: Option<usize>,
    t_cut_s: f64,
    t_end_s: f64,
    step: impl FnMut(&mut Supervisor, &CycleInput, u64, &mut CycleOutput),
) -> FlightLog {
    fly_cuts(robot, sup, start, scale, cut, t_cut_s, None, t_end_s, step)
}

/// [`fly`] with a second cut: cable `second.0` at `second.1` s (after the first).
#[allow(clippy::too_many_arguments)]
pub fn fly_cuts(
    robot: &Robot,
    sup: &mut Supervisor,
    start: Option<[f64; MAX_DOF]>,
    scale: f64,
    cut: Option<usize>,
    t_cut_s: f64,
    second: Option<(usize, f64)>,
    t_end_s: f64,
    mut step: impl FnMut(&mut Supervisor, &CycleInput, u64, &mut CycleOutput),
) -> FlightLog {
    let n = robot.dof();
    let m = robot.n_cables();
    let motion = robot.motion();
    let mut x0 = [0.0; MAX_DOF];
    x0[..n].copy_from_slice(robot.home_pose());
    if let Some(s) = start {
        x0 = s;
    }
    let flight = Flight::new(robot, &x0, scale);
    let mut nominal = Nominal::new(robot);
    let tau0 = nominal.static_tensions(robot, &x0);
    let period = 1e-3;
    let sub = 12;
    let mut sim = Simulator::new(
        robot,
        &x0[..n],
        &[0.0; MAX_DOF][..n],
        &tau0[..m],
        SimParams {
            dt_s: period / sub as f64,
            ..SimParams::default()
        },
    )
    .unwrap();
    let margin = supervisor::SupervisorConfig::default().degraded_margin;
    let mut lo = [0.0; MAX_CABLES];
    let mut hi = [0.0; MAX_CABLES];
    for (i, c) in robot.cables().iter().enumerate() {
        lo[i] = c.tension_min_n;
        hi[i] = c.tension_max_n - margin * (c.tension_max_n - c.tension_min_n);
    }
    // the encoders read zero at the home pose (`beta = (L_home - L) / r`): offset the plant's
    // drum angles (zero at the start pose) accordingly
    let mut angle_offset = [0.0; MAX_CABLES];
    {
        let mut ik = cdpr_model::kinematics::Kinematics::new(robot);
        ik.update(robot.home_pose()).unwrap();
        for (i, c) in robot.cables().iter().enumerate() {
            angle_offset[i] = (ik.lengths_m()[i] - sim.initial_lengths_m()[i]) / c.drum_radius_m;
        }
    }
    let bx = robot.collision_box();
    let cycles = (t_end_s / period).round() as usize;
    let cut_cycle = (t_cut_s / period).round() as usize;
    let mut log = FlightLog {
        cut_cycle,
        min_tension_margin_n: f64::INFINITY,
        worst_bound_violation_n: f64::NEG_INFINITY,
        core_bound_violation_n: f64::NEG_INFINITY,
        ..FlightLog::default()
    };
    let mut out = CycleOutput::default();
    let mut follow = false;
    for k in 0..cycles {
        let t = k as f64 * period;
        let mut s = Sample::ZERO;
        s.session_id = 7;
        s.seq = k as u64 + 1;
        s.t_mono_ns = (k as u64 + 1) * 1_000_000;
        s.config_hash = robot.config_hash();
        s.n_cables = m;
        for i in 0..m {
            s.angle_rad[i] = sim.winch_angles_rad()[i] + angle_offset[i];
        }
        s.rate_rad_s[..m].copy_from_slice(&sim.winch_rates_rad_s()[..m]);
        s.torque_nm[..m].copy_from_slice(&sim.torques_nm()[..m]);
        let mut input = CycleInput::with_sample(s);
        if sup.mode() == supervisor::Mode::Disarmed && k > 2 && !follow {
            input.request = OperatorRequest::Arm;
        }
        step(sup, &input, s.t_mono_ns, &mut out);
        if let Some(j) = out.events.break_detected {
            log.breaks.push((k, j));
            if k < cut_cycle || cut.is_none() {
                log.early_breaks += 1;
            } else if log.detected.is_none() {
                log.detected = Some((k, j));
                log.selection = Some(out.events.selection);
            }
        }
        if out.status.mode == supervisor::Mode::SafeStop {
            log.safe_stop = true;
        }
        if matches!(out.status.mode, supervisor::Mode::Hold(_)) && log.hold_cycle.is_none() {
            log.hold_cycle = Some(k);
        }
        if out.command.mode != supervisor::CommandMode::Monitor {
            follow = true;
            for i in 0..m {
                let tq = out.command.tension_n[i];
                if tq != 0.0 {
                    let v = (lo[i] - tq).max(tq - hi[i]);
                    log.core_bound_violation_n = log.core_bound_violation_n.max(v);
                }
            }
        }
        let kind = out.status.plan_kind.name();
        if !log.plan_kinds.contains(&kind) {
            log.plan_kinds.push(kind);
        }
        let mode = out.status.mode.name();
        if !log.modes.contains(&mode) {
            log.modes.push(mode);
        }
        if log.detected.is_some() && out.status.alarm {
            log.alarm_after_break = true;
        }
        if k < cut_cycle && out.status.mode == supervisor::Mode::Monitor {
            log.monitor_cycles_before_cut += 1;
            if out.status.alarm {
                log.alarm_cycles_before_cut += 1;
            }
        }
        let mut x = [0.0; MAX_DOF];
        let mut xi = [0.0; MAX_DOF];
        sim.pose(&mut x[..n]).unwrap();
        sim.twist(&mut xi[..n]).unwrap();
        if k < cut_cycle {
            let pd = motion.point_dim();
            let sp = xi[..pd].iter().map(|v| v * v).sum::<f64>().sqrt();
            let wr = xi[pd..n].iter().map(|v| v * v).sum::<f64>().sqrt();
            log.max_speed_before_cut_m_s = log.max_speed_before_cut_m_s.max(sp);
            log.max_rate_before_cut_rad_s = log.max_rate_before_cut_rad_s.max(wr);
        }
        if log.detected.is_some() {
            for i in 0..m {
                if Some(i) == cut {
                    continue;
                }
                let tq = out.command.tension_n[i];
                let v = (lo[i] - tq).max(tq - hi[i]);
                log.worst_bound_violation_n = log.worst_bound_violation_n.max(v);
                log.min_tension_margin_n = log.min_tension_margin_n.min(-v);
            }
        }
        let torque = if follow {
            out.command.torque_nm
        } else {
            let (xr, xir, xidr) = flight.sample(t + period);
            nominal.torques(&x, &xi, &xr, &xir, &xidr, sim.winch_rates_rad_s())
        };
        sim.set_torques(&torque[..m]).unwrap();
        sim.run_steps(sub);
        if Some(k) == cut.map(|_| cut_cycle)
            && let Some(i) = cut
        {
            sim.cut_cable(i).unwrap();
        }
        if let Some((i, t2)) = second
            && k == (t2 / period).round() as usize
        {
            sim.cut_cable(i).unwrap();
        }
        sim.pose(&mut x[..n]).unwrap();
        let pd = motion.point_dim();
        for d in 0..pd {
            let v = (bx.min_in_world[d] - x[d]).max(x[d] - bx.max_in_world[d]);
            log.worst_box_violation_m = log.worst_box_violation_m.max(v);
        }
    }
    let mut xi = [0.0; MAX_DOF];
    sim.twist(&mut xi[..n]).unwrap();
    let pd = motion.point_dim();
    log.end_speed_m_s = xi[..pd].iter().map(|v| v * v).sum::<f64>().sqrt();
    log.end_rate_rad_s = xi[pd..n].iter().map(|v| v * v).sum::<f64>().sqrt();
    log.wrench_clamps = out.counters.wrench_clamps;
    log.end = Some(out);
    log
}

/// The test's oracle of a statically feasible pose with the cable `cut` removed: over a grid of
/// positions in the collision box leaving room for a flight of `scale` (home orientation), the pose whose tension distribution
/// of the weight over the other cables (the kernel's distributor, robot limits with the upper
/// bound lowered by `margin` of the range) stays farthest from the bounds. Also returns that
/// distance, N.
pub fn holdable_pose(robot: &Robot, cut: usize, margin: f64, scale: f64) -> ([f64; MAX_DOF], f64) {
    let room = 2.0 * 0.12 * scale;
    let n = robot.dof();
    let m = robot.n_cables();
    let mut ik = cdpr_model::kinematics::Kinematics::new(robot);
    let mut dist = TensionDistributor::new(n, m).unwrap();
    let (mut lo, mut hi) = ([0.0; MAX_CABLES], [0.0; MAX_CABLES]);
    for (i, c) in robot.cables().iter().enumerate() {
        lo[i] = c.tension_min_n;
        hi[i] = c.tension_max_n - margin * (c.tension_max_n - c.tension_min_n);
    }
    let g = robot.gravity_in_world_m_s2() * robot.mass_kg();
    let mut w = [0.0; MAX_DOF];
    let pd = robot.motion().point_dim();
    for k in 0..pd {
        w[k] = -g[k];
    }
    let b = robot.collision_box();
    let mut best = ([0.0; MAX_DOF], f64::NEG_INFINITY);
    let steps = 8;
    let mut idx = [0usize; 3];
    loop {
        let mut x = [0.0; MAX_DOF];
        x[..n].copy_from_slice(robot.home_pose());
        for k in 0..pd {
            let f = (idx[k] as f64 + 0.5) / steps as f64;
            x[k] = b.min_in_world[k] + f * (b.max_in_world[k] - b.min_in_world[k]);
        }
        // room for the flight's excursion (`+ 2 amplitude` per axis, see `Flight`)
        let fits = (0..pd).all(|k| {
            x[k] + (room + 0.01) * (b.max_in_world[k] - b.min_in_world[k]) <= b.max_in_world[k]
        });
        if fits && ik.update(&x[..n]).is_ok() {
            let mut tau = [0.0; MAX_CABLES];
            let active = !(1u16 << cut) & ((1u16 << m) - 1);
            if let Ok(r) = dist.distribute_slice(
                ik.structure_slice(),
                &lo[..m],
                &hi[..m],
                &w[..n],
                active,
                &mut tau[..m],
            ) && r.status == DistributionStatus::Feasible
            {
                let d = (0..m)
                    .filter(|i| *i != cut)
                    .map(|i| (tau[i] - lo[i]).min(hi[i] - tau[i]))
                    .fold(f64::INFINITY, f64::min);
                if d > best.1 {
                    best = (x, d);
                }
            }
        }
        let mut k = 0;
        loop {
            idx[k] += 1;
            if idx[k] < steps {
                break;
            }
            idx[k] = 0;
            k += 1;
            if k == pd {
                return best;
            }
        }
    }
}
