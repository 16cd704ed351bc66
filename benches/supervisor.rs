//! Criterion benches of the whole supervisor cycle without IPC (`Supervisor::step`):
//! nominal flight (validate + estimate + leave-one-out detection + readiness + execution)
//! and the break cycle including recovery planning (ellipse for the stadium camera, the linear
//! strategy of `recovery-linear` for the planar square: selection plus its first per-cycle
//! step), on the shipped robot configs with seeded samples.
//! Rigid bodies (issue 15) in the same group: the 6-DOF, 8-cable `ipanema_2` (and the
//! 20-3000 N `ipanema_8`) on a flight that translates and rotates; the samples come from
//! `cdpr-model`'s kinematics and dynamics as the plant (encoder angles of the rigid pose,
//! rates through the Jacobian, motor torques of the tensions the motion needs, winch inertia
//! included); the break cycle is the one that declares a slack cable 0 and selects the
//! rigid brake-and-hold recovery.
//! Baseline in the same run: one bare FK least-squares solve (cdpr-model's LM, warm-started
//! as the core's per-cycle estimate).
#![allow(
    clippy::needless_range_loop,
    clippy::unwrap_used,
    clippy::expect_used,
    missing_docs
)]

use std::hint::black_box;
use std::time::Duration;

use cdpr_model::MAX_DOF;
use cdpr_model::dynamics::Dynamics;
use cdpr_model::fk::{LmOptions, LmSolver};
use cdpr_model::kinematics::Kinematics;
use cdpr_model::tension::distribute_tensions_over;
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use supervisor::kin::full_mask;
use supervisor::{
    CycleInput, CycleOutput, Mode, OperatorRequest, PlanKind, RecoveryPlanners, RobotParams,
    Sample, Supervisor, SupervisorConfig,
};

struct Gen {
    p: RobotParams,
    model: cdpr_model::Robot,
    kin: Kinematics,
    c: Vector3<f64>,
    d: Vector3<f64>,
    w: f64,
    rng: ChaCha8Rng,
    seq: u64,
}

impl Gen {
    /// A kinematically consistent sample at cycle `k` on `p(t) = c + d sin(w t)`; cable
    /// `slack` (if any) carries no tension (its motor torque only accelerates the drum).
    fn sample(&mut self, k: u64, slack: Option<usize>) -> Sample {
        let t = k as f64 * 1e-3;
        let (s, co) = (self.w * t).sin_cos();
        let p = self.c + self.d * s;
        let v = self.d * (self.w * co);
        let dof = self.model.dof();
        let m = self.p.n_cables;
        self.kin.update(&p.as_slice()[..dof]).unwrap();
        let f = -Vector3::from(self.p.gravity_in_world_m_s2) * self.p.mass_kg;
        let mut tau = [0.0; 12];
        distribute_tensions_over(
            &self.model,
            &self.kin,
            &f.as_slice()[..dof],
            full_mask(m),
            &mut tau[..m],
        )
        .unwrap();
        self.seq += 1;
        let mut out = Sample {
            session_id: 9,
            seq: self.seq,
            t_mono_ns: 1_000_000_000 + k * 1_000_000,
            config_hash: self.p.config_hash,
            n_cables: self.p.n_cables,
            ..Sample::ZERO
        };
        for i in 0..self.p.n_cables {
            let c = &self.p.cables[i];
            out.angle_rad[i] =
                (c.length_at_zero_angle_m - self.kin.lengths_m()[i]) / c.drum_radius_m;
            out.rate_rad_s[i] = self.kin.unit_vectors()[i].dot(&v) / c.drum_radius_m
                + 1e-3 * (self.rng.random::<f64>() - 0.5);
            let t_i = if slack == Some(i) { 0.0 } else { tau[i] };
            out.torque_nm[i] =
                c.winch_damping_nm_s_per_rad * out.rate_rad_s[i] + c.drum_radius_m * t_i;
        }
        out
    }
}

/// A stream of seeded samples for the bench.
trait SampleGen {
    /// The sample of cycle `k`; cable `slack` (if any) carries no tension.
    fn sample(&mut self, k: u64, slack: Option<usize>) -> Sample;
    /// Cable lengths of the sample (the encoder angles read back), m.
    fn lengths(&self, s: &Sample, out: &mut [f64]);
    /// Pose of cycle `k` (length dof): the FK baseline's warm start.
    fn pose_at(&self, k: u64, out: &mut [f64]);
    fn dof(&self) -> usize;
    fn n_cables(&self) -> usize;
    fn model(&self) -> &cdpr_model::Robot;
}

impl SampleGen for Gen {
    fn sample(&mut self, k: u64, slack: Option<usize>) -> Sample {
        Gen::sample(self, k, slack)
    }
    fn lengths(&self, s: &Sample, out: &mut [f64]) {
        for i in 0..self.p.n_cables {
            let cp = &self.p.cables[i];
            out[i] = cp.length_at_zero_angle_m - cp.drum_radius_m * s.angle_rad[i];
        }
    }
    fn pose_at(&self, _k: u64, out: &mut [f64]) {
        // the point-mass rows warm-start from the centre of the flight (as measured since
        // session 2)
        let dof = self.model.dof();
        out.copy_from_slice(&self.c.as_slice()[..dof]);
    }
    fn dof(&self) -> usize {
        self.model.dof()
    }
    fn n_cables(&self) -> usize {
        self.p.n_cables
    }
    fn model(&self) -> &cdpr_model::Robot {
        &self.model
    }
}

/// Rigid-body flight `p(t) = c + d sin(w t)`, rotation vector `theta(t) = a sin(w t)` (one
/// fixed axis, so `omega = a w cos(w t)` in world), from the identity home orientation.
struct RigidGen {
    p: RobotParams,
    model: cdpr_model::Robot,
    dynm: Dynamics,
    c: Vector3<f64>,
    d: Vector3<f64>,
    a: Vector3<f64>,
    w: f64,
    rng: ChaCha8Rng,
    seq: u64,
}

impl RigidGen {
    fn state(&self, k: u64) -> ([f64; 6], [f64; 6], [f64; 6]) {
        let t = k as f64 * 1e-3;
        let (s, co) = (self.w * t).sin_cos();
        let w2 = self.w * self.w;
        let (mut x, mut xi, mut xd) = ([0.0; 6], [0.0; 6], [0.0; 6]);
        for j in 0..3 {
            x[j] = self.c[j] + self.d[j] * s;
            x[3 + j] = self.a[j] * s;
            xi[j] = self.d[j] * self.w * co;
            xi[3 + j] = self.a[j] * self.w * co;
            xd[j] = -self.d[j] * w2 * s;
            xd[3 + j] = -self.a[j] * w2 * s;
        }
        (x, xi, xd)
    }
}

impl SampleGen for RigidGen {
    /// Encoder angles of the rigid pose, rates `J xi` (+ 1e-3 rad/s noise), torques
    /// `i beta_dd + c beta_dot + r tau` of bounded tensions `tau` that make the motion
    /// (`S tau = M xi_dot + c(xi) - w_ext`, the model's tension distribution).
    fn sample(&mut self, k: u64, slack: Option<usize>) -> Sample {
        let (x, xi, xd) = self.state(k);
        let m = self.p.n_cables;
        self.dynm.update(&x, &xi).unwrap();
        let mut mm = [[0.0; MAX_DOF]; MAX_DOF];
        self.dynm.mass_matrix(&mut mm);
        let mut bias = [0.0; 6];
        self.dynm.bias_wrench(&xi, &mut bias);
        let mut wr = [0.0; 6];
        for r in 0..6 {
            wr[r] = (0..6).map(|q| mm[r][q] * xd[q]).sum::<f64>() - bias[r];
        }
        let mut tau = [0.0; 12];
        let st = distribute_tensions_over(
            &self.model,
            self.dynm.kinematics(),
            &wr,
            full_mask(m),
            &mut tau[..m],
        )
        .unwrap();
        assert_eq!(
            st,
            cdpr_model::tension::DistributionStatus::Feasible,
            "{}: the bench flight needs infeasible tensions at cycle {k}",
            self.model.name()
        );
        if let Some(i) = slack {
            tau[i] = 0.0;
        }
        let mut torque = [0.0; 12];
        self.dynm
            .motor_torques(&xi, &xd, &tau[..m], &mut torque[..m])
            .unwrap();
        let mut rates = [0.0; 12];
        self.dynm
            .jacobian()
            .pulley_rates(&xi, &mut rates[..m])
            .unwrap();
        self.seq += 1;
        let mut out = Sample {
            session_id: 9,
            seq: self.seq,
            t_mono_ns: 1_000_000_000 + k * 1_000_000,
            config_hash: self.p.config_hash,
            n_cables: self.p.n_cables,
            ..Sample::ZERO
        };
        let lengths = self.dynm.kinematics().lengths_m();
        for i in 0..m {
            let c = &self.p.cables[i];
            out.angle_rad[i] = (c.length_at_zero_angle_m - lengths[i]) / c.drum_radius_m;
            out.rate_rad_s[i] = rates[i] + 1e-3 * (self.rng.random::<f64>() - 0.5);
            out.torque_nm[i] = torque[i];
        }
        out
    }
    fn lengths(&self, s: &Sample, out: &mut [f64]) {
        for i in 0..self.p.n_cables {
            let cp = &self.p.cables[i];
            out[i] = cp.length_at_zero_angle_m - cp.drum_radius_m * s.angle_rad[i];
        }
    }
    fn pose_at(&self, k: u64, out: &mut [f64]) {
        out.copy_from_slice(&self.state(k).0);
    }
    fn dof(&self) -> usize {
        6
    }
    fn n_cables(&self) -> usize {
        self.p.n_cables
    }
    fn model(&self) -> &cdpr_model::Robot {
        &self.model
    }
}

fn setup(name: &str) -> (Supervisor, Box<dyn SampleGen>, u64) {
    let path = format!("{}/configs/robots/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let robot = cdpr_model::Robot::from_toml_path(path).unwrap();
    let (p, safe) = supervisor::model::params_from_robot(&robot).unwrap();
    let mut sup = Supervisor::new(
        &robot,
        SupervisorConfig::default(),
        &safe,
        RecoveryPlanners::from_robot(&robot),
    )
    .unwrap();
    let mut c = Vector3::zeros();
    for (k, v) in robot.home_pose().iter().take(3).enumerate() {
        c[k] = *v;
    }
    let span = Vector3::from(p.box_max_in_world_m) - Vector3::from(p.box_min_in_world_m);
    let mut g: Box<dyn SampleGen> = if p.is_rigid() {
        assert!(
            robot.home_pose()[3..].iter().all(|v| *v == 0.0),
            "{name}: the rigid flight starts from the identity orientation"
        );
        // the same flight on both 6-DOF robots: amplitude 0.33 m, peak speed 0.8 m/s, 1.9
        // m/s^2; rotation up to 0.29 rad (17 deg) about one oblique axis, 0.7 rad/s (printed).
        // `ipanema_8` attaches its cables at the platform corners, radially: it has no yaw
        // moment at home and its flight rotates about x and y only (0.21 rad, 0.51 rad/s).
        let d = Vector3::new(0.24, 0.18, 0.14);
        let a = if name == "ipanema_8" {
            Vector3::new(0.15, -0.15, 0.0)
        } else {
            Vector3::new(0.15, -0.15, 0.2)
        };
        let w = 0.8 / d.norm();
        println!(
            "{name}: flight amplitude {:.3} m, {:.3} rad; peaks {:.2} m/s, {:.2} m/s^2, {:.2} rad/s",
            d.norm(),
            a.norm(),
            d.norm() * w,
            d.norm() * w * w,
            a.norm() * w
        );
        Box::new(RigidGen {
            p,
            dynm: Dynamics::new(&robot),
            model: robot.clone(),
            c,
            d,
            a,
            w,
            rng: ChaCha8Rng::seed_from_u64(7),
            seq: 0,
        })
    } else {
        let d = if p.planar {
            Vector3::new(0.2 * span.x, 0.1 * span.y, 0.0)
        } else {
            Vector3::new(0.1 * span.x, -0.1 * span.y, 0.0)
        };
        let w = 1.0 / d.norm();
        Box::new(Gen {
            p,
            kin: Kinematics::new(&robot),
            model: robot.clone(),
            c,
            d,
            w,
            rng: ChaCha8Rng::seed_from_u64(7),
            seq: 0,
        })
    };
    let mut out = CycleOutput::default();
    let mut k = 0;
    for _ in 0..300 {
        let mut input = CycleInput::with_sample(g.sample(k, None));
        if k == 5 {
            input.request = OperatorRequest::Arm;
        }
        sup.step(&input, 1_000_000_000 + k * 1_000_000 + 100_000, &mut out);
        k += 1;
    }
    assert_eq!(
        sup.mode(),
        Mode::Monitor,
        "{name}: not in Monitor after arming"
    );
    (sup, g, k)
}

/// Slack samples of cable 0 needed before the one that declares the break (bound).
const MAX_SLACK_SAMPLES: u64 = 20;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("supervisor");
    group
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1))
        .sample_size(30);
    for name in [
        "stadium_camera",
        "planar_square_4",
        "ipanema_2",
        "ipanema_8",
    ] {
        let (sup, mut g, k0) = setup(name);
        // baseline: one FK least-squares solve
        let s = g.sample(k0, None);
        let mut lengths = [0.0; 12];
        let dof = g.dof();
        let m = g.n_cables();
        g.lengths(&s, &mut lengths[..m]);
        let mut x0 = [0.0; 6];
        g.pose_at(k0 - 1, &mut x0[..dof]);
        // the core's per-cycle options (kin.rs: WARM_ITERATIONS, WARM_INITIAL_LAMBDA) and
        // its pose-only solve
        let mut lm = LmSolver::with_options(
            g.model(),
            LmOptions {
                max_iterations: 4,
                step_tolerance: 1e-10,
                initial_lambda: 1e-6,
                ..LmOptions::default()
            },
        );
        let mut x = [0.0; 6];
        group.bench_function(format!("{name}/baseline_fk_ls"), |b| {
            b.iter(|| {
                black_box(lm.solve_pose_only(
                    black_box(&lengths[..m]),
                    full_mask(m),
                    &x0[..dof],
                    &mut x[..dof],
                ))
            })
        });
        // nominal cycle: a stream of fresh samples
        let samples: Vec<Sample> = (0..4000).map(|j| g.sample(k0 + j, None)).collect();
        // The stream must be accepted (not rejected early by validation) for the number to
        // mean a full cycle: check it on a copy before timing.
        {
            let mut probe = sup.clone();
            let mut o = CycleOutput::default();
            let before = probe.counters();
            for smp in &samples {
                probe.step(
                    &CycleInput::with_sample(*smp),
                    smp.t_mono_ns + 100_000,
                    &mut o,
                );
            }
            let after = probe.counters();
            assert_eq!(
                probe.mode(),
                Mode::Monitor,
                "{name}: nominal stream left Monitor"
            );
            assert_eq!(
                after.invalid_samples - before.invalid_samples,
                0,
                "{name}: nominal samples rejected"
            );
            assert_eq!(
                after.duplicates - before.duplicates,
                0,
                "{name}: nominal samples taken as duplicates"
            );
            assert_eq!(
                after.late_samples - before.late_samples,
                0,
                "{name}: nominal samples rejected as late"
            );
            println!(
                "{name}: nominal stream accepted: {} samples, gaps {}, missed {}",
                samples.len(),
                after.gaps - before.gaps,
                after.missed_samples - before.missed_samples
            );
        }
        let mut s_nom = sup.clone();
        let mut out = CycleOutput::default();
        let mut j = 0usize;
        group.bench_function(format!("{name}/nominal_cycle"), |b| {
            b.iter(|| {
                // the stream restarts from the state before its first sample (restarting it
                // one sample early fed the fresh copy the last sample, after which every
                // sample of the stream was rejected as old and the cycles timed were the
                // stale-input path)
                let k = j % samples.len();
                if k == 0 && j > 0 {
                    s_nom = sup.clone();
                }
                let smp = samples[k];
                j += 1;
                let st = s_nom.step(
                    &CycleInput::with_sample(smp),
                    smp.t_mono_ns + 100_000,
                    &mut out,
                );
                black_box(st)
            })
        });
        // every timed cycle was a nominal one: no sample of the stream was rejected
        let (c0, c1) = (sup.counters(), s_nom.counters());
        assert_eq!(
            (
                c1.duplicates,
                c1.invalid_samples,
                c1.late_samples,
                c1.missed_samples
            ),
            (
                c0.duplicates,
                c0.invalid_samples,
                c0.late_samples,
                c0.missed_samples
            ),
            "{name}: the timed nominal cycles rejected samples"
        );
        drop(s_nom);
        drop(samples);
        // break cycle: slack samples of cable 0 fed until the next one declares the break
        // and plans (`primed`: the state just before that cycle)
        let (mut primed, mut g2, k2) = setup(name);
        let mut tmp = CycleOutput::default();
        let mut kk = k2;
        let second = loop {
            let smp = g2.sample(kk, Some(0));
            let mut check = primed.clone();
            check.step(
                &CycleInput::with_sample(smp),
                smp.t_mono_ns + 100_000,
                &mut tmp,
            );
            if matches!(check.mode(), Mode::Recovery(_)) {
                assert!(
                    matches!(check.mode(), Mode::Recovery(0)),
                    "{name}: another cable named: {:?}",
                    check.mode()
                );
                println!(
                    "{name}: break cycle after {} slack samples, plan {:?}",
                    kk - k2,
                    check.plan().kind
                );
                let expected = match name {
                    "stadium_camera" => PlanKind::Ellipse,
                    "planar_square_4" => PlanKind::Linear,
                    _ => PlanKind::RigidBrake,
                };
                assert_eq!(check.plan().kind, expected, "{name}: branch under test");
                break smp;
            }
            assert_eq!(
                check.mode(),
                Mode::Monitor,
                "{name}: left Monitor without a break"
            );
            primed = check;
            kk += 1;
            assert!(
                kk - k2 <= MAX_SLACK_SAMPLES,
                "{name}: break cycle not reached"
            );
        };
        group.bench_function(format!("{name}/break_cycle_with_planning"), |b| {
            // by reference: the cycle runs in place, as in the daemon; moving the (large,
            // workspace-holding) supervisor into the routine or dropping it there is not part
            // of a break cycle and used to dominate this measurement
            b.iter_batched_ref(
                || primed.clone(),
                |s| {
                    let st = s.step(
                        &CycleInput::with_sample(second),
                        second.t_mono_ns + 100_000,
                        &mut out,
                    );
                    black_box(st)
                },
                BatchSize::SmallInput,
            )
        });
        // the same break cycle on a copy made just before it (warm caches: the planning
        // work alone; the batched bench above runs it on one of many copies, cold in cache)
        group.bench_function(format!("{name}/break_cycle_hot"), |b| {
            b.iter_batched_ref(
                || primed.clone(),
                |s| {
                    let st = s.step(
                        &CycleInput::with_sample(second),
                        second.t_mono_ns + 100_000,
                        &mut out,
                    );
                    black_box(st)
                },
                BatchSize::PerIteration,
            )
        });
    }
    group.finish();
}

/// Issue 16: the linear landing branch of a suspended robot left with n = dof cables
/// (`supervisor::linear::LinearBranch`): the per-cycle step while braking and while flying the
/// landing law (snapshots taken on a point-mass flow integrated here from a failure state:
/// `m a = S tau + m g` with the unit vectors from the robot file's anchors), and the
/// break-cycle admission (the whole predicted flow, worst case of the selection).
fn linear_landing(c: &mut Criterion) {
    use supervisor::linear::LinearBranch;
    let mut group = c.benchmark_group("supervisor_linear_landing");
    group.measurement_time(Duration::from_secs(3));
    let cases: [(&str, usize, [f64; 3], [f64; 3]); 2] = [
        ("prototype_2dof", 2, [0.57, 0.84, 0.0], [0.30, 0.10, 0.0]),
        (
            "spatial_cube_4",
            0,
            [1.15, -0.87, -1.05],
            [0.40, 0.30, -0.10],
        ),
    ];
    for (name, cable, p0, v0) in cases {
        let robot = cdpr_model::Robot::from_toml_path(format!(
            "{}/configs/robots/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap();
        let cfg = SupervisorConfig::default();
        let cap = robot
            .cables()
            .iter()
            .map(|c| c.tension_max_n - cfg.degraded_margin * (c.tension_max_n - c.tension_min_n))
            .fold(f64::INFINITY, f64::min);
        let configured: Vec<[f64; 3]> = robot
            .safe_points()
            .iter()
            .map(|p| p.position_in_world.into())
            .collect();
        let mut branch = LinearBranch::build(&robot, cable, Some(cap), &configured).unwrap();
        assert!(branch.is_landing_branch());
        let (p_f, v_f) = (Vector3::from(p0), Vector3::from(v0));
        assert!(branch.admit(&p_f, &v_f).is_ok(), "{name}: admitted");
        group.bench_function(format!("{name}/admit_break_cycle"), |b| {
            b.iter(|| black_box(branch.admit(black_box(&p_f), black_box(&v_f)).is_ok()))
        });
        // the reference the admission is tested against (one planner step per prediction
        // step, the admission before the jumps along the straight line)
        assert!(
            branch.admit_full_prediction(&p_f, &v_f).is_ok(),
            "{name}: reference"
        );
        group.bench_function(format!("{name}/admit_full_prediction"), |b| {
            b.iter(|| {
                black_box(
                    branch
                        .admit_full_prediction(black_box(&p_f), black_box(&v_f))
                        .is_ok(),
                )
            })
        });
        // snapshots along the flow
        branch.reset();
        let n = robot.n_cables();
        let (mut p, mut v) = (p_f, v_f);
        let g = robot.gravity_in_world_m_s2();
        let m = robot.mass_kg();
        let mut braking = None;
        let mut landing = None;
        let mut tau = [0.0; supervisor::MAX_CABLES];
        for k in 0..20_000 {
            let flying = matches!(
                branch.landing_status(),
                recovery_linear::LandingStatus::Flying { .. }
            );
            if k == 20 {
                braking = Some((branch.clone(), p, v));
            }
            if flying && landing.is_none() {
                landing = Some((branch.clone(), p, v));
                break;
            }
            branch.step(&p, &v, &mut tau).unwrap();
            let mut f = g * m;
            for (i, c) in robot.cables().iter().enumerate().take(n) {
                let u = c.anchor_in_world - p;
                f += u * (tau[i] / u.norm());
            }
            v += f / m * 1e-3;
            if robot.motion().is_planar() {
                v.z = 0.0;
            }
            p += v * 1e-3;
        }
        for (label, snap) in [("step_braking", braking), ("step_landing_law", landing)] {
            let (br, p, v) = snap.expect("a point-mass flow reaches every snapshot phase");
            group.bench_function(format!("{name}/{label}"), |b| {
                b.iter_batched_ref(
                    || br.clone(),
                    |x| {
                        black_box(x.step(
                            black_box(&p),
                            black_box(&v),
                            &mut [0.0; supervisor::MAX_CABLES],
                        ))
                    },
                    BatchSize::SmallInput,
                )
            });
        }
    }
    group.finish();
}

criterion_group!(benches, linear_landing, bench);
criterion_main!(benches);
