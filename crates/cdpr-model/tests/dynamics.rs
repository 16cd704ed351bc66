//! Dynamics: M_eq / N against the platform and pulley equations, inverse
//! dynamics against the thesis' explicit 2x2 formulas (6.5, 6.33, 6.42),
//! static tension distribution, leave-one-out residuals.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(clippy::needless_range_loop, clippy::cast_lossless, clippy::float_cmp)]

mod common;
use cdpr_model::dynamics::{Dynamics, TensionStatus, all_cables};
use cdpr_model::fk::{FkStatus, LeaveOneOutSolver};
use cdpr_model::kinematics::Kinematics;
use cdpr_model::tension::{DistributionStatus, distribute_tensions};
use common::{ALL, pose_from_unit, robot, twist_from};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    /// For arbitrary torques, the acceleration from M_eq, N (6.36) together with the
    /// tensions of the pulley equation (6.27) satisfies the platform equation (6.24).
    #[test]
    fn meq_and_n_are_consistent_with_platform_and_pulley_equations(
        u in prop::collection::vec(0.0f64..1.0, 6),
        w in prop::collection::vec(-1.0f64..1.0, 6),
        t in prop::collection::vec(0.0f64..1.0, 12),
    ) {
        for name in ALL {
            let r = robot(name);
            let n = r.dof();
            let m = r.n_cables();
            let x = pose_from_unit(&r, &u, 0.1, 0.4);
            let xi = twist_from(&r, &w, 0.5, 0.5);
            let torques: Vec<f64> = r.cables().iter().zip(&t).map(|(c, s)| s * c.tension_max_n * c.drum_radius_m * 0.5).collect();
            let mut dy = Dynamics::new(&r);
            let mut xdd = vec![0.0; n];
            prop_assert!(dy.forward_acceleration(&x, &xi, &torques, &mut xdd).unwrap());
            // tensions from the pulley equation: tau = (T - I beta_dd - C beta_dot) / r
            let mut bd = vec![0.0; m];
            let mut bdd = vec![0.0; m];
            dy.jacobian().pulley_rates(&xi, &mut bd).unwrap();
            dy.jacobian().pulley_accelerations(&xi, &xdd, &mut bdd).unwrap();
            let tau: Vec<f64> = (0..m).map(|i| {
                let c = &r.cables()[i];
                (torques[i] - c.winch_inertia_kg_m2 * bdd[i] - c.winch_damping_nm_s_per_rad * bd[i]) / c.drum_radius_m
            }).collect();
            let mut wc = vec![0.0; n];
            dy.kinematics().wrench_from_tensions(&tau, &mut wc).unwrap();
            let mut mm = [[0.0; 6]; 6];
            dy.mass_matrix(&mut mm);
            let mut bias = vec![0.0; n];
            dy.bias_wrench(&xi, &mut bias);
            for p in 0..n {
                let lhs: f64 = (0..n).map(|q| mm[p][q] * xdd[q]).sum();
                let rhs = wc[p] + bias[p];
                prop_assert!((lhs - rhs).abs() < 1e-8 * (1.0 + lhs.abs() + rhs.abs()), "{} row {}: {} vs {}", name, p, lhs, rhs);
            }
            // and inverse dynamics of that motion reproduces S tau (min-norm may differ in tau
            // for redundant robots, never in the wrench)
            let mut tau_id = vec![0.0; m];
            let mut tq = vec![0.0; m];
            let st = dy.inverse_dynamics(&x, &xi, &xdd, all_cables(m), &vec![0.0; m], &mut tau_id, &mut tq).unwrap();
            prop_assert_eq!(st, TensionStatus::Exact);
            let mut w2 = vec![0.0; n];
            dy.kinematics().wrench_from_tensions(&tau_id, &mut w2).unwrap();
            for p in 0..n {
                prop_assert!((w2[p] - wc[p]).abs() < 1e-7 * (1.0 + wc[p].abs()));
            }
            if m == n {
                for i in 0..m {
                    prop_assert!((tq[i] - torques[i]).abs() < 1e-8 * (1.0 + torques[i].abs()));
                }
            }
        }
    }
}

/// Thesis (6.33)/(6.42): prototype with cables 0, 1 active and the third cable a
/// known force tau_3 = m3 g; compared with the explicit S^-1 of (6.5).
#[test]
fn prototype_inverse_dynamics_matches_explicit_formulas() {
    let r = robot("prototype_2dof");
    let (m, g, tau3) = (1.036, 9.81, 0.513 * 9.81);
    let x = [0.6, 0.7];
    let xi = [0.3, -0.2];
    let xdd = [1.5, 0.5];
    let mut dy = Dynamics::new(&r);
    let mut tau = [0.0; 3];
    let mut tq = [0.0; 3];
    let st = dy
        .inverse_dynamics(&x, &xi, &xdd, 0b011, &[0.0, 0.0, tau3], &mut tau, &mut tq)
        .unwrap();
    assert_eq!(st, TensionStatus::Exact);
    let a = [(0.43, 1.13), (0.865, 1.13), (0.035, 0.87)];
    let phi: Vec<f64> = a
        .iter()
        .map(|(ax, ay)| (ay - x[1]).atan2(ax - x[0]))
        .collect();
    let f3 = [tau3 * phi[2].cos(), tau3 * phi[2].sin()];
    // (6.42) with w_ext = weight + f3
    let w = [m * xdd[0] - f3[0], m * xdd[1] + m * g - f3[1]];
    let det = phi[0].cos() * phi[1].sin() - phi[1].cos() * phi[0].sin();
    let t1 = (phi[1].sin() * w[0] - phi[1].cos() * w[1]) / det;
    let t2 = (-phi[0].sin() * w[0] + phi[0].cos() * w[1]) / det;
    assert!(
        (tau[0] - t1).abs() < 1e-9 && (tau[1] - t2).abs() < 1e-9,
        "{tau:?} vs {t1} {t2}"
    );
    assert!((tau[2] - tau3).abs() < 1e-15);
    // motor torques (6.26) with beta_dot = J xd, beta_dd = J_dot xd + J xdd from (6.13), (6.18)-(6.21)
    let (ii, c, rr) = (6.8414e-4, 5e-3, 0.03825);
    for i in 0..2 {
        let (ax, ay) = a[i];
        let l = ((x[0] - ax).powi(2) + (x[1] - ay).powi(2)).sqrt();
        let j = [(ax - x[0]) / (rr * l), (ay - x[1]) / (rr * l)];
        let ld = ((x[0] - ax) * xi[0] + (x[1] - ay) * xi[1]) / l; // (6.17)
        let jd = [
            (-xi[0] * l - ld * (ax - x[0])) / (rr * l * l), // (6.18)
            (-xi[1] * l - ld * (ay - x[1])) / (rr * l * l), // (6.19)
        ];
        let bd = j[0] * xi[0] + j[1] * xi[1];
        let bdd = jd[0] * xi[0] + jd[1] * xi[1] + j[0] * xdd[0] + j[1] * xdd[1];
        let expect = ii * bdd + c * bd + rr * tau[i];
        assert!(
            (tq[i] - expect).abs() < 1e-12,
            "cable {i}: {} vs {expect}",
            tq[i]
        );
    }
}

/// Platform acceleration (6.24) of a point mass by hand: `a = g + sum_i tau_i u_i / m` with
/// `u_i` the unit vector from the platform to anchor i (point masses: attachment at the
/// centre), for the prototype and the spatial cube; zero tensions give free fall.
#[test]
fn platform_acceleration_of_point_masses_by_hand() {
    for (name, x) in [
        ("prototype_2dof", vec![0.6, 0.7]),
        ("spatial_cube_4", vec![0.7, -1.1, -1.2]),
    ] {
        let r = robot(name);
        let (n, m) = (r.dof(), r.n_cables());
        let mut dy = Dynamics::new(&r);
        let xi = vec![0.3; n];
        dy.update(&x, &xi).unwrap();
        let tau: Vec<f64> = (0..m).map(|i| 5.0 + 3.0 * i as f64).collect();
        let g = r.gravity_in_world_m_s2();
        let mut expect: Vec<f64> = (0..n).map(|k| g[k]).collect();
        for (i, c) in r.cables().iter().enumerate() {
            let d: Vec<f64> = (0..n).map(|k| c.anchor_in_world[k] - x[k]).collect();
            let l = d.iter().map(|v| v * v).sum::<f64>().sqrt();
            for k in 0..n {
                expect[k] += tau[i] * d[k] / l / r.mass_kg();
            }
        }
        let mut acc = vec![0.0; n];
        assert!(dy.platform_acceleration(&xi, &tau, &mut acc).unwrap());
        for k in 0..n {
            assert!(
                (acc[k] - expect[k]).abs() < 1e-12 * (1.0 + expect[k].abs()),
                "{name} {k}"
            );
        }
        assert!(
            dy.platform_acceleration(&xi, &vec![0.0; m], &mut acc)
                .unwrap()
        );
        for k in 0..n {
            assert!((acc[k] - g[k]).abs() < 1e-15, "{name} free fall {k}");
        }
    }
}

/// Static tension distribution: the result reproduces the weight within the limits
/// at every robot's home pose and safe points.
#[test]
fn static_tensions_balance_gravity_within_limits() {
    for name in ALL {
        let r = robot(name);
        let n = r.dof();
        let m = r.n_cables();
        let mut poses = vec![r.home_pose().to_vec()];
        if !r.motion().is_rigid() {
            poses.extend(
                r.safe_points()
                    .iter()
                    .map(|p| p.position_in_world.as_slice()[..n].to_vec()),
            );
        }
        for x in poses {
            let mut ik = Kinematics::new(&r);
            ik.update(&x).unwrap();
            let g = r.gravity_in_world_m_s2() * r.mass_kg();
            let mut w = vec![0.0; n];
            for k in 0..r.motion().point_dim() {
                w[k] = -g[k];
            }
            let mut tau = vec![0.0; m];
            let st = distribute_tensions(&r, &ik, &w, &mut tau).unwrap();
            assert_eq!(st, DistributionStatus::Feasible, "{name} at {x:?}");
            let mut wc = vec![0.0; n];
            ik.wrench_from_tensions(&tau, &mut wc).unwrap();
            for k in 0..n {
                assert!((wc[k] - w[k]).abs() < 1e-6 * (1.0 + w[k].abs()), "{name}");
            }
            for (t, c) in tau.iter().zip(r.cables()) {
                assert!(*t >= c.tension_min_n - 1e-9 && *t <= c.tension_max_n + 1e-9);
            }
        }
    }
}

/// A wrench beyond the capacity of the cables is reported infeasible.
#[test]
fn static_tensions_report_infeasible() {
    let r = robot("prototype_2dof");
    let mut ik = Kinematics::new(&r);
    ik.update(&[0.65, 0.85]).unwrap();
    let mut tau = [0.0; 3];
    // 100 N upward with 20 N cables
    let st = distribute_tensions(&r, &ik, &[0.0, 100.0], &mut tau).unwrap();
    assert_eq!(st, DistributionStatus::Infeasible);
    // a downward pull cannot be produced by cables that all point upwards/sideways-up
    let st = distribute_tensions(&r, &ik, &[0.0, -5.0], &mut tau).unwrap();
    assert_eq!(st, DistributionStatus::Infeasible);
}

/// Leave-one-out: consistent lengths give ~zero residuals; a cable whose measured
/// length is off (slack / broken winch run-out) is singled out.
#[test]
fn leave_one_out_flags_the_inconsistent_cable() {
    for name in [
        "prototype_2dof",
        "planar_square_4",
        "spatial_cube_4",
        "stadium_camera",
        "ipanema_8",
    ] {
        let r = robot(name);
        let x = r.home_pose().to_vec();
        let mut ik = Kinematics::new(&r);
        ik.update(&x).unwrap();
        let l = ik.lengths_m().to_vec();
        let mut loo = LeaveOneOutSolver::new(&r);
        let res = loo.evaluate(&l, &x).unwrap();
        for k in 0..r.n_cables() {
            assert!(
                matches!(res.status[k], FkStatus::Solved | FkStatus::Ambiguous),
                "{name} {k}: {:?}",
                res.status[k]
            );
            assert!(
                res.residual_m[k].abs() < 1e-7,
                "{name} {k}: {}",
                res.residual_m[k]
            );
        }
        let bad = r.n_cables() - 1;
        let mut lb = l.clone();
        let size = (r.collision_box().max_in_world - r.collision_box().min_in_world).norm();
        lb[bad] += 0.02 * size;
        let res = loo.evaluate(&lb, &x).unwrap();
        // without the bad cable the pose is exact, so its predicted length misses by the offset
        assert!(
            (res.residual_m[bad] + 0.02 * size).abs() < 1e-6 * size,
            "{name}: {:?}",
            &res.residual_m[..r.n_cables()]
        );
        assert!(res.max_abs_residual_m() >= 0.02 * size * (1.0 - 1e-6));
        if r.n_cables() >= r.dof() + 2 {
            assert_eq!(res.isolate(r.dof()).map(|w| w.0), Some(bad), "{name}");
        } else {
            assert_eq!(res.isolate(r.dof()), None);
        }
    }
}

/// The CLI report lists lengths, S, J and feasible static tensions; an
/// unreachable equilibrium is reported as such.
#[test]
fn pose_report_renders_kinematics_and_static_tensions() {
    let r = robot("prototype_2dof");
    let text = cdpr_model::report::pose_report(&r, &[0.65, 0.85]).unwrap();
    assert!(text.contains("structure matrix S (2 x 3)"));
    assert!(text.contains("Jacobian J"));
    assert!(text.contains("static tensions"));
    assert!(!text.contains("no feasible"));
    // cable 0 length at SP: |(0.65 - 0.43, 0.85 - 1.13)|
    let l0 = (0.22f64 * 0.22 + 0.28 * 0.28).sqrt();
    assert!(text.contains(&format!("{l0:.5}")), "{text}");
    // far right and low: the two upper cables cannot hold the weight within 20 N
    let text = cdpr_model::report::pose_report(&robot("prototype_2dof"), &[0.9, 1.09]).unwrap();
    assert!(text.contains("no feasible static tensions"), "{text}");
    assert!(cdpr_model::report::pose_report(&r, &[0.65]).is_err());
}
