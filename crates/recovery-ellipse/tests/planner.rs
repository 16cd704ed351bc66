//! Planner-level properties: v_f,max against brute force of (5.33c), symmetry over the broken
//! cable, Gamma implies a collision-free ellipse, every returned plan passes verification,
//! section 5.5 from the stadium config checked against independent computations.
#![allow(clippy::unwrap_used, clippy::needless_range_loop, clippy::float_cmp)]
mod common;
use common::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use recovery_ellipse::limits::omega_range;
use recovery_ellipse::*;

fn robots_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/robots")
}

fn config_planner(file: &str, broken: usize, planar: bool) -> EllipsePlanner {
    let robot = cdpr_model::Robot::from_toml_path(robots_dir().join(file)).unwrap();
    let geo = EllipseGeometry::from_robot(&robot, broken, None).unwrap();
    EllipsePlanner::new(geo, PlannerSettings::thesis(planar)).unwrap()
}

#[test]
fn v_f_max_matches_brute_force_over_directions() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let pl = stadium_planner(3);
    let (c, lim) = (*pl.canonical(), *pl.limits());
    for _ in 0..300 {
        let p = [
            1.0 + 118.0 * rng.random::<f64>(),
            -79.0 + 78.0 * rng.random::<f64>(),
            -29.5 + (lim.z_hi + 29.0) * rng.random::<f64>(),
        ];
        let formula = pl.max_failure_speed_m_s(c.to_world(p));
        let feasible = |v: [f64; 3]| omega_range(&c, &lim, p, v).is_ok();
        let mut dirs: Vec<[f64; 3]> = vec![
            [1., 0., 0.],
            [-1., 0., 0.],
            [0., 1., 0.],
            [0., -1., 0.],
            [0., 0., 1.],
            [0., 0., -1.],
        ];
        for _ in 0..2000 {
            let (ph, th) = (
                std::f64::consts::PI * rng.random::<f64>(),
                std::f64::consts::TAU * rng.random::<f64>(),
            );
            dirs.push([ph.sin() * th.cos(), ph.sin() * th.sin(), ph.cos()]);
        }
        let mut brute = f64::INFINITY;
        for d in &dirs {
            let (mut lo, mut hi) = (0.0, 200.0);
            for _ in 0..60 {
                let m = 0.5 * (lo + hi);
                if feasible([m * d[0], m * d[1], m * d[2]]) {
                    lo = m
                } else {
                    hi = m
                }
            }
            brute = brute.min(lo);
            // every direction accommodates any speed slightly below the formula
            let v = formula * (1.0 - 1e-9);
            assert!(feasible([v * d[0], v * d[1], v * d[2]]));
        }
        assert!(
            (brute - formula).abs() <= 1e-6 * (1.0 + formula),
            "brute {brute} vs formula {formula} at {p:?}"
        );
    }
}

#[test]
fn every_broken_cable_maps_by_symmetry() {
    // Broken cable 1 (A2 at the origin) is the 180-degree rotation of broken cable 3 (A4).
    let (pf, vf) = thesis_failure();
    let rot = |p: [f64; 3]| [L - p[0], -H_SIDE - p[1], p[2]];
    let rotv = |v: [f64; 3]| [-v[0], -v[1], v[2]];
    let a = stadium_planner(3);
    let b = stadium_planner(1);
    for st in [Strategy::Barycenter, Strategy::Heuristic] {
        let la = a.select_landing(
            &FailureState {
                position_in_world: pf,
                velocity_in_world: vf,
            },
            st,
        );
        let lb = b.select_landing(
            &FailureState {
                position_in_world: rot(pf),
                velocity_in_world: rotv(vf),
            },
            st,
        );
        assert_eq!(la.status, PlanStatus::Feasible);
        assert!((la.t_min_s - lb.t_min_s).abs() < 1e-9 * la.t_min_s);
        let r = rot(la.landing_in_world);
        for i in 0..3 {
            assert!((r[i] - lb.landing_in_world[i]).abs() < 1e-7);
        }
    }
    // Broken cables 0 and 2: l and h swap roles; the reflection y <-> x scaled is not a
    // symmetry, so check the canonical corner instead: it is the anchor diagonal to the break.
    for broken in 0..4 {
        let c = *stadium_planner(broken).canonical();
        let corner = c.anchors_world[1];
        let diag = stadium(broken).anchors_in_world[(broken + 2) % 4];
        assert_eq!(corner, diag);
        assert!(c.cable_index.iter().all(|&k| k != broken));
        assert!((c.l * c.h - L * H_SIDE).abs() < 1e-9);
    }
}

#[test]
fn gamma_points_give_collision_free_ellipses_within_the_tension_triangle() {
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    for broken in 0..4 {
        let pl = stadium_planner(broken);
        let (c, lim) = (*pl.canonical(), *pl.limits());
        let mut tested = 0;
        while tested < 200 {
            let pf = [
                c.lo[0] + (c.hi[0] - c.lo[0]) * rng.random::<f64>(),
                c.lo[1] + (c.hi[1] - c.lo[1]) * rng.random::<f64>(),
                -29.0 + 25.0 * rng.random::<f64>(),
            ];
            let vf = [
                8.0 * (rng.random::<f64>() - 0.5),
                8.0 * (rng.random::<f64>() - 0.5),
                4.0 * (rng.random::<f64>() - 0.5),
            ];
            let Ok(range) = omega_range(&c, &lim, pf, vf) else {
                continue;
            };
            let w2 =
                range.w2_min + (range.w2_max - range.w2_min) * (0.01 + 0.98 * rng.random::<f64>());
            let poly = recovery_ellipse::gamma::gamma_polygon(&c, &lim, pf, vf, w2.sqrt());
            let Some([x, y]) = poly.centroid() else {
                continue;
            };
            tested += 1;
            let pc = [x, y, -c.g / w2];
            for j in 0..3 {
                let lj = c.l_j(j, x, y);
                assert!(lj > 0.0 && lj <= lim.lambda_max * c.d * (1.0 + 1e-12));
            }
            let e = Ellipse::through(pf, vf, pc, c.g, 10.0).unwrap();
            for k in 0..=2000 {
                let (p, _, _) = e.state(10.0 * f64::from(k) / 2000.0);
                assert!(p[0] >= c.lo[0] - 1e-9 && p[0] <= c.hi[0] + 1e-9);
                assert!(p[1] >= c.lo[1] - 1e-9 && p[1] <= c.hi[1] + 1e-9);
                assert!(p[2] >= c.lo[2] - 1e-9 && p[2] <= lim.z_hi + 1e-9);
            }
        }
    }
}

#[test]
fn every_returned_plan_passes_exact_verification_at_1ms() {
    let mut rng = ChaCha8Rng::seed_from_u64(29);
    let mut counts = [0usize; 3];
    for k in 0..150 {
        let broken = k % 4;
        let pl = stadium_planner(broken);
        let b = stadium(broken);
        let p = [
            120.0 * rng.random::<f64>(),
            -80.0 * rng.random::<f64>(),
            -29.0 + 25.0 * rng.random::<f64>(),
        ];
        let v = [
            30.0 * (rng.random::<f64>() - 0.5),
            30.0 * (rng.random::<f64>() - 0.5),
            10.0 * (rng.random::<f64>() - 0.5),
        ];
        let s = FailureState {
            position_in_world: p,
            velocity_in_world: v,
        };
        let st = [
            Strategy::Barycenter,
            Strategy::Heuristic,
            Strategy::ThreeVar,
        ][k % 3];
        let out = pl.plan(&s, st);
        match (out.status, out.plan) {
            (PlanStatus::Feasible, Some(plan)) => {
                counts[usize::from(plan.brake().is_some())] += 1;
                // re-verify independently on a finer grid, in world, with the config bounds
                let rep = verify_plan(
                    &plan,
                    &VerifyBounds {
                        tension_min_n: b.tension_min_n,
                        tension_max_n: b.tension_max_n,
                    },
                    2.5e-4,
                );
                assert!(rep.pass, "{rep:?}");
                let (p0, v0, _) = plan.sample(0.0);
                for i in 0..3 {
                    assert!((p0[i] - p[i]).abs() < 1e-9 && (v0[i] - v[i]).abs() < 1e-9);
                }
                let (pe, ve, _) = plan.sample(plan.duration_s());
                let lw = plan.landing_point_in_world();
                for i in 0..3 {
                    assert!((pe[i] - lw[i]).abs() < 1e-9 && ve[i].abs() < 1e-9);
                }
            }
            (st, None) => {
                counts[2] += 1;
                assert_ne!(st, PlanStatus::Feasible);
            }
            other => panic!("inconsistent outcome {other:?}"),
        }
    }
    assert!(counts[0] > 20, "{counts:?}");
}

#[test]
fn section_5_5_from_the_stadium_config() {
    let pl = config_planner("stadium_camera.toml", 3, false);
    let (pf, vf) = thesis_failure();
    let s = FailureState {
        position_in_world: pf,
        velocity_in_world: vf,
    };
    // z_max (5.39) against the thesis closed form with the config's numbers
    let (m, g, t): (f64, f64, f64) = (30.0, 9.81, 12_000.0);
    let zmax = -((g * m).powi(2) * (L * L + H_SIDE * H_SIDE) / (t * t - (g * m).powi(2))).sqrt();
    assert!((pl.z_max_in_world() - zmax).abs() < 1e-9);
    // v_f,max: the failure speed must be accommodable and the omega window non-empty
    let vmax = pl.max_failure_speed_m_s(pf);
    assert!(vmax > 7.31 && omega_range(pl.canonical(), pl.limits(), pf, vf).is_ok());
    // The thesis's 12.43 m/s is not accommodable in every direction: a vertical failure
    // velocity of 10 m/s (< 12.43) already leaves no omega window (brute-force (5.33c)).
    let c0 = *pl.canonical();
    for vz in [10.0, -10.0] {
        assert_eq!(
            omega_range(&c0, pl.limits(), c0.to_canonical(pf), [0.0, 0.0, vz]),
            Err(PlanStatus::SpeedTooHigh)
        );
    }
    // ... and it is reproduced by (5.34)'s v_fz with (H + z_f) evaluated at z_max instead:
    let (zf, zm, hh) = (pf[2], pl.z_max_in_world(), HEIGHT);
    let thesis_slip = (2.0 * 9.81 * (zm - zf) * (hh + zm) / (hh - zm)).sqrt();
    assert!((thesis_slip - 12.43).abs() < 0.01);
    let c = *pl.canonical();
    let kw = pl.limits().kw;
    let mut times = Vec::new();
    for st in [
        Strategy::Heuristic,
        Strategy::Barycenter,
        Strategy::ThreeVar,
    ] {
        let out = pl.plan(&s, st);
        assert_eq!(out.status, PlanStatus::Feasible, "{st:?}");
        let plan = out.plan.unwrap();
        let tcons = plan.ellipse().duration_s;
        // brute-force check of T_min: sampled k_j at T_min inside the window, and at 0.5 T_min
        // the conservative bound fails (T_min is not needlessly large w.r.t. its own bounds)
        let pc = plan.ellipse().center;
        assert!(
            (t_min(&c, kw, c.to_canonical(pf), c.vec_to_canonical(vf), pc) - tcons).abs() < 1e-9
        );
        for k in 0..=20_000 {
            let (p, _, a) = plan.ellipse().state(tcons * f64::from(k) / 20_000.0);
            for kj in c.pseudo_tensions(p, a) {
                assert!(kj >= kw.k_min - 1e-6 && kj <= kw.k_max + 1e-6);
            }
        }
        // exact minimum time: verified and not larger than the conservative one
        let te = exact_min_duration(&plan, &pl.verify_bounds(), 1e-3);
        assert!(
            te <= tcons && verify_plan(&plan.with_duration(te), &pl.verify_bounds(), 1e-3).pass
        );
        times.push(tcons);
    }
    // 3-variable never worse than the two reduced strategies
    assert!(times[2] <= times[0].min(times[1]) + 1e-9);
}

#[test]
fn bad_input_is_a_typed_error() {
    let mut g = stadium(3);
    g.broken_cable = 7;
    assert!(matches!(
        EllipsePlanner::new(g, PlannerSettings::thesis(false)),
        Err(EllipseError::BrokenCableOutOfRange { index: 7, .. })
    ));
    // uneven and non-rectangular layouts are supported (D.13) ...
    let mut g = stadium(3);
    g.anchors_in_world[0][2] = 1.0;
    assert!(Canonical::new(&g).is_ok_and(|c| c.plane[1] != 0.0));
    let mut g = stadium(3);
    g.anchors_in_world[0] = [10.0, -80.0, 0.0];
    assert!(Canonical::new(&g).is_ok_and(|c| c.plane == [0.0; 3]));
    // ... but not intact anchors collinear in plan view, nor a box above the anchor plane
    let mut g = stadium(3);
    g.anchors_in_world[0] = [0.0, -80.0, 5.0];
    g.anchors_in_world[2] = [0.0, 40.0, 0.0];
    assert!(matches!(
        Canonical::new(&g),
        Err(EllipseError::DegenerateAnchors { .. })
    ));
    let mut g = stadium(3);
    for a in &mut g.anchors_in_world[..3] {
        a[2] = -1.0;
    }
    assert!(matches!(
        Canonical::new(&g),
        Err(EllipseError::BoxAboveAnchors { .. })
    ));
    // planar anchor line (1.05 m .. 1.10 m) below the box top (1.12 m) over the whole box
    let mut g = prototype();
    g.anchors_in_world[0][1] = 1.05;
    g.anchors_in_world[1][1] = 1.10;
    assert!(matches!(
        Canonical::new(&g),
        Err(EllipseError::BoxAboveAnchors { .. })
    ));
    let mut g = stadium(3);
    g.tension_max_n = 200.0; // m g / tau_max > 1
    assert!(matches!(
        EllipsePlanner::new(g, PlannerSettings::thesis(false)),
        Err(EllipseError::InvalidParameter { .. })
    ));
    let mut g = stadium(3);
    g.mass_kg = f64::NAN;
    assert!(EllipsePlanner::new(g, PlannerSettings::thesis(false)).is_err());
    let robot =
        cdpr_model::Robot::from_toml_path(robots_dir().join("stadium_camera.toml")).unwrap();
    assert!(matches!(
        EllipseGeometry::from_robot(&robot, 4, None),
        Err(EllipseError::BrokenCableOutOfRange { .. })
    ));
}

#[test]
fn configs_load_for_every_broken_cable() {
    for b in 0..4 {
        let pl = config_planner("stadium_camera.toml", b, false);
        assert!(pl.z_max_in_world() < 0.0);
    }
    let robot =
        cdpr_model::Robot::from_toml_path(robots_dir().join("prototype_2dof.toml")).unwrap();
    let geo = EllipseGeometry::from_robot(
        &robot,
        2,
        Some(TensionOverride {
            tension_min_n: 1.0,
            tension_max_n: 200.0,
        }),
    )
    .unwrap();
    assert_eq!(geo.tension_max_n, 200.0);
    let pl = config_planner("prototype_2dof_200n.toml", 2, true);
    assert_eq!(pl.geometry().tension_max_n, 200.0);
}

#[test]
fn too_fast_states_get_a_verified_braking_transition_or_a_status() {
    let pl = stadium_planner(3);
    // inside the residual workspace (the thesis's p_f is outside it: no static equilibrium,
    // so no braking force exists there along -v)
    let pf = [30.0, -20.0, -15.0];
    let c = *pl.canonical();
    let mut transitions = 0;
    // mostly vertical failure velocities above v_fz,lim = 9.81 m/s (no omega window)
    for v in [
        [2.0, -1.0, -10.5],
        [3.0, -2.0, -11.0],
        [0.0, 0.0, 12.0],
        [1.0, 1.0, -13.0],
    ] {
        let s = FailureState {
            position_in_world: pf,
            velocity_in_world: v,
        };
        let direct = omega_range(&c, pl.limits(), c.to_canonical(pf), c.vec_to_canonical(v));
        let out = pl.plan(&s, Strategy::Heuristic);
        eprintln!(
            "v = {v:?}: direct {direct:?}, {:?} {:?}",
            out.status, out.report
        );
        match out.plan {
            Some(plan) => {
                assert_eq!(out.status, PlanStatus::Feasible);
                if direct.is_err() {
                    // the ellipse alone is impossible: the plan must start with braking
                    let b = plan.brake().expect("braking segment");
                    transitions += 1;
                    let (_, vb, _) = plan.sample(b.duration_s);
                    let sp = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                    assert!(sp(vb) < sp(v));
                    // continuity at the junction and a verified whole plan (finer grid)
                    let (p1, v1, _) = plan.sample(b.duration_s - 1e-9);
                    let (p2, v2, _) = plan.sample(b.duration_s + 1e-9);
                    for i in 0..3 {
                        assert!((p1[i] - p2[i]).abs() < 1e-6 && (v1[i] - v2[i]).abs() < 1e-6);
                    }
                }
                assert!(verify_plan(&plan, &pl.verify_bounds(), 2.5e-4).pass);
            }
            None => assert!(matches!(
                out.status,
                PlanStatus::TransitionFailed
                    | PlanStatus::SpeedTooHigh
                    | PlanStatus::VerificationFailed
            )),
        }
    }
    assert!(transitions >= 1, "no braking transition exercised");
}

#[test]
fn barycenter_of_thin_gamma_slivers_stays_inside_the_box() {
    // Regression: two of the 12 campaign failures (OUT, barycenter): Gamma was a sliver of
    // width ~1e-4 m and the area-centroid formula lost its precision (landing outside Gamma,
    // ellipse 8e-5 m outside the box). Canonical = world for this layout.
    let pl = config_planner("stadium_camera.toml", 3, false);
    let states = [
        (
            [115.70694812189902, -79.88010396786012, -22.674341946565956],
            [0.2800505624988125, 2.274665897423173, -0.5356467735707416],
        ),
        (
            [118.56119366422567, -78.99644308278971, -19.62316014642812],
            [0.8881066400097408, 7.6050399511681785, 0.8630300248041747],
        ),
    ];
    for (p, v) in states {
        let l = pl.select_canonical(p, v, Strategy::Barycenter).unwrap();
        let plan = pl.plan_from_landing(p, v, &l, None).unwrap();
        let rep = verify_plan(&plan, &pl.verify_bounds(), 1e-2);
        assert!(rep.pass, "{rep:?}");
        let e = plan.ellipse();
        assert!(e.center[1] - e.r[1] >= -80.0 - 1e-9 && e.center[0] - e.r[0] >= -1e-9);
    }
}
