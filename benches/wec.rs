//! wec-zonotope benches: WEC latency of the geometric method (hyperplane shifting: the fused
//! WEC + tension configurations without storing the H-rep (`solve_wec`), the H-rep followed by
//! the lambda range + tensions, and the H-rep alone) against the Clarabel LP baseline in the
//! same group (and the direct WEC without H-rep: the facet walk, a dual simplex whose every step
//! is a hyperplane shift to the adjacent facet; the bench checks that the walk, not its
//! exact-simplex fallback, decides every benchmarked pose), for
//! (n, m) = (2,3), (2,4), (3,3), (3,4), (6,8), (6,10), on seeded random
//! poses of the robots in configs/robots; plus the tension distribution on the 6x8 robot.
//! Also writes the benchmarked matrices to `<target>/wec_bench_matrices.json` for
//! `benches/pycapacity_compare.py`.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use cdpr_model::kinematics::Kinematics;
use cdpr_model::{MotionType, Robot};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::time::Duration;
use wec_zonotope::{
    ClarabelWec, DirectPath, DirectWec, TensionDistributor, WecSolver, WrenchZonotope,
};

const POSES: usize = 32;

fn robot_path(name: &str) -> String {
    format!("{}/configs/robots/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

/// ipanema_8 with two more cables (top mid-edges to the platform's upper mid-edges): there is
/// no 10-cable config, this keeps the real geometry, limits and mass.
fn ipanema_10() -> Robot {
    let mut text = std::fs::read_to_string(robot_path("ipanema_8")).unwrap();
    for (k, (ax, ay, bx, by)) in [(0.0, 1.5, 0.0, 0.15), (0.0, -1.5, 0.0, -0.15)]
        .into_iter()
        .enumerate()
    {
        text.push_str(&format!(
            "\n[[cables]]\nname = \"x{k}\"\nanchor_in_world_m = [{ax:.1}, {ay:.1}, 3.0]\nattachment_in_platform_m = [{bx:.2}, {by:.2}, 0.1]\n\
             tension_min_n = 20.0\ntension_max_n = 3000.0\ndrum_radius_m = 0.05\nwinch_inertia_kg_m2 = 0.005\n\
             winch_damping_nm_s_per_rad = 0.01\nencoder_counts_per_rev = 1048576\naxial_stiffness_n = 1000000.0\naxial_damping_n_s = 500.0\n"
        ));
    }
    Robot::from_toml_str(&text, "ipanema_10 (bench)").unwrap()
}

struct Pose {
    s: DMatrix<f64>,
    w_ext: Vec<f64>,
    d: Vec<f64>,
}

struct Size {
    label: &'static str,
    source: &'static str,
    n: usize,
    m: usize,
    lo: Vec<f64>,
    hi: Vec<f64>,
    poses: Vec<Pose>,
}

/// Seeded random poses inside the collision box (rotations within +-0.1 rad); S from the
/// model's IK, gravity as w_ext, a random unit direction. `cables` keeps the first columns
/// (the (3,3) case uses three of stadium_camera's four cables).
fn size(
    label: &'static str,
    source: &'static str,
    robot: &Robot,
    cables: usize,
    seed: u64,
) -> Size {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    let mut ik = Kinematics::new(robot);
    let n = robot.dof();
    let bx = robot.collision_box();
    let (lo_c, hi_c) = (bx.min_in_world, bx.max_in_world);
    let g = robot.gravity_in_world_m_s2() * robot.mass_kg();
    let mut poses = Vec::new();
    while poses.len() < POSES {
        let mut x = vec![0.0; n];
        let lin = match robot.motion() {
            MotionType::PlanarPointMass | MotionType::PlanarRigidBody => 2,
            _ => 3,
        };
        for k in 0..lin {
            let (a, b) = (lo_c[k], hi_c[k]);
            x[k] = if b > a { r.random_range(a..b) } else { a };
        }
        for v in x.iter_mut().skip(lin) {
            *v = r.random_range(-0.1..0.1);
        }
        if ik.update(&x).is_err() {
            continue;
        }
        let full = ik.structure_matrix();
        let s = DMatrix::from_fn(n, cables, |i, j| full[(i, j)]);
        let mut w_ext = vec![0.0; n];
        for k in 0..lin {
            w_ext[k] = g[k];
        }
        let mut d: Vec<f64> = (0..n).map(|_| r.random_range(-1.0..1.0)).collect();
        let dn = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        d.iter_mut().for_each(|v| *v /= dn);
        poses.push(Pose { s, w_ext, d });
    }
    let lo = robot.cables()[..cables]
        .iter()
        .map(|c| c.tension_min_n)
        .collect();
    let hi = robot.cables()[..cables]
        .iter()
        .map(|c| c.tension_max_n)
        .collect();
    Size {
        label,
        source,
        n,
        m: cables,
        lo,
        hi,
        poses,
    }
}

fn sizes() -> Vec<Size> {
    let load = |n: &str| Robot::from_toml_path(robot_path(n)).unwrap();
    vec![
        size("2x3", "prototype_2dof", &load("prototype_2dof"), 3, 1),
        size("2x4", "planar_square_4", &load("planar_square_4"), 4, 2),
        size(
            "3x3",
            "stadium_camera (cables 0-2)",
            &load("stadium_camera"),
            3,
            3,
        ),
        size("3x4", "planar_rigid_4", &load("planar_rigid_4"), 4, 4),
        size("6x8", "ipanema_8", &load("ipanema_8"), 8, 5),
        size("6x10", "ipanema_8 + 2 cables", &ipanema_10(), 10, 6),
    ]
}

fn dump(sizes: &[Size]) {
    let target = std::env::var("CARGO_TARGET_DIR")
        .unwrap_or_else(|_| format!("{}/target", env!("CARGO_MANIFEST_DIR")));
    let json: Vec<serde_json::Value> = sizes
        .iter()
        .map(|s| {
            serde_json::json!({
                "label": s.label, "source": s.source, "n": s.n, "m": s.m, "tau_min": s.lo, "tau_max": s.hi,
                "structure_matrices_row_major": s.poses.iter().map(|p| {
                    (0..s.n).map(|i| (0..s.m).map(|j| p.s[(i, j)]).collect::<Vec<f64>>()).collect::<Vec<_>>()
                }).collect::<Vec<_>>(),
                "w_ext": s.poses.iter().map(|p| p.w_ext.clone()).collect::<Vec<_>>(),
                "d": s.poses.iter().map(|p| p.d.clone()).collect::<Vec<_>>(),
            })
        })
        .collect();
    let _ = std::fs::write(
        format!("{target}/wec_bench_matrices.json"),
        serde_json::to_string(&json).unwrap(),
    );
}

fn bench(c: &mut Criterion) {
    let sizes = sizes();
    dump(&sizes);
    for sz in &sizes {
        let mut g = c.benchmark_group(format!("wec_{}", sz.label));
        g.measurement_time(Duration::from_secs(2))
            .warm_up_time(Duration::from_millis(500));
        let mut z = WrenchZonotope::new(sz.n, sz.m).unwrap();
        let (mut a, mut b) = (vec![0.0; sz.m], vec![0.0; sz.m]);
        let mut k = 0;
        g.bench_function(
            BenchmarkId::new("hyperplane", "fused wec+tensions"),
            |bch| {
                bch.iter(|| {
                    let p = &sz.poses[k % POSES];
                    k += 1;
                    black_box(
                        z.solve_wec(
                            p.s.as_view(),
                            &sz.lo,
                            &sz.hi,
                            Some(&p.w_ext),
                            &p.d,
                            &mut a,
                            &mut b,
                        )
                        .unwrap(),
                    )
                })
            },
        );
        g.bench_function(BenchmarkId::new("hyperplane", "hrep+wec+tensions"), |bch| {
            bch.iter(|| {
                let p = &sz.poses[k % POSES];
                k += 1;
                z.compute(p.s.as_view(), &sz.lo, &sz.hi, Some(&p.w_ext))
                    .unwrap();
                black_box(z.wec_with_tensions(&p.d, &mut a, &mut b).unwrap())
            })
        });
        g.bench_function(BenchmarkId::new("hyperplane", "hrep"), |bch| {
            bch.iter(|| {
                let p = &sz.poses[k % POSES];
                k += 1;
                black_box(
                    z.compute(p.s.as_view(), &sz.lo, &sz.hi, Some(&p.w_ext))
                        .unwrap(),
                )
            })
        });
        let mut direct = DirectWec::new(sz.n, sz.m).unwrap();
        for p in &sz.poses {
            direct
                .solve_wec(
                    p.s.as_view(),
                    &sz.lo,
                    &sz.hi,
                    Some(&p.w_ext),
                    &p.d,
                    &mut a,
                    &mut b,
                )
                .unwrap();
            assert!(
                matches!(direct.last_path(), DirectPath::FacetWalk { .. }),
                "{}: the facet walk handed a benchmarked pose to the fallback",
                sz.label
            );
        }
        g.bench_function(BenchmarkId::new("facet walk", "wec+tensions"), |bch| {
            bch.iter(|| {
                let p = &sz.poses[k % POSES];
                k += 1;
                black_box(
                    direct
                        .solve_wec(
                            p.s.as_view(),
                            &sz.lo,
                            &sz.hi,
                            Some(&p.w_ext),
                            &p.d,
                            &mut a,
                            &mut b,
                        )
                        .unwrap(),
                )
            })
        });
        let mut lp = ClarabelWec::new(sz.n, sz.m).unwrap();
        g.bench_function(BenchmarkId::new("clarabel", "2 LPs+tensions"), |bch| {
            bch.iter(|| {
                let p = &sz.poses[k % POSES];
                k += 1;
                black_box(
                    lp.solve_wec(
                        p.s.as_view(),
                        &sz.lo,
                        &sz.hi,
                        Some(&p.w_ext),
                        &p.d,
                        &mut a,
                        &mut b,
                    )
                    .unwrap(),
                )
            })
        });
        g.finish();
    }
    let sz = &sizes[4];
    let mut g = c.benchmark_group("tension_distribution_6x8");
    g.measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500));
    let mut dist = TensionDistributor::new(sz.n, sz.m).unwrap();
    let mut tau = vec![0.0; sz.m];
    let zero = vec![0.0; sz.n];
    let mut k = 0;
    g.bench_function("static_hold", |bch| {
        bch.iter(|| {
            let p = &sz.poses[k % POSES];
            k += 1;
            black_box(
                dist.distribute(
                    p.s.as_view(),
                    &sz.lo,
                    &sz.hi,
                    &zero,
                    Some(&p.w_ext),
                    &mut tau,
                )
                .unwrap(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
