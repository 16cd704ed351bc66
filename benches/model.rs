//! cdpr-model benches: IK + S (6x8), J + J_dot (6x8), closed-form FK, LM FK (6x8,
//! warm start; point masses with the supervisor's per-cycle options), tension estimate
//! (6.42), one simulator step; on seeded poses of
//! the robots in configs/robots. Baseline in the same run: IK + S written with
//! heap-allocated nalgebra `DMatrix` (what a naive implementation would do).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use cdpr_model::Robot;
use cdpr_model::dynamics::Dynamics;
use cdpr_model::fk::{LmOptions, LmSolver, closed_form_fk};
use cdpr_model::kinematics::{Jacobian, Kinematics};
use cdpr_model::rotation::{apply_twist, rotation_of_pose};
use cdpr_model::sim::{SimParams, Simulator};
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{DMatrix, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::time::Duration;

const POSES: usize = 64;

fn robot(name: &str) -> Robot {
    Robot::from_toml_path(format!(
        "{}/configs/robots/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// Seeded poses inside the central 80 % of the collision box, |angles| <= 0.3 rad.
fn poses(r: &Robot, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let b = r.collision_box();
    (0..POSES)
        .map(|_| {
            (0..r.dof())
                .map(|k| {
                    if k < r.motion().point_dim() {
                        let (lo, hi) = (b.min_in_world[k], b.max_in_world[k]);
                        lo + (0.1 + 0.8 * rng.random::<f64>()) * (hi - lo)
                    } else {
                        0.3 * (2.0 * rng.random::<f64>() - 1.0)
                    }
                })
                .collect()
        })
        .collect()
}

/// Baseline: IK + S with heap matrices (allocates every call).
fn ik_dmatrix(r: &Robot, x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let rot = rotation_of_pose(r.motion(), x);
    let p = Vector3::new(x[0], x[1], x[2]);
    let mut s = DMatrix::zeros(6, r.n_cables());
    let mut l = Vec::with_capacity(r.n_cables());
    for (i, c) in r.cables().iter().enumerate() {
        let rho = rot * c.attachment_in_platform;
        let v = c.anchor_in_world - p - rho;
        let n = v.norm();
        let u = v / n;
        let m = rho.cross(&u);
        s.column_mut(i)
            .copy_from_slice(&[u.x, u.y, u.z, m.x, m.y, m.z]);
        l.push(n);
    }
    (l, s)
}

fn benches(c: &mut Criterion) {
    let ip = robot("ipanema_8");
    let ip_poses = poses(&ip, 1);

    let mut g = c.benchmark_group("ik_s_6x8");
    let mut ik = Kinematics::new(&ip);
    let mut k = 0;
    g.bench_function("kinematics_update", |b| {
        b.iter(|| {
            k = (k + 1) % POSES;
            ik.update(black_box(&ip_poses[k])).unwrap();
            black_box(ik.structure_matrix()[(0, 0)])
        })
    });
    g.bench_function("baseline_dmatrix_alloc", |b| {
        b.iter(|| {
            k = (k + 1) % POSES;
            black_box(ik_dmatrix(&ip, black_box(&ip_poses[k])))
        })
    });
    g.finish();

    let mut g = c.benchmark_group("jacobian_6x8");
    let mut jac = Jacobian::new(&ip);
    let xi = [0.1, -0.2, 0.05, 0.1, 0.2, -0.1];
    ik.update(&ip_poses[0]).unwrap();
    g.bench_function("j_and_jdot", |b| {
        b.iter(|| {
            jac.update(black_box(&ik), black_box(&xi)).unwrap();
            black_box(jac.jdot(0, 0))
        })
    });
    g.finish();

    let mut g = c.benchmark_group("fk_closed_form");
    for (name, cables) in [
        ("prototype_2dof", &[0usize, 1][..]),
        ("stadium_camera", &[0, 1, 2][..]),
    ] {
        let r = robot(name);
        let lens: Vec<Vec<f64>> = poses(&r, 2)
            .iter()
            .map(|x| {
                let mut ik = Kinematics::new(&r);
                ik.update(x).unwrap();
                ik.lengths_m().to_vec()
            })
            .collect();
        let mut k = 0;
        g.bench_function(name, |b| {
            b.iter(|| {
                k = (k + 1) % POSES;
                black_box(closed_form_fk(&r, cables, black_box(&lens[k]), None))
            })
        });
    }
    g.finish();

    let mut g = c.benchmark_group("fk_lm_6x8");
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let cases: Vec<(Vec<f64>, Vec<f64>)> = ip_poses
        .iter()
        .map(|x| {
            let mut ik = Kinematics::new(&ip);
            ik.update(x).unwrap();
            // warm start: previous-cycle-like offset (5 mm, 0.01 rad)
            let d: Vec<f64> = (0..6)
                .map(|k| (2.0 * rng.random::<f64>() - 1.0) * if k < 3 { 0.005 } else { 0.01 })
                .collect();
            let mut x0 = vec![0.0; 6];
            apply_twist(ip.motion(), x, &d, &mut x0);
            (ik.lengths_m().to_vec(), x0)
        })
        .collect();
    let mut lm = LmSolver::new(&ip);
    let mut out = [0.0; 6];
    let mut k = 0;
    g.bench_function("warm_start_5mm", |b| {
        b.iter(|| {
            k = (k + 1) % POSES;
            black_box(lm.solve(&cases[k].0, 0xff, &cases[k].1, &mut out).unwrap())
        })
    });
    g.finish();

    // the supervisor's per-cycle estimate of a point mass: all cables, warm-started from a
    // pose 1 mm away (the previous cycle at 1 m/s), 4 iterations, step tolerance 1e-10
    let mut g = c.benchmark_group("fk_lm_point");
    for name in ["planar_square_4", "stadium_camera"] {
        let r = robot(name);
        let (n, m) = (r.dof(), r.n_cables());
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let cases: Vec<(Vec<f64>, Vec<f64>)> = poses(&r, 2)
            .iter()
            .map(|x| {
                let mut ik = Kinematics::new(&r);
                ik.update(x).unwrap();
                let x0: Vec<f64> = x
                    .iter()
                    .map(|v| v + 0.001 * (2.0 * rng.random::<f64>() - 1.0) / (n as f64).sqrt())
                    .collect();
                (ik.lengths_m().to_vec(), x0)
            })
            .collect();
        let mut lm = LmSolver::with_options(
            &r,
            LmOptions {
                max_iterations: 4,
                step_tolerance: 1e-10,
                ..LmOptions::default()
            },
        );
        let all = ((1u32 << m) - 1) as u16;
        let mut out = vec![0.0; n];
        let mut k = 0;
        g.bench_function(format!("{name}/warm_start_1mm"), |b| {
            b.iter(|| {
                k = (k + 1) % POSES;
                black_box(lm.solve(&cases[k].0, all, &cases[k].1, &mut out).unwrap())
            })
        });
        // the core's per-cycle estimate since issue 13's re-measure: the pose-only solve
        // with the warm-start damping 1e-6 (supervisor kin.rs WARM_INITIAL_LAMBDA)
        let mut lm = LmSolver::with_options(
            &r,
            LmOptions {
                max_iterations: 4,
                step_tolerance: 1e-10,
                initial_lambda: 1e-6,
                ..LmOptions::default()
            },
        );
        g.bench_function(format!("{name}/warm_start_1mm_pose_only"), |b| {
            b.iter(|| {
                k = (k + 1) % POSES;
                black_box(
                    lm.solve_pose_only(&cases[k].0, all, &cases[k].1, &mut out)
                        .unwrap(),
                )
            })
        });
    }
    g.finish();

    let mut g = c.benchmark_group("tension_estimate_6_42");
    let mut dy = Dynamics::new(&ip);
    let mut tau = [0.0; 8];
    let xdd = [0.5, 0.1, -0.3, 0.2, 0.0, 0.1];
    let mut k = 0;
    g.bench_function("ipanema_8", |b| {
        b.iter(|| {
            k = (k + 1) % POSES;
            black_box(
                dy.estimate_tensions(&ip_poses[k], &xi, &xdd, &mut tau)
                    .unwrap(),
            )
        })
    });
    g.finish();

    let mut g = c.benchmark_group("sim_step_rk4");
    for name in ["prototype_2dof", "ipanema_8"] {
        let r = robot(name);
        let x = r.home_pose().to_vec();
        let mut sim = Simulator::new(
            &r,
            &x,
            &vec![0.0; r.dof()],
            &vec![50.0; r.n_cables()],
            SimParams::default(),
        )
        .unwrap();
        g.bench_function(name, |b| b.iter(|| sim.step()));
    }
    g.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(50)
}

criterion_group! { name = model; config = config(); targets = benches }
criterion_main!(model);
