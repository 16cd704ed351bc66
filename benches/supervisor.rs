//! Criterion benches of the whole supervisor cycle without IPC (`Supervisor::step`):
//! nominal flight (validate + estimate + leave-one-out detection + readiness + execution)
//! and the break cycle including recovery planning (ellipse for the stadium camera, the linear
//! strategy of `recovery-linear` for the planar square: selection plus its first per-cycle
//! step), on the shipped robot configs with seeded samples.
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

fn setup(name: &str) -> (Supervisor, Gen, u64) {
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
    for (k, v) in robot.home_pose().iter().enumerate() {
        c[k] = *v;
    }
    let span = Vector3::from(p.box_max_in_world_m) - Vector3::from(p.box_min_in_world_m);
    let d = if p.planar {
        Vector3::new(0.2 * span.x, 0.1 * span.y, 0.0)
    } else {
        Vector3::new(0.1 * span.x, -0.1 * span.y, 0.0)
    };
    let w = 1.0 / d.norm();
    let mut g = Gen {
        p,
        kin: Kinematics::new(&robot),
        model: robot.clone(),
        c,
        d,
        w,
        rng: ChaCha8Rng::seed_from_u64(7),
        seq: 0,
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
    assert_eq!(sup.mode(), Mode::Monitor);
    (sup, g, k)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("supervisor");
    group
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1))
        .sample_size(30);
    for name in ["stadium_camera", "planar_square_4"] {
        let (sup, mut g, k0) = setup(name);
        // baseline: one FK least-squares solve
        let s = g.sample(k0, None);
        let mut lengths = [0.0; 12];
        for i in 0..g.p.n_cables {
            let cp = &g.p.cables[i];
            lengths[i] = cp.length_at_zero_angle_m - cp.drum_radius_m * s.angle_rad[i];
        }
        let dof = g.model.dof();
        let m = g.p.n_cables;
        let x0 = g.c;
        let mut lm = LmSolver::with_options(
            &g.model,
            LmOptions {
                max_iterations: 4,
                step_tolerance: 1e-10,
                ..LmOptions::default()
            },
        );
        let mut x = [0.0; 6];
        group.bench_function(format!("{name}/baseline_fk_ls"), |b| {
            b.iter(|| {
                black_box(lm.solve(
                    black_box(&lengths[..m]),
                    full_mask(m),
                    &x0.as_slice()[..dof],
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
        // break cycle: one slack sample already voted, the next one declares the break and plans
        let (mut primed, mut g2, k2) = setup(name);
        let first = g2.sample(k2, Some(0));
        let second = g2.sample(k2 + 1, Some(0));
        let mut tmp = CycleOutput::default();
        primed.step(
            &CycleInput::with_sample(first),
            first.t_mono_ns + 100_000,
            &mut tmp,
        );
        let mut check = primed.clone();
        check.step(
            &CycleInput::with_sample(second),
            second.t_mono_ns + 100_000,
            &mut tmp,
        );
        assert!(
            matches!(check.mode(), Mode::Recovery(0)),
            "{name}: break cycle not reached: {:?}",
            check.mode()
        );
        println!("{name}: break cycle plan {:?}", check.plan().kind);
        let expected = if name == "stadium_camera" {
            PlanKind::Ellipse
        } else {
            PlanKind::Linear
        };
        assert_eq!(check.plan().kind, expected, "{name}: branch under test");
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

criterion_group!(benches, bench);
criterion_main!(benches);
