//! Simulator against analytic solutions: free fall, pendulum period, energy
//! balance without damping, static equilibrium, broken-cable winch spin-up.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(clippy::needless_range_loop, clippy::cast_lossless, clippy::float_cmp)]

mod common;
use cdpr_model::Robot;
use cdpr_model::kinematics::Kinematics;
use cdpr_model::sim::{SimParams, Simulator};
use cdpr_model::tension::{DistributionStatus, distribute_tensions};
use common::robot;

fn static_tensions(r: &Robot, x: &[f64]) -> Vec<f64> {
    let mut ik = Kinematics::new(r);
    ik.update(x).unwrap();
    let g = r.gravity_in_world_m_s2() * r.mass_kg();
    let mut w = vec![0.0; r.dof()];
    for k in 0..r.motion().point_dim() {
        w[k] = -g[k];
    }
    let mut tau = vec![0.0; r.n_cables()];
    assert_eq!(
        distribute_tensions(r, &ik, &w, &mut tau).unwrap(),
        DistributionStatus::Feasible
    );
    tau
}

/// All cables cut: the platform falls as p0 + v0 t + g t^2 / 2, and every
/// winch under constant torque T spins up as beta_dot = T/C (1 - exp(-C t / I)).
#[test]
fn free_fall_and_free_winches_match_analytic_solution() {
    for name in ["prototype_2dof", "spatial_cube_4", "ipanema_8"] {
        let r = robot(name);
        let n = r.dof();
        let m = r.n_cables();
        let x0 = r.home_pose().to_vec();
        let v0: Vec<f64> = (0..n)
            .map(|k| {
                if k < r.motion().point_dim() {
                    0.1 * (k as f64 + 1.0)
                } else {
                    0.0
                }
            })
            .collect();
        let tau0 = static_tensions(&r, &x0);
        let mut sim = Simulator::new(
            &r,
            &x0,
            &v0,
            &tau0,
            SimParams {
                dt_s: 1e-3,
                ..SimParams::default()
            },
        )
        .unwrap();
        let torques: Vec<f64> = sim.torques_nm().to_vec();
        for i in 0..m {
            sim.cut_cable(i).unwrap();
        }
        let bd0: Vec<f64> = sim.winch_rates_rad_s().to_vec();
        sim.run_steps(300);
        let t = sim.time_s();
        let g = r.gravity_in_world_m_s2();
        let mut x = vec![0.0; n];
        sim.pose(&mut x).unwrap();
        for k in 0..r.motion().point_dim() {
            let expect = x0[k] + v0[k] * t + 0.5 * g[k] * t * t;
            assert!(
                (x[k] - expect).abs() < 1e-9,
                "{name} axis {k}: {} vs {expect}",
                x[k]
            );
        }
        assert!(sim.tensions_n().iter().all(|t| *t == 0.0));
        for (i, c) in r.cables().iter().enumerate() {
            let (ii, cc) = (c.winch_inertia_kg_m2, c.winch_damping_nm_s_per_rad);
            let expect = if cc > 0.0 {
                torques[i] / cc * (1.0 - (-cc * t / ii).exp()) + bd0[i] * (-cc * t / ii).exp()
            } else {
                bd0[i] + torques[i] / ii * t
            };
            let got = sim.winch_rates_rad_s()[i];
            assert!(
                (got - expect).abs() < 1e-6 * (1.0 + expect.abs()),
                "{name} winch {i}: {got} vs {expect}"
            );
        }
    }
}

/// Broken cable while holding a load: the tension vanishes, the winch reels in
/// (positive beta_dot) at about T/I, the platform starts to fall away from it.
#[test]
fn broken_cable_winch_spins_up_with_the_right_sign_and_rate() {
    let r = robot("prototype_2dof");
    let x0 = [0.65, 0.85];
    let tau0 = static_tensions(&r, &x0);
    let mut sim = Simulator::new(&r, &x0, &[0.0, 0.0], &tau0, SimParams::default()).unwrap();
    sim.run_steps(100);
    let t_before = sim.tensions_n()[0];
    assert!(
        (t_before - tau0[0]).abs() < 0.05 * tau0[0],
        "steady before the cut: {t_before} vs {}",
        tau0[0]
    );
    let torque0 = sim.torques_nm()[0];
    assert!(torque0 > 0.0);
    sim.cut_cable(0).unwrap();
    let dt = 0.01;
    sim.run_steps((dt / sim.dt_s()).round() as usize);
    assert_eq!(sim.tensions_n()[0], 0.0);
    let c = &r.cables()[0];
    let rate = sim.winch_rates_rad_s()[0];
    let expect = torque0 / c.winch_damping_nm_s_per_rad
        * (1.0 - (-c.winch_damping_nm_s_per_rad * dt / c.winch_inertia_kg_m2).exp());
    assert!(rate > 0.0, "the freed winch must reel in");
    assert!((rate - expect).abs() < 0.02 * expect, "{rate} vs {expect}");
    // the other winches see their cables keep (some) tension
    assert!(sim.tensions_n()[1] > 0.0);
}

/// A single cable from a fixed anchor with a (practically) locked winch is a
/// pendulum: small-amplitude period 2 pi sqrt(L / g), L the stretched length.
#[test]
fn single_cable_pendulum_has_the_analytic_period() {
    let base = std::fs::read_to_string(format!(
        "{}/../../configs/robots/prototype_2dof.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    // lock the winches with a huge inertia; no damping anywhere
    let text = base.replace(
        "winch_inertia_kg_m2 = 6.8414e-4",
        "winch_inertia_kg_m2 = 1.0e9",
    );
    let r = Robot::from_toml_str(&text, "pendulum").unwrap();
    let (ax, ay) = (0.43, 1.13);
    let len = 0.6;
    let th0: f64 = 0.02;
    let x0 = [ax + len * th0.sin(), ay - len * th0.cos()];
    let g = 9.81;
    let m = r.mass_kg();
    let tension = m * g * th0.cos();
    let params = SimParams {
        dt_s: 2e-5,
        winch_damping_scale: 0.0,
        cable_damping_scale: 0.0,
    };
    let mut sim = Simulator::new(&r, &x0, &[0.0, 0.0], &[tension, 0.0, 0.0], params).unwrap();
    sim.cut_cable(1).unwrap();
    sim.cut_cable(2).unwrap();
    // crossings of x = ax (downward through the vertical)
    let mut crossings = Vec::new();
    let mut prev = x0[0] - ax;
    let mut x = [0.0; 2];
    while crossings.len() < 5 && sim.time_s() < 10.0 {
        sim.step();
        sim.pose(&mut x).unwrap();
        let cur = x[0] - ax;
        if prev > 0.0 && cur <= 0.0 || prev < 0.0 && cur >= 0.0 {
            // linear interpolation of the crossing time
            let t = sim.time_s() - sim.dt_s() * cur / (cur - prev);
            crossings.push(t);
        }
        prev = cur;
    }
    assert_eq!(crossings.len(), 5);
    let period = (crossings[4] - crossings[0]) / 2.0;
    // stretched length at the static tension: L = Lu (1 + tau / EA) = len (the sim pre-stretches)
    let k = len * (1.0 + th0 * th0 / 16.0); // finite-amplitude correction (tiny)
    let expect = 2.0 * std::f64::consts::PI * (k / g).sqrt();
    assert!(
        (period - expect).abs() < 2e-3 * expect,
        "period {period} vs {expect}"
    );
}

/// With all damping off and constant torques, the energy change equals the
/// work of the motors: E(t) - E(0) = sum_i T_i (beta_i(t) - beta_i(0)).
#[test]
fn energy_balance_without_damping() {
    for name in [
        "prototype_2dof",
        "planar_rigid_4",
        "spatial_cube_4",
        "ipanema_8",
    ] {
        let r = robot(name);
        let n = r.dof();
        let x0 = r.home_pose().to_vec();
        let tau0 = static_tensions(&r, &x0);
        // start off-equilibrium with a twist and 10 % extra torque on cable 0
        let xi0: Vec<f64> = (0..n).map(|k| 0.05 * (k as f64 - 1.0)).collect();
        let params = SimParams {
            dt_s: 2e-5,
            winch_damping_scale: 0.0,
            cable_damping_scale: 0.0,
        };
        let mut sim = Simulator::new(&r, &x0, &xi0, &tau0, params).unwrap();
        let mut tq = sim.torques_nm().to_vec();
        tq[0] *= 1.1;
        sim.set_torques(&tq).unwrap();
        let e0 = sim.energy_j();
        let b0 = sim.winch_angles_rad().to_vec();
        let mut scale: f64 = 0.0;
        for _ in 0..100 {
            sim.run_steps(50);
            let work: f64 = (0..r.n_cables())
                .map(|i| tq[i] * (sim.winch_angles_rad()[i] - b0[i]))
                .sum();
            let de = sim.energy_j() - e0;
            scale = scale.max(work.abs()).max(de.abs());
            assert!(
                (de - work).abs() < 1e-6 * (1.0 + scale) + 1e-9,
                "{name}: dE {de} vs work {work}"
            );
        }
        assert!(scale > 1e-6, "{name}: the test must move something");
    }
}

/// Holding torques r_i tau_i at a statically feasible pose keep the platform at rest.
#[test]
fn static_equilibrium_is_held() {
    for name in [
        "prototype_2dof",
        "planar_square_4",
        "spatial_cube_4",
        "stadium_camera",
        "ipanema_8",
    ] {
        let r = robot(name);
        let x0 = r.home_pose().to_vec();
        let tau0 = static_tensions(&r, &x0);
        let mut sim =
            Simulator::new(&r, &x0, &vec![0.0; r.dof()], &tau0, SimParams::default()).unwrap();
        sim.run_steps(2000);
        let mut x = vec![0.0; r.dof()];
        sim.pose(&mut x).unwrap();
        for k in 0..r.dof() {
            assert!(
                (x[k] - x0[k]).abs() < 1e-6,
                "{name}: drifted {:?} -> {:?}",
                x0,
                x
            );
        }
        for (t, t0) in sim.tensions_n().iter().zip(&tau0) {
            assert!((t - t0).abs() < 1e-4 * (1.0 + t0), "{name}");
        }
    }
}

/// Bad inputs are typed errors.
#[test]
fn bad_inputs_are_errors() {
    let r = robot("prototype_2dof");
    assert!(Simulator::new(&r, &[0.6], &[0.0, 0.0], &[1.0; 3], SimParams::default()).is_err());
    assert!(
        Simulator::new(
            &r,
            &[0.6, 0.7],
            &[0.0, 0.0],
            &[-1.0, 1.0, 1.0],
            SimParams::default()
        )
        .is_err()
    );
    let mut sim = Simulator::new(
        &r,
        &[0.6, 0.7],
        &[0.0, 0.0],
        &[1.0; 3],
        SimParams::default(),
    )
    .unwrap();
    assert!(sim.cut_cable(3).is_err());
    assert!(sim.set_torques(&[f64::NAN, 0.0, 0.0]).is_err());
}

/// Ideal tension source: the platform accelerates as M^-1 (S tau + m g) and the
/// winches follow the geometry, beta = (L_0 - L) / r; switching back to the
/// torque path keeps the tensions.
#[test]
fn ideal_tension_source_follows_newton_and_geometry() {
    let r = robot("spatial_cube_4");
    let x0 = [0.8, -1.1, -1.0];
    let tau = [2.0, 3.0, 1.0, 4.0];
    let mut sim = Simulator::new(
        &r,
        &x0,
        &[0.0; 3],
        &tau,
        SimParams {
            dt_s: 1e-4,
            ..SimParams::default()
        },
    )
    .unwrap();
    sim.set_ideal_tensions(Some(&tau)).unwrap();
    let mut ik = Kinematics::new(&r);
    ik.update(&x0).unwrap();
    let mut w = [0.0; 3];
    ik.wrench_from_tensions(&tau, &mut w).unwrap();
    let a: Vec<f64> = (0..3)
        .map(|k| w[k] / r.mass_kg() + r.gravity_in_world_m_s2()[k])
        .collect();
    let t = 0.002;
    sim.run_steps(20);
    let mut x = [0.0; 3];
    sim.pose(&mut x).unwrap();
    for k in 0..3 {
        let expect = x0[k] + 0.5 * a[k] * t * t;
        // the tension directions turn slightly during the step: third-order error
        assert!(
            (x[k] - expect).abs() < 1e-7,
            "axis {k}: {} vs {expect}",
            x[k]
        );
    }
    assert_eq!(sim.tensions_n(), &tau);
    for i in 0..4 {
        let beta =
            (sim.initial_lengths_m()[i] - sim.cable_lengths_m()[i]) / r.cables()[i].drum_radius_m;
        assert!((sim.winch_angles_rad()[i] - beta).abs() < 1e-9, "winch {i}");
    }
    sim.cut_cable(2).unwrap();
    sim.step();
    assert_eq!(sim.tensions_n()[2], 0.0);
    sim.set_ideal_tensions(None).unwrap();
    for i in [0, 1, 3] {
        assert!(
            (sim.tensions_n()[i] - tau[i]).abs() < 1e-6 * tau[i],
            "cable {i}: {}",
            sim.tensions_n()[i]
        );
    }
}
