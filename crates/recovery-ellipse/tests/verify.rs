//! The fast exact verification (`verify_plan`: blocked, vectorised closed form (D.1)-(D.2),
//! analytic box shortcut, rescan of flagged blocks) against a straightforward per-sample
//! reference: `Ellipse::state` / `BrakeSegment::state` at every grid time, tensions from the
//! Cramer solve of `S tau = m (pdd - g)` (`tensions_canonical`), the box tested at every
//! sample. Same verdict, same first violating sample, same sample count, and the same tension
//! extremes to 1e-9 relative, on thousands of random plans that pass and fail in every way.
#![allow(clippy::unwrap_used, clippy::needless_range_loop, clippy::float_cmp)]
mod common;
use common::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use recovery_ellipse::*;

fn reference(plan: &EllipsePlan, b: &VerifyBounds, dt: f64) -> VerifyReport {
    let c = plan.canonical();
    let mut rep = VerifyReport {
        pass: false,
        violation: Violation::None,
        t_violation_s: f64::NAN,
        min_tension_n: f64::INFINITY,
        max_tension_n: f64::NEG_INFINITY,
        samples: 0,
    };
    let inside = |p: [f64; 3]| {
        (0..3).all(|i| (i == 1 && c.planar) || (p[i] >= c.lo[i] - 1e-9 && p[i] <= c.hi[i] + 1e-9))
    };
    let check = |rep: &mut VerifyReport, t: f64, p: [f64; 3], a: [f64; 3]| {
        rep.samples += 1;
        let tau = tensions_canonical(c, p, a).unwrap_or([f64::NAN; 3]);
        let tau = &tau[..c.n_active];
        for &x in tau.iter().filter(|x| x.is_finite()) {
            rep.min_tension_n = rep.min_tension_n.min(x);
            rep.max_tension_n = rep.max_tension_n.max(x);
        }
        let v = if !inside(p) {
            Violation::Collision
        } else if tau.iter().any(|x| !x.is_finite()) {
            Violation::NonFinite
        } else if tau.iter().any(|&x| x < b.tension_min_n) {
            Violation::TensionLow
        } else if tau.iter().any(|&x| x > b.tension_max_n) {
            Violation::TensionHigh
        } else {
            Violation::None
        };
        if v != Violation::None {
            rep.violation = v;
            rep.t_violation_s = t;
        }
        v == Violation::None
    };
    if let Some(bs) = plan.brake() {
        let n = (bs.duration_s / dt).ceil() as usize;
        for k in 0..n {
            let t = k as f64 * dt;
            let (p, _, a) = bs.state(t);
            if !check(&mut rep, t, p, a) {
                return rep;
            }
        }
    }
    let t0 = plan.ellipse_start_s();
    let e = plan.ellipse();
    let n = (e.duration_s / dt).ceil() as usize;
    for k in 0..=n {
        let te = if k == n { e.duration_s } else { k as f64 * dt };
        let (p, _, a) = e.state(te);
        if !check(&mut rep, t0 + te, p, a) {
            return rep;
        }
    }
    rep.pass = true;
    rep
}

fn random_in(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// A random plan: failure state and landing point anywhere in the box (so many plans leave
/// it or violate a tension bound), random duration, and a braking segment one time in three.
fn random_plan(rng: &mut ChaCha8Rng, pl: &EllipsePlanner) -> EllipsePlan {
    let c = *pl.canonical();
    let lim = pl.limits();
    let top = lim.z_hi;
    let span = c.hi[0] - c.lo[0];
    let pick = |rng: &mut ChaCha8Rng, margin: f64| {
        let mut p = [0.0; 3];
        for i in 0..3 {
            let hi = if i == 2 { top } else { c.hi[i] };
            p[i] = if i == 1 && c.planar {
                0.0
            } else {
                random_in(
                    rng,
                    c.lo[i] + margin * (hi - c.lo[i]),
                    hi - margin * (hi - c.lo[i]),
                )
            };
        }
        p
    };
    let mut pf = pick(rng, 0.05);
    let mut vf = [0.0; 3];
    for i in 0..3 {
        if !(i == 1 && c.planar) {
            vf[i] = random_in(rng, -0.08, 0.08) * span;
        }
    }
    let brake = (rng.random::<f64>() < 1.0 / 3.0).then(|| {
        let a: [f64; 3] = core::array::from_fn(|i| {
            if i == 1 && c.planar {
                0.0
            } else {
                random_in(rng, -2.0, 2.0)
            }
        });
        let seg = BrakeSegment {
            p0: pf,
            v0: vf,
            a,
            duration_s: random_in(rng, 0.01, 0.4),
        };
        (pf, vf, _) = seg.state(seg.duration_s);
        seg
    });
    let pc = pick(rng, 0.1);
    let t = random_in(rng, 0.3, 3.0) * (span / 10.0).sqrt();
    let e = Ellipse::through(pf, vf, pc, c.g, t).unwrap();
    EllipsePlan::new(c, brake, e, pl.geometry().n_cables)
}

fn assert_same(fast: &VerifyReport, slow: &VerifyReport, what: &str) {
    assert_eq!(fast.pass, slow.pass, "{what}: {fast:?} vs {slow:?}");
    assert_eq!(
        fast.violation, slow.violation,
        "{what}: {fast:?} vs {slow:?}"
    );
    assert_eq!(fast.samples, slow.samples, "{what}: {fast:?} vs {slow:?}");
    assert!(
        fast.t_violation_s == slow.t_violation_s
            || (fast.t_violation_s.is_nan() && slow.t_violation_s.is_nan()),
        "{what}: {fast:?} vs {slow:?}"
    );
    let scale = slow
        .max_tension_n
        .abs()
        .max(slow.min_tension_n.abs())
        .max(1e-12);
    for (a, b) in [
        (fast.min_tension_n, slow.min_tension_n),
        (fast.max_tension_n, slow.max_tension_n),
    ] {
        assert!(
            a == b || (a - b).abs() <= 1e-9 * scale,
            "{what}: tension extremes {fast:?} vs {slow:?}"
        );
    }
}

#[test]
fn fast_verification_equals_the_per_sample_reference() {
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let planners = [
        stadium_planner(0),
        stadium_planner(1),
        stadium_planner(2),
        stadium_planner(3),
        prototype_planner(),
    ];
    let mut seen = std::collections::HashMap::new();
    for k in 0..3000 {
        let pl = &planners[k % planners.len()];
        let plan = random_plan(&mut rng, pl);
        let tmax = pl.geometry().tension_max_n;
        // tension windows: the config's, a raised lower margin, a lowered upper limit
        let bounds = match k % 3 {
            0 => pl.verify_bounds(),
            1 => VerifyBounds {
                tension_min_n: random_in(&mut rng, 0.0, 0.02) * tmax,
                tension_max_n: tmax,
            },
            _ => VerifyBounds {
                tension_min_n: 0.0,
                tension_max_n: random_in(&mut rng, 0.002, 0.05) * tmax,
            },
        };
        for dt in [1e-3, 7.3e-3, 2e-2] {
            let fast = verify_plan(&plan, &bounds, dt);
            let slow = reference(&plan, &bounds, dt);
            assert_same(&fast, &slow, &format!("case {k}, dt {dt}: {plan:?}"));
            *seen
                .entry(format!("{:?}", slow.violation))
                .or_insert(0usize) += 1;
        }
    }
    // every outcome was exercised
    for v in ["None", "TensionLow", "TensionHigh", "Collision"] {
        assert!(seen.get(v).copied().unwrap_or(0) > 100, "{v}: {seen:?}");
    }
}

#[test]
fn fast_verification_equals_the_reference_on_planner_plans() {
    // Plans the planner returns (conservative T, all strategies), and the same plans
    // shortened towards and below the exact minimum time, where the first violations appear.
    let mut rng = ChaCha8Rng::seed_from_u64(78);
    let pl = stadium_planner(3);
    let (mut passes, mut fails) = (0, 0);
    for k in 0..120 {
        let s = FailureState {
            position_in_world: [
                random_in(&mut rng, 5.0, 115.0),
                random_in(&mut rng, -75.0, -5.0),
                random_in(&mut rng, -27.0, -5.0),
            ],
            velocity_in_world: [
                random_in(&mut rng, -6.0, 6.0),
                random_in(&mut rng, -6.0, 6.0),
                random_in(&mut rng, -2.0, 2.0),
            ],
        };
        let st = [
            Strategy::Barycenter,
            Strategy::Heuristic,
            Strategy::ThreeVar,
        ][k % 3];
        let Some(plan) = pl.plan(&s, st).plan else {
            continue;
        };
        for f in [1.0, 0.7, 0.5, 0.3, 0.1] {
            let p = plan.with_duration(plan.ellipse().duration_s * f);
            let fast = verify_plan(&p, &pl.verify_bounds(), 1e-3);
            let slow = reference(&p, &pl.verify_bounds(), 1e-3);
            assert_same(&fast, &slow, &format!("state {k}, factor {f}"));
            if fast.pass {
                passes += 1;
            } else {
                fails += 1;
            }
        }
    }
    assert!(passes > 50 && fails > 50, "{passes} / {fails}");
}
