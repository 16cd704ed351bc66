//! CPU time per call of the benched operations (thesis 5.5 state, stadium config), measured
//! with the thread's on-CPU time from `/proc/thread-self/schedstat` (Linux) instead of wall
//! time, so that the numbers stay meaningful on a loaded machine (preemption is not counted;
//! cache pollution by other processes still is). Median over 7 batches of >= 200 ms.
//! The criterion bench `benches/ellipse.rs` is the reference; this is a profiling aid.
//!
//! `cargo run --release -p recovery-ellipse --example cpu_time [-- <name filter>]`
#![allow(clippy::unwrap_used, clippy::expect_used)]
use std::hint::black_box;

use recovery_ellipse::*;

fn cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|x| x.parse().ok()))
        .unwrap_or(0)
}

/// Median CPU ns per call of `f` over `batches` batches of at least 200 ms of CPU time each
/// (schedstat advances in scheduler ticks, so short batches would be quantised), calling `f`
/// in chunks of `reps`.
fn measure<F: FnMut()>(name: &str, reps: usize, batches: usize, mut f: F) -> f64 {
    if std::env::args()
        .nth(1)
        .is_some_and(|filter| !name.contains(filter.as_str()))
    {
        return f64::NAN;
    }
    for _ in 0..reps {
        f();
    }
    let mut v: Vec<f64> = (0..batches)
        .map(|_| {
            let t0 = cpu_ns();
            let mut calls = 0usize;
            let mut dt = 0;
            while dt < 200_000_000 {
                for _ in 0..reps {
                    f();
                }
                calls += reps;
                dt = cpu_ns() - t0;
            }
            dt as f64 / calls as f64
        })
        .collect();
    v.sort_by(f64::total_cmp);
    let med = v[v.len() / 2];
    let unit = if med > 1e6 {
        format!("{:.3} ms", med * 1e-6)
    } else if med > 1e3 {
        format!("{:.2} us", med * 1e-3)
    } else {
        format!("{med:.1} ns")
    };
    println!("{name:<28} {unit:>12}  (min {:.1} ns)", v[0]);
    med
}

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/robots/stadium_camera.toml");
    let robot = cdpr_model::Robot::from_toml_path(path).unwrap();
    let geo = EllipseGeometry::from_robot(&robot, 3, None).unwrap();
    let pl = EllipsePlanner::new(geo, PlannerSettings::thesis(false)).unwrap();
    let d: [f64; 3] = [72.0, -40.0, -9.0];
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let p = pl.canonical().to_canonical([84.26, -57.48, -13.53]);
    let v = pl
        .canonical()
        .vec_to_canonical([7.31 * d[0] / n, 7.31 * d[1] / n, 7.31 * d[2] / n]);
    let heu = pl.select_canonical(p, v, Strategy::Heuristic).unwrap();
    let b = 7;
    measure("t_min_one_eval", 2_000, b, || {
        black_box(t_min(
            pl.canonical(),
            pl.limits().kw,
            black_box(p),
            black_box(v),
            black_box(heu.pc),
        ));
    });
    let omega = (-pl.canonical().g / heu.pc[2]).sqrt();
    let s = FailureState {
        position_in_world: pl.canonical().to_world(p),
        velocity_in_world: pl.canonical().vec_to_world(v),
    };
    measure("gamma_polygon", 2_000, b, || {
        black_box(pl.landing_region(black_box(&s), black_box(omega)));
    });
    measure("gamma_centroid", 2_000, b, || {
        black_box(
            pl.landing_region(black_box(&s), black_box(omega))
                .centroid(),
        );
    });
    for (name, st) in [
        ("barycenter", Strategy::Barycenter),
        ("heuristic", Strategy::Heuristic),
        ("three_var", Strategy::ThreeVar),
    ] {
        measure(name, 20, b, || {
            black_box(pl.select_canonical(black_box(p), black_box(v), st).ok());
        });
    }
    let plan = pl
        .plan_from_landing(p, v, &heu, None)
        .unwrap()
        .with_duration(15.0);
    let bounds = pl.verify_bounds();
    measure("verify_15s_plan_at_1ms", 2, b, || {
        black_box(verify_plan(black_box(&plan), &bounds, 1e-3));
    });
    measure("baseline_15000_sin_cos", 2, b, || {
        let mut acc = 0.0;
        for k in 0..15_000 {
            let (a, c) = (black_box(1e-3) * f64::from(k)).sin_cos();
            acc += a + c;
        }
        black_box(acc);
    });
    let mut t = 0.0;
    measure("sample", 20_000, b, || {
        t = if t > 14.0 { 0.0 } else { t + 1e-3 };
        black_box(plan.sample(black_box(t)));
    });
    let mut out = [0.0; 4];
    measure("feedforward_tensions", 20_000, b, || {
        t = if t > 14.0 { 0.0 } else { t + 1e-3 };
        black_box(plan.feedforward_tensions(black_box(t), &mut out));
    });
}
