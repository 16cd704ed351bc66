//! The elliptical recovery on general 4-cable layouts (docs/ellipse-derivation.md D.13):
//! anchors at different heights (up to 20 % of the span), trapezoid and kite footprints.
//!
//! Every plan the planner returns is checked by an oracle that shares no code with it: the
//! sampled world trajectory is differentiated numerically (central differences) and the 3x3
//! force balance `m (a - g) = sum_j T_j u_j` is solved by LU (nalgebra), on a 1 ms grid; the
//! tensions must lie in the tension window and the positions in the collision box.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::needless_range_loop,
    clippy::float_cmp
)]

mod limit_compare;

use limit_compare::rel;
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use recovery_ellipse::{
    EllipseGeometry, EllipsePlan, EllipsePlanner, FailureState, PlanStatus, PlannerSettings,
    Strategy as Landing,
};

const G: f64 = 9.81;

/// A random layout: footprint kind, spans, anchor heights, mass and tension limit.
#[derive(Debug, Clone)]
struct Layout {
    anchors: [[f64; 3]; 4],
    box_min: [f64; 3],
    box_max: [f64; 3],
    mass: f64,
    tension_max: f64,
}

/// Point-in-convex-quadrilateral test (anchors in counter-clockwise order).
fn inside_quad(q: &[[f64; 3]; 4], x: f64, y: f64) -> bool {
    (0..4).all(|i| {
        let (a, b) = (q[i], q[(i + 1) % 4]);
        (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0]) > 0.0
    })
}

/// Height of the plane through three anchors at `(x, y)` (independent 3x3 solve).
fn plane_at(a: [[f64; 3]; 3], x: f64, y: f64) -> f64 {
    let m = Matrix3::new(
        a[0][0], a[0][1], 1.0, a[1][0], a[1][1], 1.0, a[2][0], a[2][1], 1.0,
    );
    let c = m
        .lu()
        .solve(&Vector3::new(a[0][2], a[1][2], a[2][2]))
        .unwrap();
    c[0] * x + c[1] * y + c[2]
}

fn layout_strategy() -> impl Strategy<Value = Layout> {
    (
        any::<bool>(),
        30.0..120.0_f64,
        0.4..1.0_f64,
        prop::array::uniform4(0.0..0.2_f64),
        (0.05..0.35_f64, 0.05..0.35_f64),
        (10.0..50.0_f64, 6_000.0..15_000.0_f64),
    )
        .prop_map(|(kite, span, aspect, dh, (s1, s2), (mass, tmax))| {
            let w = span * aspect;
            let top = 30.0;
            // counter-clockwise footprints
            let xy: [[f64; 2]; 4] = if kite {
                // kite: diagonals on the axes, the cross point off-centre
                [
                    [-span * (0.5 - s1 * 0.5), 0.0],
                    [0.0, -w * 0.5],
                    [span * (0.5 + s2 * 0.5), 0.0],
                    [0.0, w * 0.5 * (1.0 + s1)],
                ]
            } else {
                // trapezoid: long base below, shorter top edge shifted
                [
                    [0.0, 0.0],
                    [span, 0.0],
                    [span * (1.0 - s2), w],
                    [span * s1, w],
                ]
            };
            let anchors: [[f64; 3]; 4] =
                core::array::from_fn(|i| [xy[i][0], xy[i][1], top + dh[i] * span]);
            // collision box: the largest centred shrink of the bounding box inside the quad
            let (mut x0, mut x1, mut y0, mut y1) = (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            );
            for p in &xy {
                x0 = x0.min(p[0]);
                x1 = x1.max(p[0]);
                y0 = y0.min(p[1]);
                y1 = y1.max(p[1]);
            }
            let c = [
                xy.iter().map(|p| p[0]).sum::<f64>() / 4.0,
                xy.iter().map(|p| p[1]).sum::<f64>() / 4.0,
            ];
            let mut k = 1.0;
            while k > 0.05 {
                let bx = [c[0] + k * (x0 - c[0]), c[0] + k * (x1 - c[0])];
                let by = [c[1] + k * (y0 - c[1]), c[1] + k * (y1 - c[1])];
                if bx
                    .iter()
                    .all(|&x| by.iter().all(|&y| inside_quad(&anchors, x, y)))
                {
                    x0 = bx[0];
                    x1 = bx[1];
                    y0 = by[0];
                    y1 = by[1];
                    break;
                }
                k -= 0.02;
            }
            // box top: below every 3-anchor plane at every footprint corner
            let mut zt = f64::INFINITY;
            for b in 0..4 {
                let tri: [[f64; 3]; 3] = core::array::from_fn(|j| anchors[(b + 1 + j) % 4]);
                for &x in &[x0, x1] {
                    for &y in &[y0, y1] {
                        zt = zt.min(plane_at(tri, x, y));
                    }
                }
            }
            Layout {
                anchors,
                box_min: [x0, y0, 0.0],
                box_max: [x1, y1, zt - 0.5],
                mass,
                tension_max: tmax,
            }
        })
}

/// Thesis settings with recoveries capped at 5 minutes (longer plans are no recovery).
fn settings() -> PlannerSettings {
    let mut s = PlannerSettings::thesis(false);
    s.max_duration_s = 300.0;
    s
}

fn geometry(l: &Layout, broken: usize) -> EllipseGeometry {
    EllipseGeometry {
        anchors_in_world: l.anchors,
        n_cables: 4,
        broken_cable: broken,
        planar: false,
        mass_kg: l.mass,
        g_m_s2: G,
        tension_min_n: 0.0,
        tension_max_n: l.tension_max,
        box_min_in_world: l.box_min,
        box_max_in_world: l.box_max,
    }
}

/// Oracle: tensions from numerically differentiated samples and an LU solve of the force
/// balance, plus the box test, on a 1 ms grid. Returns the first violation, if any.
fn oracle(plan: &EllipsePlan, geo: &EllipseGeometry) -> Result<(f64, f64), String> {
    let intact: Vec<[f64; 3]> = (0..4)
        .filter(|&i| i != geo.broken_cable)
        .map(|i| geo.anchors_in_world[i])
        .collect();
    let total = plan.duration_s();
    let n = (total / 1e-3).ceil() as usize;
    // h = 2 ms: truncation ~ h^2 omega^4 r / 12 and rounding ~ ulp(p) / h^2 both < 1e-5 m/s^2
    let h = 2e-3;
    let pos = |t: f64| Vector3::from(plan.sample(t).0);
    let (mut tmin, mut tmax) = (f64::INFINITY, f64::NEG_INFINITY);
    let tol = 1e-6 * geo.tension_max_n + 0.05;
    for k in 0..=n {
        let t = (k as f64 * 1e-3).min(total);
        let p = pos(t);
        let acc = if t < h {
            // second-order forward difference at the start
            (2.0 * pos(t) - 5.0 * pos(t + h) + 4.0 * pos(t + 2.0 * h) - pos(t + 3.0 * h)) / (h * h)
        } else {
            (pos(t + h) - 2.0 * p + pos(t - h)) / (h * h)
        };
        for ax in 0..3 {
            if p[ax] < geo.box_min_in_world[ax] - 1e-6 || p[ax] > geo.box_max_in_world[ax] + 1e-6 {
                return Err(format!("collision at t = {t}: {p:?}"));
            }
        }
        let mut s = Matrix3::zeros();
        for (j, a) in intact.iter().enumerate() {
            let d = Vector3::from(*a) - p;
            s.set_column(j, &(d / d.norm()));
        }
        let f = geo.mass_kg * (acc - Vector3::new(0.0, 0.0, -G));
        let tau = s.lu().solve(&f).ok_or("singular structure matrix")?;
        for j in 0..3 {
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
fn every_plan_on_random_uneven_layouts_passes_the_independent_oracle() {
    let mut runner = TestRunner::new(Config {
        cases: 64,
        ..Config::default()
    });
    let stats = std::cell::RefCell::new((0usize, 0usize, 0usize));
    let states = (
        layout_strategy(),
        0usize..4,
        prop::collection::vec(
            (
                prop::array::uniform3(0.0..1.0_f64),
                prop::array::uniform3(-1.0..1.0_f64),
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
            let zhi = pl.z_max_in_world().min(geo.box_max_in_world[2]);
            for (k, (u, d, sp)) in samples.iter().enumerate() {
                let p = [
                    geo.box_min_in_world[0]
                        + u[0] * (geo.box_max_in_world[0] - geo.box_min_in_world[0]),
                    geo.box_min_in_world[1]
                        + u[1] * (geo.box_max_in_world[1] - geo.box_min_in_world[1]),
                    geo.box_min_in_world[2] + (0.05 + 0.9 * u[2]) * (zhi - geo.box_min_in_world[2]),
                ];
                let dn = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-9);
                let speed = 8.0 * sp;
                let v = [speed * d[0] / dn, speed * d[1] / dn, speed * d[2] / dn];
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
                    oracle(&plan, &geo).map_err(|e| {
                        TestCaseError::fail(format!(
                            "{e}; layout {lay:?}, broken {broken}, p {p:?}, v {v:?}, {strategy:?}"
                        ))
                    })?;
                } else {
                    prop_assert!(out.plan.is_none());
                }
            }
            Ok(())
        })
        .unwrap();
    let (n, planned, braked) = *stats.borrow();
    let share = planned as f64 / n as f64;
    println!(
        "general layouts: {planned} / {n} failure states planned ({:.1} %), {braked} with a braking transition",
        100.0 * share
    );
    // The states are uniform in the box with |v| up to 8 m/s: a planner that plans almost
    // nothing would pass the oracle vacuously.
    assert!(share > 0.3, "share of planned states {share}");
}

/// Tensions of the intact cables (config order) by an LU solve of the force balance.
fn lu_tensions(geo: &EllipseGeometry, p: Vector3<f64>, a: Vector3<f64>) -> Vector3<f64> {
    let mut s = Matrix3::zeros();
    let mut j = 0;
    for i in 0..4 {
        if i != geo.broken_cable {
            let d = Vector3::from(geo.anchors_in_world[i]) - p;
            s.set_column(j, &(d / d.norm()));
            j += 1;
        }
    }
    s.lu()
        .solve(&(geo.mass_kg * (a + Vector3::new(0.0, 0.0, G))))
        .unwrap()
}

proptest! {
    #![proptest_config(Config { cases: 64, ..Config::default() })]

    /// (D.13b): the sheared pseudo-tensions give the inverse-dynamics tensions on any layout.
    #[test]
    fn pseudo_tensions_match_inverse_dynamics_on_uneven_layouts(
        lay in layout_strategy(),
        broken in 0usize..4,
        u in prop::array::uniform3(0.0..1.0_f64),
        acc in prop::array::uniform3(-6.0..6.0_f64),
    ) {
        let geo = geometry(&lay, broken);
        let pl = EllipsePlanner::new(geo, settings()).unwrap();
        let c = pl.canonical();
        let pw = [
            geo.box_min_in_world[0] + u[0] * (geo.box_max_in_world[0] - geo.box_min_in_world[0]),
            geo.box_min_in_world[1] + u[1] * (geo.box_max_in_world[1] - geo.box_min_in_world[1]),
            geo.box_min_in_world[2] + u[2] * (pl.z_max_in_world().min(geo.box_max_in_world[2]) - geo.box_min_in_world[2]),
        ];
        let (pc, ac) = (c.to_canonical(pw), c.vec_to_canonical(acc));
        let k = c.pseudo_tensions(pc, ac);
        let tau = lu_tensions(&geo, Vector3::from(pw), Vector3::from(acc));
        for j in 0..3 {
            let t = c.tension_from_pseudo(j, pc, k[j]);
            let col = (0..4).filter(|&i| i != broken).position(|i| i == c.cable_index[j]).unwrap();
            prop_assert!((t - tau[col]).abs() <= 1e-8 * (1.0 + tau.abs().max()), "{t} vs {}", tau[col]);
        }
    }

    /// (D.13c): about a centre `p_c` below the anchor plane, the harmonic motion at
    /// `omega^2 = g / h(p_c)` keeps every `tau_j / rho_j` constant (a linear restoring force
    /// about `p_c`), whatever the amplitude; 20 % off that frequency it does not.
    #[test]
    fn natural_frequency_of_a_centre_is_g_over_its_depth_below_the_anchor_plane(
        lay in layout_strategy(),
        broken in 0usize..4,
        u in prop::array::uniform2(0.3..0.7_f64),
        r in prop::array::uniform3(0.5..4.0_f64),
        ph in prop::array::uniform3(0.0..std::f64::consts::TAU),
    ) {
        let geo = geometry(&lay, broken);
        let pl = EllipsePlanner::new(geo, settings()).unwrap();
        let c = pl.canonical();
        let intact: Vec<[f64; 3]> = (0..4).filter(|&i| i != broken).map(|i| geo.anchors_in_world[i]).collect();
        let (x, y) = (
            geo.box_min_in_world[0] + u[0] * (geo.box_max_in_world[0] - geo.box_min_in_world[0]),
            geo.box_min_in_world[1] + u[1] * (geo.box_max_in_world[1] - geo.box_min_in_world[1]),
        );
        // depth below the plane through the intact anchors (independent solve)
        let zp = plane_at([intact[0], intact[1], intact[2]], x, y);
        let pcw = [x, y, zp - 12.0];
        let w2 = c.omega_sq_at(c.to_canonical(pcw)).unwrap();
        prop_assert!((w2 - G / 12.0).abs() < 1e-9 * w2);
        let mu_at = |w2: f64, t: f64| {
            let w = w2.sqrt();
            let p = Vector3::from_fn(|i, _| pcw[i] + r[i] * (w * t + ph[i]).sin());
            let a = Vector3::from_fn(|i, _| -w2 * r[i] * (w * t + ph[i]).sin());
            let tau = lu_tensions(&geo, p, a);
            let mut mu = [0.0; 3];
            for j in 0..3 {
                mu[j] = tau[j] / (Vector3::from(intact[j]) - p).norm();
            }
            mu
        };
        let m0 = mu_at(w2, 0.0);
        let mut off: f64 = 0.0;
        for k in 1..8 {
            let t = f64::from(k) * 0.37;
            let m = mu_at(w2, t);
            let mo = mu_at(1.2 * w2, t);
            let mo0 = mu_at(1.2 * w2, 0.0);
            for j in 0..3 {
                prop_assert!((m[j] - m0[j]).abs() < 1e-7 * (1.0 + m0[j].abs()));
                off = off.max((mo[j] - mo0[j]).abs());
            }
        }
        prop_assert!(off > 1e-3, "off-frequency motion kept mu constant: {off}");
    }

    /// (D.13e): below `z_max`, every box point sees every intact cable with
    /// `h / rho_j >= cos(beta_max)`; just above it, at the binding corner, some cable does not.
    #[test]
    fn height_limit_bounds_the_cable_ratio_on_uneven_layouts(
        lay in layout_strategy(),
        broken in 0usize..4,
        pts in prop::collection::vec(prop::array::uniform3(0.0..1.0_f64), 50),
    ) {
        let geo = geometry(&lay, broken);
        let pl = EllipsePlanner::new(geo, settings()).unwrap();
        let cb = pl.limits().cos_beta_max;
        let zmax = pl.z_max_in_world();
        let intact: Vec<[f64; 3]> = (0..4).filter(|&i| i != broken).map(|i| geo.anchors_in_world[i]).collect();
        let tri = [intact[0], intact[1], intact[2]];
        let ratio_min = |x: f64, y: f64, z: f64| {
            let h = plane_at(tri, x, y) - z;
            intact.iter().map(|a| h / (Vector3::from(*a) - Vector3::new(x, y, z)).norm()).fold(f64::INFINITY, f64::min)
        };
        let (b0, b1) = (geo.box_min_in_world, geo.box_max_in_world);
        for u in &pts {
            let (x, y) = (b0[0] + u[0] * (b1[0] - b0[0]), b0[1] + u[1] * (b1[1] - b0[1]));
            let z = b0[2] + u[2] * (zmax - b0[2]);
            prop_assert!(ratio_min(x, y, z) >= cb * (1.0 - 1e-9));
        }
        let worst = [b0[0], b1[0]].iter().flat_map(|&x| [b0[1], b1[1]].map(move |y| (x, y)))
            .map(|(x, y)| ratio_min(x, y, zmax + 1e-3)).fold(f64::INFINITY, f64::min);
        prop_assert!(worst < cb, "z_max is not tight: {worst} >= {cb}");
    }
}

/// The level rectangle is the limit of uneven layouts: heights raised by 1e-3 m + up to 1e-4 m and
/// one anchor moved by 1e-3 m (so the general frame is used) give the same frequency windows,
/// `v_f,max`, bounds and plans as the thesis's level rectangle, to 1e-3 relative (the
/// perturbation itself moves them by ~1e-4).
#[test]
fn level_rectangle_is_the_limit_of_uneven_layouts() {
    let robot = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/robots/stadium_camera.toml");
    let robot = cdpr_model::Robot::from_toml_path(robot).unwrap();
    let states = [
        ([84.26, -57.48, -13.53], [6.3, -3.5, -0.79]),
        ([40.0, -30.0, -20.0], [2.0, 1.0, 0.5]),
        ([70.0, -20.0, -8.0], [-1.0, -3.0, 1.0]),
        ([20.0, -60.0, -25.0], [0.5, 0.5, -1.0]),
    ];
    let mut compared = 0;
    for broken in 0..4 {
        let level = EllipseGeometry::from_robot(&robot, broken, None).unwrap();
        let mut uneven = level;
        for (i, a) in uneven.anchors_in_world.iter_mut().enumerate() {
            a[2] += 1e-3 + 1e-4 * (i as f64) / 3.0;
        }
        uneven.anchors_in_world[(broken + 2) % 4][0] += 1e-3;
        let pl0 = EllipsePlanner::new(level, PlannerSettings::thesis(false)).unwrap();
        let pl1 = EllipsePlanner::new(uneven, PlannerSettings::thesis(false)).unwrap();
        assert!(pl0.canonical().plane.iter().all(|&x| x == 0.0));
        assert!(pl1.canonical().plane[0] != 0.0 || pl1.canonical().plane[1] != 0.0);
        assert!(rel(pl0.z_max_in_world(), pl1.z_max_in_world()) < 1e-3);
        for (p, v) in states {
            let s = FailureState {
                position_in_world: p,
                velocity_in_world: v,
            };
            compared +=
                limit_compare::assert_same_answers(&pl0, &pl1, &s, 1e-3, 1e-2, 3, |a, _| {
                    // the same landing point has the same conservative time in both frames
                    let t_cross = recovery_ellipse::t_min(
                        pl1.canonical(),
                        pl1.limits().kw,
                        pl1.canonical().to_canonical(p),
                        pl1.canonical().vec_to_canonical(v),
                        pl1.canonical().to_canonical(a.landing_in_world),
                    );
                    assert!(rel(a.t_min_s, t_cross) < 1e-3, "{} vs {t_cross}", a.t_min_s);
                });
        }
    }
    assert!(compared >= 16, "only {compared} feasible comparisons");
}
