//! Criterion benches of `recovery-ellipse` on the thesis 5.5 failure (stadium config), and the
//! same calls on the uneven stadium (`stadium_uneven.toml`, general layout D.13) in the same run
//! (group `ellipse_uneven`; the level stadium's group is its baseline).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use recovery_ellipse::{
    EllipseGeometry, EllipsePlanner, PlannerSettings, Strategy, t_min, verify_plan,
};

fn planner_for(file: &str) -> EllipsePlanner {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("configs/robots")
        .join(file);
    let robot = cdpr_model::Robot::from_toml_path(path).unwrap();
    let geo = EllipseGeometry::from_robot(&robot, 3, None).unwrap();
    EllipsePlanner::new(geo, PlannerSettings::thesis(false)).unwrap()
}

fn planner() -> EllipsePlanner {
    planner_for("stadium_camera.toml")
}

fn thesis_state() -> ([f64; 3], [f64; 3]) {
    let d: [f64; 3] = [72.0, -40.0, -9.0];
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    (
        [84.26, -57.48, -13.53],
        [7.31 * d[0] / n, 7.31 * d[1] / n, 7.31 * d[2] / n],
    )
}

fn benches(c: &mut Criterion) {
    let pl = planner();
    let (p, v) = thesis_state();
    let (pc, vc) = (
        pl.canonical().to_canonical(p),
        pl.canonical().vec_to_canonical(v),
    );
    let mut g = c.benchmark_group("ellipse");
    g.measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500));
    let heu = pl.select_canonical(pc, vc, Strategy::Heuristic).unwrap();
    g.bench_function("baseline_t_min_one_eval", |b| {
        b.iter(|| {
            t_min(
                pl.canonical(),
                pl.limits().kw,
                black_box(pc),
                black_box(vc),
                black_box(heu.pc),
            )
        })
    });
    for (name, st) in [
        ("barycenter", Strategy::Barycenter),
        ("heuristic", Strategy::Heuristic),
        ("three_var", Strategy::ThreeVar),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| pl.select_canonical(black_box(pc), black_box(vc), st))
        });
    }
    let plan = pl
        .plan_from_landing(pc, vc, &heu, None)
        .unwrap()
        .with_duration(15.0);
    let bounds = pl.verify_bounds();
    g.bench_function("verify_15s_plan_at_1ms", |b| {
        b.iter(|| verify_plan(black_box(&plan), &bounds, 1e-3))
    });
    g.bench_function("baseline_15000_sin_cos", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for k in 0..15_000 {
                let (a, c) = (black_box(1e-3) * f64::from(k)).sin_cos();
                s += a + c;
            }
            s
        })
    });
    let mut t = 0.0;
    g.bench_function("sample", |b| {
        b.iter(|| {
            t = if t > 14.0 { 0.0 } else { t + 1e-3 };
            plan.sample(black_box(t))
        })
    });
    let mut out = [0.0; 4];
    g.bench_function("feedforward_tensions", |b| {
        b.iter(|| {
            t = if t > 14.0 { 0.0 } else { t + 1e-3 };
            plan.feedforward_tensions(black_box(t), &mut out)
        })
    });
    g.finish();
}

/// The uneven stadium, cable 3 cut mid-pass (the shipped scenario's state at 8.8 m/s).
fn benches_uneven(c: &mut Criterion) {
    let pl = planner_for("stadium_uneven.toml");
    let (p, v) = ([61.0, 39.5, 10.5], [7.81, 3.91, 0.47]);
    let (pc, vc) = (
        pl.canonical().to_canonical(p),
        pl.canonical().vec_to_canonical(v),
    );
    let mut g = c.benchmark_group("ellipse_uneven");
    g.measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500));
    let heu = pl.select_canonical(pc, vc, Strategy::Heuristic).unwrap();
    g.bench_function("t_min_one_eval", |b| {
        b.iter(|| {
            t_min(
                pl.canonical(),
                pl.limits().kw,
                black_box(pc),
                black_box(vc),
                black_box(heu.pc),
            )
        })
    });
    for (name, st) in [
        ("barycenter", Strategy::Barycenter),
        ("heuristic", Strategy::Heuristic),
        ("three_var", Strategy::ThreeVar),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| pl.select_canonical(black_box(pc), black_box(vc), st))
        });
    }
    let plan = pl
        .plan_from_landing(pc, vc, &heu, None)
        .unwrap()
        .with_duration(15.0);
    let bounds = pl.verify_bounds();
    g.bench_function("verify_15s_plan_at_1ms", |b| {
        b.iter(|| verify_plan(black_box(&plan), &bounds, 1e-3))
    });
    let mut t = 0.0;
    g.bench_function("sample", |b| {
        b.iter(|| {
            t = if t > 14.0 { 0.0 } else { t + 1e-3 };
            plan.sample(black_box(t))
        })
    });
    let mut out = [0.0; 4];
    g.bench_function("feedforward_tensions", |b| {
        b.iter(|| {
            t = if t > 14.0 { 0.0 } else { t + 1e-3 };
            plan.feedforward_tensions(black_box(t), &mut out)
        })
    });
    g.finish();
}

criterion_group!(ellipse, benches, benches_uneven);
criterion_main!(ellipse);
