//! The elliptical recovery of the planar point mass (thesis 6.3) on general 3-cable layouts
//! (docs/ellipse-derivation.md D.14): the two intact anchors at different heights (up to 20 %
//! of the span), any of the three cables broken.
//!
//! Every plan the planner returns is checked by an oracle that shares no code with it: the
//! sampled world trajectory is differentiated numerically (central differences) and the 2x2
//! force balance `m (a - g) = sum_j T_j u_j` in the vertical plane is solved by LU (nalgebra),
//! on a 1 ms grid; the tensions must lie in the tension window and the positions in the
//! collision box.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::needless_range_loop,
    clippy::float_cmp
)]

mod limit_compare;

use limit_compare::rel;
use nalgebra::{Matrix2, Vector2};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use recovery_ellipse::{
    EllipseGeometry, EllipsePlan, EllipsePlanner, FailureState, PlanStatus, PlannerSettings,
    Strategy as Landing, verify_plan,
};

const G: f64 = 9.81;

/// A random planar layout (world x horizontal, y up; gravity -y).
#[derive(Debug, Clone)]
struct Layout {
    anchors: [[f64; 3]; 4],
    box_min: [f64; 3],
    box_max: [f64; 3],
    mass: f64,
    tension_min: f64,
    tension_max: f64,
}

/// Height of the line through two anchors at `x` (two-point form, independent of the crate).
fn line_at(a: [f64; 3], b: [f64; 3], x: f64) -> f64 {
    a[1] + (b[1] - a[1]) * (x - a[0]) / (b[0] - a[0])
}

/// Intact anchors `[x, y]` (config order) of a geometry.
fn intact(geo: &EllipseGeometry) -> Vec<[f64; 3]> {
    (0..3)
        .filter(|&i| i != geo.broken_cable)
        .map(|i| geo.anchors_in_world[i])
        .collect()
}

/// Three anchors along the top of the frame: left, middle (anywhere between), right, each
/// raised by up to 20 % of the span; the collision box spans the anchors' x range shrunk by a
/// margin, with its top below the line through every pair of anchors over the box.
fn layout_strategy() -> impl Strategy<Value = Layout> {
    (
        0.8..20.0_f64,
        0.25..0.75_f64,
        prop::array::uniform3(0.0..0.2_f64),
        0.03..0.15_f64,
        0.6..1.5_f64,
        (0.5..20.0_f64, 4.0..15.0_f64, 0.0..0.05_f64),
    )
        .prop_map(|(span, mid, dh, margin, depth, (mass, tf, tmf))| {
            let top = 2.0 * span;
            let xs = [0.0, mid * span, span];
            let anchors: [[f64; 3]; 4] = [
                [xs[0], top + dh[0] * span, 0.0],
                [xs[1], top + dh[1] * span, 0.0],
                [xs[2], top + dh[2] * span, 0.0],
                [0.0; 3],
            ];
            let (x0, x1) = (margin * span, (1.0 - margin) * span);
            let mut yt = f64::INFINITY;
            for (i, j) in [(0, 1), (0, 2), (1, 2)] {
                for x in [x0, x1] {
                    yt = yt.min(line_at(anchors[i], anchors[j], x));
                }
            }
            let box_top = yt - 0.05 * span;
            let tension_max = tf * mass * G;
            Layout {
                anchors,
                box_min: [x0, box_top - depth * span, 0.0],
                box_max: [x1, box_top, 0.0],
                mass,
                tension_min: tmf * tension_max,
                tension_max,
            }
        })
}

/// Thesis planar settings with recoveries capped at 2 minutes.
fn settings() -> PlannerSettings {
    let mut s = PlannerSettings::thesis(true);
    s.max_duration_s = 120.0;
    s
}

fn geometry(l: &Layout, broken: usize) -> EllipseGeometry {
    EllipseGeometry {
        anchors_in_world: l.anchors,
        n_cables: 3,
        broken_cable: broken,
        planar: true,
        mass_kg: l.mass,
        g_m_s2: G,
        tension_min_n: l.tension_min,
        tension_max_n: l.tension_max,
        box_min_in_world: l.box_min,
        box_max_in_world: l.box_max,
    }
}

/// Tensions of the intact cables (config order) by an LU solve of the planar force balance
/// `m (a - g) = sum_j T_j u_j`, `g = [0, -G]`.
fn lu_tensions(geo: &EllipseGeometry, p: Vector2<f64>, a: Vector2<f64>) -> Option<Vector2<f64>> {
    let mut s = Matrix2::zeros();
    for (j, an) in intact(geo).iter().enumerate() {
        let d = Vector2::new(an[0], an[1]) - p;
        s.set_column(j, &(d / d.norm()));
    }
    s.lu().solve(&(geo.mass_kg * (a + Vector2::new(0.0, G))))
}

/// Oracle: tensions from numerically differentiated samples and an LU solve of the force
/// balance, plus the box test, on a 1 ms grid. Returns the tension extremes or the first
/// violation.
fn oracle(plan: &EllipsePlan, geo: &EllipseGeometry) -> Result<(f64, f64), String> {
    let total = plan.duration_s();
    let n = (total / 1e-3).ceil() as usize;
    let h = 2e-3;
    let pos = |t: f64| {
        let p = plan.sample(t).0;
        Vector2::new(p[0], p[1])
    };
    let (mut tmin, mut tmax) = (f64::INFINITY, f64::NEG_INFINITY);
    let tol = 1e-6 * geo.tension_max_n + 1e-3 * geo.mass_kg * G;
    for k in 0..=n {
        let t = (k as f64 * 1e-3).min(total);
        let p = pos(t);
        let acc = if t < h {
            // second-order forward difference at the start
            (2.0 * pos(t) - 5.0 * pos(t + h) + 4.0 * pos(t + 2.0 * h) - pos(t + 3.0 * h)) / (h * h)
        } else {
            (pos(t + h) - 2.0 * p + pos(t - h)) / (h * h)
        };
        for ax in 0..2 {
            if p[ax] < geo.box_min_in_world[ax] - 1e-6 || p[ax] > geo.box_max_in_world[ax] + 1e-6 {
                return Err(format!("collision at t = {t}: {p:?}"));
            }
        }
        let tau = lu_tensions(geo, p, acc).ok_or("singular structure matrix")?;
        for j in 0..2 {
            tmin = tmin.min(tau[j]);
            tmax = tmax.max(tau[j]);
            if tau[j] < geo.tension_min_n - tol || tau[j] > geo.tension_max_n + tol {
                return Err(format!("tension {j} = {} N at t = {t}", tau[j]));
            }
        }
    }
    Ok((tmin, tmax))
}

#[test]
fn every_planar_plan_on_random_uneven_layouts_passes_the_independent_oracle() {
    let mut runner = TestRunner::new(Config {
        cases: 96,
        ..Config::default()
    });
    // (states, planned, braked, planned with a tilted anchor line, verification failures,
    // shortened plans checked, of which the exact verifier passed)
    let stats = std::cell::RefCell::new((0usize, 0usize, 0usize, 0usize, 0usize, 0usize, 0usize));
    let states = (
        layout_strategy(),
        0usize..3,
        prop::collection::vec(
            (
                prop::array::uniform2(0.0..1.0_f64),
                0.0..std::f64::consts::TAU,
                0.0..1.0_f64,
            ),
            12,
        ),
    );
    runner
        .run(&states, |(lay, broken, samples)| {
            let geo = geometry(&lay, broken);
            let pl = EllipsePlanner::new(geo, settings())
                .map_err(|e| TestCaseError::fail(format!("planner: {e} for {lay:?}")))?;
            let ia = intact(&geo);
            let tilted = ia[0][1] != ia[1][1];
            let yhi = pl.z_max_in_world().min(geo.box_max_in_world[1]);
            let span = lay.anchors[2][0];
            for (k, (u, dir, sp)) in samples.iter().enumerate() {
                let p = [
                    geo.box_min_in_world[0]
                        + u[0] * (geo.box_max_in_world[0] - geo.box_min_in_world[0]),
                    geo.box_min_in_world[1] + (0.05 + 0.9 * u[1]) * (yhi - geo.box_min_in_world[1]),
                    0.0,
                ];
                let speed = 0.5 * (G * span).sqrt() * sp;
                let v = [speed * dir.cos(), speed * dir.sin(), 0.0];
                let strategy = [Landing::Barycenter, Landing::Heuristic, Landing::ThreeVar][k % 3];
                let out = pl.plan(
                    &FailureState {
                        position_in_world: p,
                        velocity_in_world: v,
                    },
                    strategy,
                );
                let mut st = stats.borrow_mut();
                st.0 += 1;
                if out.status == PlanStatus::Feasible {
                    let plan = out
                        .plan
                        .ok_or_else(|| TestCaseError::fail("feasible without plan"))?;
                    st.1 += 1;
                    st.2 += usize::from(plan.brake().is_some());
                    st.3 += usize::from(tilted);
                    oracle(&plan, &geo).map_err(|e| {
                        TestCaseError::fail(format!(
                            "{e}; layout {lay:?}, broken {broken}, p {p:?}, v {v:?}, {strategy:?}"
                        ))
                    })?;
                    if plan.brake().is_none() {
                        // The exact verifier on the (sheared) closed form against the oracle:
                        // a shortened plan it passes must pass the oracle too (same 1 ms grid).
                        let short = plan.with_duration(0.4 * plan.duration_s());
                        let rep = verify_plan(&short, &pl.verify_bounds(), 1e-3);
                        st.5 += 1;
                        if rep.pass {
                            st.6 += 1;
                            oracle(&short, &geo).map_err(|e| {
                                TestCaseError::fail(format!(
                                    "verifier passed a shortened plan the oracle rejects: {e}; \
                                     layout {lay:?}, broken {broken}, p {p:?}, v {v:?}"
                                ))
                            })?;
                        }
                    }
                } else {
                    // the conservative analysis (D.14) never proposes a plan that fails
                    st.4 += usize::from(out.status == PlanStatus::VerificationFailed);
                    prop_assert!(out.plan.is_none());
                }
            }
            Ok(())
        })
        .unwrap();
    let (n, planned, braked, tilted, failed, shortened, short_pass) = *stats.borrow();
    let share = planned as f64 / n as f64;
    println!(
        "planar general layouts: {planned} / {n} failure states planned ({:.1} %), \
         {tilted} of them with a tilted anchor line, {braked} with a braking transition; \
         {failed} verification failures; shortened to 40 %: {short_pass} / {shortened} pass \
         the exact verifier (and the oracle)",
        100.0 * share
    );
    assert_eq!(
        failed, 0,
        "conservative plans failing the exact verification"
    );
    // A planner that plans almost nothing would pass the oracle vacuously.
    assert!(share > 0.3, "share of planned states {share}");
    assert!(
        tilted as f64 > 0.9 * planned as f64,
        "tilted {tilted} of {planned}"
    );
}

/// The thesis prototype (`configs/robots/prototype_2dof_200n.toml`, A3 broken) with the right
/// anchor A2 raised by 0.10 m: plans from states across the box pass the oracle, and the
/// natural frequency is `g` over the depth of the centre below the tilted anchor line.
#[test]
fn prototype_with_a_raised_anchor_plans_verified_recoveries() {
    let robot = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/robots/prototype_2dof_200n.toml");
    let robot = cdpr_model::Robot::from_toml_path(robot).unwrap();
    let mut geo = EllipseGeometry::from_robot(&robot, 2, None).unwrap();
    geo.anchors_in_world[1][1] += 0.10;
    let pl = EllipsePlanner::new(geo, PlannerSettings::thesis(true)).unwrap();
    let (a1, a2) = (geo.anchors_in_world[0], geo.anchors_in_world[1]);
    let (mut n, mut planned) = (0, 0);
    for i in 0..6 {
        for j in 0..4 {
            let p = [0.45 + 0.08 * f64::from(i), 0.25 + 0.15 * f64::from(j), 0.0];
            for (k, st) in [Landing::Barycenter, Landing::Heuristic, Landing::ThreeVar]
                .into_iter()
                .enumerate()
            {
                let a = 0.9 * f64::from(i * 4 + j + k as i32);
                let v = [0.4 * a.cos(), 0.4 * a.sin(), 0.0];
                let out = pl.plan(
                    &FailureState {
                        position_in_world: p,
                        velocity_in_world: v,
                    },
                    st,
                );
                n += 1;
                if let Some(plan) = out.plan {
                    planned += 1;
                    oracle(&plan, &geo).unwrap_or_else(|e| panic!("{e}: {p:?} {v:?} {st:?}"));
                    // omega^2 = g / (depth of the centre below the line A1-A2)
                    let c = plan.ellipse().center;
                    let cw = plan.canonical().to_world(c);
                    let depth = line_at(a1, a2, cw[0]) - cw[1];
                    let w = plan.ellipse().omega;
                    assert!((w * w * depth - G).abs() < 1e-9 * G, "{w} {depth}");
                }
            }
        }
    }
    println!("prototype, A2 raised by 0.10 m: {planned} / {n} planned");
    assert!(planned * 2 > n, "{planned} / {n}");
}

proptest! {
    #![proptest_config(Config { cases: 64, ..Config::default() })]

    /// (D.14b): the sheared pseudo-tensions give the inverse-dynamics tensions.
    #[test]
    fn planar_pseudo_tensions_match_inverse_dynamics_on_uneven_layouts(
        lay in layout_strategy(),
        broken in 0usize..3,
        u in prop::array::uniform2(0.0..1.0_f64),
        acc in prop::array::uniform2(-6.0..6.0_f64),
    ) {
        let geo = geometry(&lay, broken);
        let pl = EllipsePlanner::new(geo, settings()).unwrap();
        let c = pl.canonical();
        let (b0, b1) = (geo.box_min_in_world, geo.box_max_in_world);
        let pw = [b0[0] + u[0] * (b1[0] - b0[0]), b0[1] + u[1] * (b1[1] - b0[1]), 0.0];
        let aw = [acc[0], acc[1], 0.0];
        let (pc, ac) = (c.to_canonical(pw), c.vec_to_canonical(aw));
        let k = c.pseudo_tensions(pc, ac);
        let tau = lu_tensions(&geo, Vector2::new(pw[0], pw[1]), Vector2::new(acc[0], acc[1])).unwrap();
        for j in 0..2 {
            let t = c.tension_from_pseudo(j, pc, k[j]);
            let col = (0..3).filter(|&i| i != broken).position(|i| i == c.cable_index[j]).unwrap();
            prop_assert!((t - tau[col]).abs() <= 1e-8 * (1.0 + tau.abs().max()), "{t} vs {}", tau[col]);
        }
    }

    /// (D.14c): about a centre below the anchor line, the harmonic motion at
    /// `omega^2 = g / h(p_c)` keeps both `tau_j / rho_j` constant, whatever the amplitude;
    /// 20 % off that frequency it does not.
    #[test]
    fn planar_natural_frequency_is_g_over_the_depth_below_the_anchor_line(
        lay in layout_strategy(),
        broken in 0usize..3,
        u in 0.3..0.7_f64,
        depth_frac in 0.3..1.5_f64,
        r in prop::array::uniform2(0.02..0.3_f64),
        ph in prop::array::uniform2(0.0..std::f64::consts::TAU),
    ) {
        let geo = geometry(&lay, broken);
        let pl = EllipsePlanner::new(geo, settings()).unwrap();
        let c = pl.canonical();
        let ia = intact(&geo);
        let span = lay.anchors[2][0];
        let x = geo.box_min_in_world[0] + u * (geo.box_max_in_world[0] - geo.box_min_in_world[0]);
        let depth = depth_frac * span;
        let pcw = [x, line_at(ia[0], ia[1], x) - depth, 0.0];
        let w2 = c.omega_sq_at(c.to_canonical(pcw)).unwrap();
        prop_assert!((w2 - G / depth).abs() < 1e-9 * w2);
        let amp = [r[0] * span, r[1] * span];
        let mu_at = |w2: f64, t: f64| {
            let w = w2.sqrt();
            let p = Vector2::from_fn(|i, _| pcw[i] + amp[i] * (w * t + ph[i]).sin());
            let a = Vector2::from_fn(|i, _| -w2 * amp[i] * (w * t + ph[i]).sin());
            let tau = lu_tensions(&geo, p, a).unwrap();
            let mut mu = [0.0; 2];
            for j in 0..2 {
                mu[j] = tau[j] / (Vector2::new(ia[j][0], ia[j][1]) - p).norm();
            }
            mu
        };
        let m0 = mu_at(w2, 0.0);
        let mo0 = mu_at(1.2 * w2, 0.0);
        let mut off: f64 = 0.0;
        for k in 1..8 {
            let t = f64::from(k) * 0.37 / w2.sqrt();
            let m = mu_at(w2, t);
            let mo = mu_at(1.2 * w2, t);
            for j in 0..2 {
                prop_assert!((m[j] - m0[j]).abs() < 1e-7 * (1.0 + m0[j].abs()), "{m:?} vs {m0:?}");
                off = off.max((mo[j] - mo0[j]).abs() / (1.0 + mo0[j].abs()));
            }
        }
        prop_assert!(off > 1e-4, "off-frequency motion kept mu constant: {off}");
    }

    /// (D.14e): below `y_max`, every box point sees both intact cables with
    /// `h / rho_j >= cos(beta_max)`; just above it, at the binding corner, some cable does not.
    #[test]
    fn planar_height_limit_bounds_the_cable_ratio_on_uneven_layouts(
        lay in layout_strategy(),
        broken in 0usize..3,
        pts in prop::collection::vec(prop::array::uniform2(0.0..1.0_f64), 50),
    ) {
        let geo = geometry(&lay, broken);
        let pl = EllipsePlanner::new(geo, settings()).unwrap();
        let cb = pl.limits().cos_beta_max;
        let ymax = pl.z_max_in_world();
        let ia = intact(&geo);
        let ratio_min = |x: f64, y: f64| {
            let h = line_at(ia[0], ia[1], x) - y;
            ia.iter().map(|a| h / (a[0] - x).hypot(a[1] - y)).fold(f64::INFINITY, f64::min)
        };
        let (b0, b1) = (geo.box_min_in_world, geo.box_max_in_world);
        for u in &pts {
            let x = b0[0] + u[0] * (b1[0] - b0[0]);
            let y = b0[1] + u[1] * (ymax - b0[1]);
            prop_assert!(ratio_min(x, y) >= cb * (1.0 - 1e-9));
        }
        let worst = [b0[0], b1[0]].iter().map(|&x| ratio_min(x, ymax + 1e-6 * lay.anchors[2][0]))
            .fold(f64::INFINITY, f64::min);
        prop_assert!(worst < cb, "y_max is not tight: {worst} >= {cb}");
    }
}

/// Level anchors are the limit of tilted ones: raising the right intact anchor of the thesis
/// prototype by 1e-6 m (so that the sheared, non-level code path runs) moves `y_max`,
/// `v_f,max`, the omega windows, the landing points and `T` by O(1e-6) only.
#[test]
fn level_prototype_is_the_limit_of_tilted_anchor_lines() {
    let robot = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/robots/prototype_2dof_200n.toml");
    let robot = cdpr_model::Robot::from_toml_path(robot).unwrap();
    let level = EllipseGeometry::from_robot(&robot, 2, None).unwrap();
    let mut tilted = level;
    tilted.anchors_in_world[1][1] += 1e-6;
    let pl0 = EllipsePlanner::new(level, PlannerSettings::thesis(true)).unwrap();
    let pl1 = EllipsePlanner::new(tilted, PlannerSettings::thesis(true)).unwrap();
    assert!(pl0.canonical().plane.iter().all(|&x| x == 0.0));
    assert!(pl1.canonical().plane[0] != 0.0);
    assert!(rel(pl0.z_max_in_world(), pl1.z_max_in_world()) < 1e-5);
    let mut compared = 0;
    for i in 0..5 {
        for j in 0..4 {
            let p = [0.5 + 0.07 * f64::from(i), 0.3 + 0.15 * f64::from(j), 0.0];
            let a = 1.3 * f64::from(i * 4 + j);
            let v = [0.3 * a.cos(), 0.3 * a.sin(), 0.0];
            let s = FailureState {
                position_in_world: p,
                velocity_in_world: v,
            };
            compared +=
                limit_compare::assert_same_answers(&pl0, &pl1, &s, 1e-4, 1e-4, 2, |_, _| {});
        }
    }
    assert!(compared >= 10, "only {compared} feasible comparisons");
}
