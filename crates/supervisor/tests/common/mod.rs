//! Lockstep plant for the supervisor tests: a point-mass CDPR with elastic unilateral cables,
//! winches (thesis 2.10: I beta_dd = T - C beta_d - r tau), encoder quantisation and rate
//! noise, and a nominal computed-torque controller flying a sinusoidal path. A cable can be
//! cut at a given time (tension 0 from then on). In `Recovery`/`Hold` the plant applies the
//! supervisor's torques, otherwise its own controller's.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use supervisor::exec::{Bounds, distribute, winch_torque};
use supervisor::kin::{CableGeometry, full_mask, ik, length_accel};
use supervisor::{Command, CommandMode, MAX_CABLES, RobotParams, Sample};

/// Loads a shipped robot config into core parameters.
pub fn load(name: &str) -> (RobotParams, Vec<[f64; 3]>, cdpr_model::Robot) {
    let path = format!(
        "{}/../../configs/robots/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let robot = cdpr_model::Robot::from_toml_path(&path).unwrap();
    let (p, s) = supervisor::model::params_from_robot(&robot).unwrap();
    (p, s, robot)
}

/// Nominal path: `p(t) = c + d sin(w t)`.
#[derive(Clone, Copy, Debug)]
pub struct Path {
    /// Centre, m.
    pub c: Vector3<f64>,
    /// Amplitude vector, m.
    pub d: Vector3<f64>,
    /// Angular frequency, rad/s.
    pub w: f64,
}

impl Path {
    /// Reference (p, v, a) at time t.
    pub fn at(&self, t: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let (s, c) = (self.w * t).sin_cos();
        (
            self.c + self.d * s,
            self.d * (self.w * c),
            self.d * (-self.w * self.w * s),
        )
    }
}

/// A path for a robot at peak speed `v_peak` (m/s): amplitude `frac` of the box, direction fixed.
pub fn path_for(robot: &RobotParams, home: &[f64], v_peak: f64) -> Path {
    let mut c = Vector3::zeros();
    for (k, v) in home.iter().enumerate().take(3) {
        c[k] = *v;
    }
    let span = Vector3::from(robot.box_max_in_world_m) - Vector3::from(robot.box_min_in_world_m);
    let mut d = if robot.planar {
        Vector3::new(0.25 * span.x, 0.1 * span.y, 0.0)
    } else {
        Vector3::new(0.2 * span.x, -0.15 * span.y, 0.05 * span.z)
    };
    if robot.planar {
        d.z = 0.0;
    }
    let w = v_peak / d.norm();
    Path { c, d, w }
}

/// Noise and timing of the simulated drive.
#[derive(Clone, Copy, Debug)]
pub struct Noise {
    /// Gaussian rate noise, rad/s.
    pub rate_sigma_rad_s: f64,
    /// Encoder counts per revolution (angle quantisation).
    pub counts_per_rev: f64,
}

/// The lockstep plant.
pub struct Plant {
    pub robot: RobotParams,
    pub p: Vector3<f64>,
    pub v: Vector3<f64>,
    beta: [f64; MAX_CABLES],
    beta_d: [f64; MAX_CABLES],
    torque: [f64; MAX_CABLES],
    pub tension: [f64; MAX_CABLES],
    ea_n: [f64; MAX_CABLES],
    pub broken: u16,
    pub cut_at_s: Option<(usize, f64)>,
    pub t_ns: u64,
    seq: u64,
    pub session: u64,
    rng: ChaCha8Rng,
    pub noise: Noise,
    pub path: Path,
    bounds: Bounds,
    pub min_clearance_m: f64,
    servo_n: [f64; MAX_CABLES],
    servo_on: bool,
}

impl Plant {
    /// Builds the plant at rest at the path start, cables pre-stretched to the static tensions.
    pub fn new(robot: RobotParams, model: &cdpr_model::Robot, path: Path, seed: u64) -> Self {
        let mut ea = [1.0; MAX_CABLES];
        for (i, c) in model.cables().iter().enumerate() {
            ea[i] = c.axial_stiffness_n;
        }
        let counts = f64::from(model.cables()[0].encoder_counts_per_rev);
        let mut pl = Self {
            robot,
            p: path.c,
            v: path.at(0.0).1,
            beta: [0.0; MAX_CABLES],
            beta_d: [0.0; MAX_CABLES],
            torque: [0.0; MAX_CABLES],
            tension: [0.0; MAX_CABLES],
            ea_n: ea,
            broken: 0,
            cut_at_s: None,
            t_ns: 1_000_000_000,
            seq: 0,
            session: 0x5EED_0000 + seed,
            rng: ChaCha8Rng::seed_from_u64(seed),
            noise: Noise {
                rate_sigma_rad_s: 2e-3,
                counts_per_rev: counts,
            },
            path,
            bounds: Bounds::from_robot(&robot, 0.0),
            min_clearance_m: f64::INFINITY,
            servo_n: [0.0; MAX_CABLES],
            servo_on: false,
        };
        // static tensions and drum angles matching the pre-stretched lengths
        let mut g = CableGeometry::default();
        ik(&robot, &pl.p, &mut g);
        let (_, v0, a0) = path.at(0.0);
        let f = (a0 - Vector3::from(robot.gravity_in_world_m_s2)) * robot.mass_kg;
        let mut tau = [0.0; MAX_CABLES];
        distribute(
            &robot,
            &g,
            full_mask(robot.n_cables),
            &pl.bounds,
            &f,
            &mut tau,
        );
        for i in 0..robot.n_cables {
            let c = &robot.cables[i];
            let lu = g.length_m[i] / (1.0 + tau[i] / ea[i]);
            pl.beta[i] = (c.length_at_zero_angle_m - lu) / c.drum_radius_m;
            pl.beta_d[i] = g.unit[i].dot(&v0) / c.drum_radius_m;
        }
        pl
    }

    fn elapsed_s(&self) -> f64 {
        (self.t_ns - 1_000_000_000) as f64 * 1e-9
    }

    /// Nominal computed-torque controller of the drive (task-space PD + distribution + 2.10).
    fn nominal_torques(&self, t: f64) -> [f64; MAX_CABLES] {
        let r = &self.robot;
        let (pr, vr, ar) = self.path.at(t);
        let mut a = ar + (pr - self.p) * 100.0 + (vr - self.v) * 20.0;
        if r.planar {
            a.z = 0.0;
        }
        let f = (a - Vector3::from(r.gravity_in_world_m_s2)) * r.mass_kg;
        let mut g = CableGeometry::default();
        ik(r, &self.p, &mut g);
        let mut tau = [0.0; MAX_CABLES];
        distribute(r, &g, full_mask(r.n_cables), &self.bounds, &f, &mut tau);
        let mut out = [0.0; MAX_CABLES];
        for i in 0..r.n_cables {
            let ldd = length_accel(&g.unit[i], g.length_m[i], &self.v, &a);
            out[i] = winch_torque(r, i, tau[i], ldd, self.beta_d[i]);
        }
        out
    }

    /// Advances one 1 ms cycle (10 substeps) applying `cmd` when the drive follows it, and
    /// returns the sample published at the end of the cycle.
    pub fn step(&mut self, cmd: Option<&Command>) -> Sample {
        let r = self.robot;
        let t = self.elapsed_s();
        if let Some((k, tc)) = self.cut_at_s
            && t >= tc
        {
            self.broken |= 1 << k;
        }
        let mode = cmd.map(|c| c.mode);
        let follow = matches!(mode, Some(CommandMode::Recovery | CommandMode::Hold));
        let brake = matches!(mode, Some(CommandMode::SafeStop));
        let nominal = self.nominal_torques(t);
        let h = 1e-4;
        let mut torque_acc = [0.0; MAX_CABLES];
        for _ in 0..10 {
            let mut f = Vector3::from(r.gravity_in_world_m_s2) * r.mass_kg;
            for i in 0..r.n_cables {
                let c = &r.cables[i];
                let d = Vector3::from(c.anchor_eff_in_world_m) - self.p;
                let l = d.norm();
                let u = d / l;
                let lu = c.length_at_zero_angle_m - c.drum_radius_m * self.beta[i];
                let lu_d = -c.drum_radius_m * self.beta_d[i];
                let l_d = -u.dot(&self.v);
                let k = self.ea_n[i] / lu;
                let tau = if self.broken & (1 << i) != 0 {
                    0.0
                } else {
                    (k * (l - lu) + 0.02 * k * (l_d - lu_d)).max(0.0)
                };
                self.tension[i] = tau;
                f += u * tau;
                let (bdd, torque) = if follow {
                    // ideal tension-servo drive: tension follows the command with a 10 ms lag,
                    // the drum follows the (stretched) cable; the torque follows from 2.10
                    let tc = if self.broken & (1 << i) != 0 {
                        0.0
                    } else {
                        cmd.map_or(0.0, |c| c.tension_n[i])
                    };
                    if !self.servo_on {
                        self.servo_n[i] = tau;
                    }
                    self.servo_n[i] += (tc.max(0.0) - self.servo_n[i]) * h / 0.01;
                    let tau_s = if self.broken & (1 << i) != 0 {
                        0.0
                    } else {
                        self.servo_n[i]
                    };
                    // replace the elastic tension by the servoed one
                    f -= u * tau;
                    f += u * tau_s;
                    self.tension[i] = tau_s;
                    let lu_new = l / (1.0 + tau_s / self.ea_n[i]);
                    let beta_new = (c.length_at_zero_angle_m - lu_new) / c.drum_radius_m;
                    let bd_new = (beta_new - self.beta[i]) / h;
                    let bdd = (bd_new - self.beta_d[i]) / h;
                    let torque = c.winch_inertia_kg_m2 * bdd
                        + c.winch_damping_nm_s_per_rad * bd_new
                        + c.drum_radius_m * tau_s;
                    self.beta_d[i] = bd_new;
                    self.beta[i] = beta_new;
                    torque_acc[i] += torque * 0.1;
                    continue;
                } else if brake {
                    // brakes: the drum decelerates to a stop; the elastic cable carries the load
                    let bdd = ((0.0 - self.beta_d[i]) / 0.002).clamp(-2000.0, 2000.0);
                    let torque = c.winch_inertia_kg_m2 * bdd
                        + c.winch_damping_nm_s_per_rad * self.beta_d[i]
                        + c.drum_radius_m * tau;
                    (bdd, torque)
                } else {
                    let torque = nominal[i];
                    (
                        (torque
                            - c.winch_damping_nm_s_per_rad * self.beta_d[i]
                            - c.drum_radius_m * tau)
                            / c.winch_inertia_kg_m2,
                        torque,
                    )
                };
                torque_acc[i] += torque * 0.1;
                self.beta_d[i] += bdd * h;
                self.beta[i] += self.beta_d[i] * h;
            }
            self.servo_on = follow;
            let mut a = f / r.mass_kg;
            if r.planar {
                a.z = 0.0;
            }
            self.v += a * h;
            self.p += self.v * h;
        }
        self.torque = torque_acc;
        // clearance to the collision box (motion axes)
        for k in 0..r.dof() {
            let c = (self.p[k] - r.box_min_in_world_m[k]).min(r.box_max_in_world_m[k] - self.p[k]);
            self.min_clearance_m = self.min_clearance_m.min(c);
        }
        self.t_ns += 1_000_000;
        self.seq += 1;
        let q = std::f64::consts::TAU / self.noise.counts_per_rev;
        let mut s = Sample {
            session_id: self.session,
            seq: self.seq,
            t_mono_ns: self.t_ns,
            config_hash: r.config_hash,
            n_cables: r.n_cables,
            ..Sample::ZERO
        };
        for i in 0..r.n_cables {
            s.angle_rad[i] = (self.beta[i] / q).round() * q;
            let n: f64 =
                self.rng.random::<f64>() + self.rng.random::<f64>() + self.rng.random::<f64>()
                    - 1.5;
            s.rate_rad_s[i] = self.beta_d[i] + n * 2.0 * self.noise.rate_sigma_rad_s;
            s.torque_nm[i] = self.torque[i];
            s.tension_n[i] = f64::NAN;
        }
        s
    }
}
