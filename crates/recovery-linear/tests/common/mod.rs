//! Closed-loop harness: the planner's tensions become motor torques through
//! the winch model (thesis 2.10 / 6.25: T = I beta_dd + C beta_d + r tau_cmd,
//! beta = (L0 - L)/r, with beta_dd from the planned platform acceleration), and
//! a forward simulator integrates the coupled platform + winch dynamics with
//! unilateral cables (broken or slack cable: tension 0):
//!
//! (M + sum_i I_i/r_i^2 u_i u_i^T) xdd = sum_i u_i (T_i/r_i + I_i q_i/r_i^2 - C_i (u_i.v)/r_i^2) + m g,
//! q_i = (|v|^2 - (u_i.v)^2)/L_i  (from L_dd = -u.xdd + q).
//!
//! Point-mass robots (planar and spatial). RK4, 4 substeps per 1 ms cycle, torque held.
#![allow(
    dead_code,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::needless_range_loop,
    clippy::panic
)]

use cdpr_model::Robot;
use recovery_linear::{LinearRecovery, Phase, PlatformState};

pub struct Plant {
    pub dim: usize,
    pub anchors: Vec<[f64; 3]>,
    pub r: Vec<f64>,
    pub inertia: Vec<f64>,
    pub damping: Vec<f64>,
    pub mass: f64,
    pub g: [f64; 3],
    pub broken: Vec<bool>,
}

impl Plant {
    pub fn new(robot: &Robot, broken: &[usize]) -> Self {
        let m = robot.n_cables();
        let g = robot.gravity_in_world_m_s2();
        Self {
            dim: if robot.motion().is_planar() { 2 } else { 3 },
            anchors: robot
                .cables()
                .iter()
                .map(|c| {
                    [
                        c.anchor_in_world.x,
                        c.anchor_in_world.y,
                        c.anchor_in_world.z,
                    ]
                })
                .collect(),
            r: robot.cables().iter().map(|c| c.drum_radius_m).collect(),
            inertia: robot
                .cables()
                .iter()
                .map(|c| c.winch_inertia_kg_m2)
                .collect(),
            damping: robot
                .cables()
                .iter()
                .map(|c| c.winch_damping_nm_s_per_rad)
                .collect(),
            mass: robot.mass_kg(),
            g: [g.x, g.y, g.z],
            broken: (0..m).map(|i| broken.contains(&i)).collect(),
        }
    }

    fn geom(&self, x: &[f64; 3], i: usize) -> ([f64; 3], f64) {
        let d = [
            self.anchors[i][0] - x[0],
            self.anchors[i][1] - x[1],
            self.anchors[i][2] - x[2],
        ];
        let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        ([d[0] / l, d[1] / l, d[2] / l], l)
    }

    /// Winch feed-forward torques for commanded tensions (the inverse winch model).
    pub fn torques(&self, x: &[f64; 3], v: &[f64; 3], tau_cmd: &[f64]) -> Vec<f64> {
        let mut f = [
            self.mass * self.g[0],
            self.mass * self.g[1],
            self.mass * self.g[2],
        ];
        for i in 0..self.anchors.len() {
            let (u, _) = self.geom(x, i);
            for k in 0..3 {
                f[k] += u[k] * tau_cmd[i];
            }
        }
        let a = [f[0] / self.mass, f[1] / self.mass, f[2] / self.mass];
        let v2 = dot(v, v);
        (0..self.anchors.len())
            .map(|i| {
                let (u, l) = self.geom(x, i);
                let uv = dot(&u, v);
                let q = (v2 - uv * uv) / l;
                let bdd = (dot(&u, &a) - q) / self.r[i];
                let bd = uv / self.r[i];
                self.inertia[i] * bdd + self.damping[i] * bd + self.r[i] * tau_cmd[i]
            })
            .collect()
    }

    /// Accelerations and actual tensions for torques `t` (unilateral cables).
    pub fn accel(&self, x: &[f64; 3], v: &[f64; 3], t: &[f64], tau: &mut [f64]) -> [f64; 3] {
        let m = self.anchors.len();
        let mut taut: Vec<bool> = self.broken.iter().map(|b| !b).collect();
        let v2 = dot(v, v);
        for _ in 0..=m {
            let mut a_mat = [[0.0; 3]; 3];
            let mut rhs = [
                self.mass * self.g[0],
                self.mass * self.g[1],
                self.mass * self.g[2],
            ];
            for k in 0..3 {
                a_mat[k][k] = self.mass;
            }
            for i in 0..m {
                if !taut[i] {
                    continue;
                }
                let (u, l) = self.geom(x, i);
                let uv = dot(&u, v);
                let q = (v2 - uv * uv) / l;
                let (r, ii, c) = (self.r[i], self.inertia[i], self.damping[i]);
                let s = t[i] / r + ii * q / (r * r) - c * uv / (r * r);
                for a in 0..3 {
                    rhs[a] += u[a] * s;
                    for b in 0..3 {
                        a_mat[a][b] += ii / (r * r) * u[a] * u[b];
                    }
                }
            }
            if self.dim == 2 {
                a_mat[2] = [0.0, 0.0, 1.0];
                a_mat[0][2] = 0.0;
                a_mat[1][2] = 0.0;
                rhs[2] = 0.0;
            }
            let acc = solve3(&a_mat, &rhs);
            let mut again = false;
            for i in 0..m {
                tau[i] = 0.0;
                if !taut[i] {
                    continue;
                }
                let (u, l) = self.geom(x, i);
                let uv = dot(&u, v);
                let q = (v2 - uv * uv) / l;
                let bdd = (dot(&u, &acc) - q) / self.r[i];
                let bd = uv / self.r[i];
                tau[i] = (t[i] - self.inertia[i] * bdd - self.damping[i] * bd) / self.r[i];
                if tau[i] < 0.0 {
                    taut[i] = false;
                    again = true;
                }
            }
            if !again {
                return acc;
            }
        }
        [0.0; 3]
    }

    /// RK4 over `dt` with torques held.
    pub fn integrate(&self, x: &mut [f64; 3], v: &mut [f64; 3], t: &[f64], dt: f64) {
        let mut tau = vec![0.0; self.anchors.len()];
        let f = |x: &[f64; 3], v: &[f64; 3], tau: &mut [f64]| (*v, self.accel(x, v, t, tau));
        let add = |a: &[f64; 3], b: &[f64; 3], h: f64| {
            [a[0] + h * b[0], a[1] + h * b[1], a[2] + h * b[2]]
        };
        let (k1x, k1v) = f(x, v, &mut tau);
        let (k2x, k2v) = f(&add(x, &k1x, dt / 2.0), &add(v, &k1v, dt / 2.0), &mut tau);
        let (k3x, k3v) = f(&add(x, &k2x, dt / 2.0), &add(v, &k2v, dt / 2.0), &mut tau);
        let (k4x, k4v) = f(&add(x, &k3x, dt), &add(v, &k3v, dt), &mut tau);
        for k in 0..3 {
            x[k] += dt / 6.0 * (k1x[k] + 2.0 * k2x[k] + 2.0 * k3x[k] + k4x[k]);
            v[k] += dt / 6.0 * (k1v[k] + 2.0 * k2v[k] + 2.0 * k3v[k] + k4v[k]);
        }
    }
}

pub fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn solve3(a: &[[f64; 3]; 3], b: &[f64; 3]) -> [f64; 3] {
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(a);
    let mut out = [0.0; 3];
    for k in 0..3 {
        let mut m = *a;
        for r in 0..3 {
            m[r][k] = b[r];
        }
        out[k] = det(&m) / d;
    }
    out
}

#[derive(Debug, Clone)]
pub struct RunResult {
    /// Time from the failure to the start of the final rest interval (|v| < 1 mm/s), s.
    pub time_to_rest_s: Option<f64>,
    pub peak_tension_n: Vec<f64>,
    pub end_position: [f64; 3],
    pub end_speed: f64,
    pub end_in_residual_ws: bool,
    pub left_box: bool,
    pub samples: usize,
    /// (time at end of connecting path, position, velocity) if a CP happened
    pub cp_end: Option<(f64, [f64; 3], [f64; 3])>,
    pub cp_steps: usize,
    pub straight_steps: usize,
    pub infeasible_steps: usize,
}

/// Runs one recovery from `(x0, v0)` for at most `t_max` s; asserts the tension
/// bounds and the broken cables at exactly zero in every sample.
pub fn run(
    robot: &Robot,
    planner: &mut LinearRecovery,
    broken: &[usize],
    x0: [f64; 3],
    v0: [f64; 3],
    t_max: f64,
) -> RunResult {
    let plant = Plant::new(robot, broken);
    let m = robot.n_cables();
    let dof = robot.dof();
    let dt = planner.settings().cycle_s;
    let (lo, hi) = (
        planner.tension_min_n().to_vec(),
        planner.tension_max_n().to_vec(),
    );
    let (mut x, mut v) = (x0, v0);
    let mut tau = vec![0.0; m];
    let mut peak = vec![0.0_f64; m];
    let bx = robot.collision_box();
    let mut left_box = false;
    let mut rest_since: Option<f64> = None;
    let mut hold_time = 0.0;
    let mut cp_end = None;
    let (mut cp_steps, mut straight_steps, mut infeasible_steps) = (0, 0, 0);
    let mut prev = Phase::ConnectingPath;
    let mut k = 0usize;
    let mut in_ws = false;
    while (k as f64) * dt < t_max {
        let t = k as f64 * dt;
        let st = PlatformState::from_slices(&x[..dof], &v[..dof]).unwrap();
        let phase = planner.step(&st, &mut tau).unwrap();
        in_ws = planner.report().in_residual_workspace;
        for i in 0..m {
            if broken.contains(&i) {
                assert!(
                    tau[i] == 0.0,
                    "broken cable {i} commanded {} at t={t}",
                    tau[i]
                );
            } else {
                assert!(
                    tau[i] >= lo[i] && tau[i] <= hi[i],
                    "cable {i}: {} outside [{}, {}] at t={t}",
                    tau[i],
                    lo[i],
                    hi[i]
                );
            }
            peak[i] = peak[i].max(tau[i]);
        }
        match phase {
            Phase::ConnectingPath => cp_steps += 1,
            Phase::StraightLine => straight_steps += 1,
            Phase::Infeasible => infeasible_steps += 1,
            Phase::Hold => {}
        }
        if prev == Phase::ConnectingPath
            && phase != Phase::ConnectingPath
            && cp_end.is_none()
            && cp_steps > 0
        {
            cp_end = Some((t, x, v));
        }
        prev = phase;
        let speed = dot(&v, &v).sqrt();
        if speed < 1e-3 {
            rest_since.get_or_insert(t);
        } else {
            rest_since = None;
        }
        if phase == Phase::Hold {
            hold_time += dt;
            if hold_time > 1.0 && rest_since.is_some_and(|t0| t - t0 > 1.0) {
                break;
            }
        } else {
            hold_time = 0.0;
        }
        let torques = plant.torques(&x, &v, &tau);
        for _ in 0..4 {
            plant.integrate(&mut x, &mut v, &torques, dt / 4.0);
        }
        if !bx.contains(&x[..dof]) {
            left_box = true;
        }
        k += 1;
    }
    let speed = dot(&v, &v).sqrt();
    RunResult {
        time_to_rest_s: rest_since,
        peak_tension_n: peak,
        end_position: x,
        end_speed: speed,
        end_in_residual_ws: in_ws,
        left_box,
        samples: k,
        cp_end,
        cp_steps,
        straight_steps,
        infeasible_steps,
    }
}

pub fn config(name: &str) -> Robot {
    let path = format!(
        "{}/../../configs/robots/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    Robot::from_toml_path(&path).unwrap()
}
