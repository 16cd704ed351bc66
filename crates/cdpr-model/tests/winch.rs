//! The winch equation (2.10 / 6.25) of `cdpr_model::winch` against oracles that do not use
//! it: the exact solution of the drum ODE under constant torque and tension, the work-energy
//! balance over one period of a sinusoidal drum motion (closed-form dissipation and cable
//! work, numerically integrated motor power), the simulator's free drum after a cut and its
//! elastic holding torque, and the kinematic sign convention `beta_d = -L_d / r` against the
//! simulator's geometry.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(clippy::needless_range_loop, clippy::cast_lossless, clippy::float_cmp)]

mod common;
use cdpr_model::sim::{SimParams, Simulator, static_drum_force_n};
use cdpr_model::winch::{Winch, motor_torques_into, tensions_into, winches};
use common::robot;
use proptest::prelude::*;

/// Exact drum motion under constant motor torque `t` and cable tension `tau`:
/// `I w' = T - C w - r tau` gives `w(t) = w_ss + (w0 - w_ss) e^{-C t / I}`,
/// `w_ss = (T - r tau) / C`; returns (angle change from 0, rate, acceleration).
fn exact_drum(w: &Winch, w0: f64, torque: f64, tau: f64, t: f64) -> (f64, f64, f64) {
    let (i, c, r) = (w.inertia_kg_m2, w.damping_nm_s_per_rad, w.drum_radius_m);
    let w_ss = (torque - r * tau) / c;
    let k = c / i;
    let e = (-k * t).exp();
    let rate = w_ss + (w0 - w_ss) * e;
    let acc = -k * (w0 - w_ss) * e;
    let angle = w_ss * t + (w0 - w_ss) * (1.0 - e) / k;
    (angle, rate, acc)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Along the exact drum motion, every direction of the winch equation recovers the
    /// constant torque / tension that produced it, and the window mean from the integrated
    /// equation is that tension.
    #[test]
    fn directions_agree_with_the_exact_drum_motion(
        r in 0.01f64..0.3,
        i in 1e-4f64..3.0,
        c in 1e-3f64..2.0,
        tau in 0.0f64..5000.0,
        extra in -2.0f64..2.0,
        w0 in -20.0f64..20.0,
        t in 0.0f64..0.5,
        dt in 1e-3f64..0.2,
    ) {
        let w = Winch::new(r, i, c);
        let torque = r * tau * (1.0 + 0.1 * extra);
        let (_, rate, acc) = exact_drum(&w, w0, torque, tau, t);
        let scale = torque.abs() + i * acc.abs() + c * rate.abs() + r * tau;
        prop_assert!((w.motor_torque_nm(tau, rate, acc) - torque).abs() <= 1e-12 * scale);
        prop_assert!((w.tension_n(torque, rate, acc) - tau).abs() * r <= 1e-12 * scale);
        prop_assert!((w.drum_acceleration_rad_s2(torque, tau, rate) - acc).abs() * i <= 1e-12 * scale);
        // window [t, t + dt]: impulse T dt, rate and angle changes of the exact motion
        let (a0, r0, _) = exact_drum(&w, w0, torque, tau, t);
        let (a1, r1, _) = exact_drum(&w, w0, torque, tau, t + dt);
        let mean = w.mean_tension_n(torque * dt, r1 - r0, a1 - a0, dt);
        let tol = 1e-9 * (tau + (torque.abs() + i * w0.abs() / dt + c * w0.abs()) / r);
        prop_assert!((mean - tau).abs() <= tol, "mean {} vs {}", mean, tau);
    }
}

/// Work-energy balance over one period `P = 2 pi / omega` of `beta = A sin(omega t)` with the
/// tension `tau = tau0 + tau1 cos(omega t)`: the kinetic energy returns to its start and the
/// constant tension does no net work, so `int T beta_d dt = C A^2 omega pi + r tau1 A pi`
/// (viscous dissipation plus the work against the cable). The left side is integrated with
/// Simpson's rule from the motor torques of the winch equation.
#[test]
fn motor_work_over_a_period_is_dissipation_plus_cable_work() {
    for w in winches(&robot("prototype_2dof"))
        .into_iter()
        .take(3)
        .chain([Winch::new(0.15, 2.0, 0.5), Winch::new(0.02, 1e-4, 1e-4)])
    {
        let (amp, omega, tau0, tau1) = (3.0, 7.0, 40.0, 15.0);
        let period = 2.0 * std::f64::consts::PI / omega;
        let k = 20_000; // even
        let h = period / k as f64;
        let power = |t: f64| {
            let bd = amp * omega * (omega * t).cos();
            let bdd = -amp * omega * omega * (omega * t).sin();
            let tau = tau0 + tau1 * (omega * t).cos();
            w.motor_torque_nm(tau, bd, bdd) * bd
        };
        let mut work = power(0.0) + power(period);
        for j in 1..k {
            work += if j % 2 == 1 { 4.0 } else { 2.0 } * power(j as f64 * h);
        }
        work *= h / 3.0;
        let pi = std::f64::consts::PI;
        let expect =
            w.damping_nm_s_per_rad * amp * amp * omega * pi + w.drum_radius_m * tau1 * amp * pi;
        assert!(
            (work - expect).abs() < 1e-9 * (1.0 + expect.abs()),
            "{w:?}: work {work} vs {expect}"
        );
    }
}

/// The simulator's cut cable leaves its drum free (`tau = 0`): under a constant motor torque
/// the drum rate follows the exact exponential of the winch equation, and the tension
/// estimate from the simulated rate and its finite-differenced acceleration is zero.
#[test]
fn free_drum_in_the_simulator_follows_the_winch_equation() {
    let r = robot("prototype_2dof");
    let m = r.n_cables();
    let x0 = r.home_pose().to_vec();
    let mut sim = Simulator::new(
        &r,
        &x0,
        &vec![0.0; r.dof()],
        &vec![10.0; m],
        SimParams::default(),
    )
    .unwrap();
    sim.cut_cable(0).unwrap();
    let w = Winch::from_cable(&r.cables()[0]);
    let mut torque = sim.torques_nm().to_vec();
    torque[0] = 0.02; // N m: winds in
    sim.set_torques(&torque).unwrap();
    let w0 = sim.winch_rates_rad_s()[0];
    let dt = sim.dt_s();
    let mut prev = w0;
    for step in 1..=2000 {
        sim.step();
        let t = step as f64 * dt;
        let (_, rate, _) = exact_drum(&w, w0, 0.02, 0.0, t);
        let got = sim.winch_rates_rad_s()[0];
        assert!(
            (got - rate).abs() < 1e-9 * (1.0 + rate.abs()),
            "t {t}: {got} vs {rate}"
        );
        // positive torque on a free drum winds in: the angle grows
        assert!(sim.winch_angles_rad()[0] > 0.0);
        let mid = 0.5 * (got + prev);
        let est = w.tension_n(0.02, mid, (got - prev) / dt);
        assert!(est.abs() < 1e-6 / w.drum_radius_m, "t {t}: estimate {est}");
        prev = got;
    }
}

/// At the simulator's start the drums are held still: its initial torques are the holding
/// torques of the elastic cable's drum-side force at the requested tensions, so the tension
/// estimate at rest returns that force; `static_drum_force_n` matches the simulator's exact
/// `tau + EA e^2 / (2 L_u^2)` with the stretch from `tau = EA e / L_u`.
#[test]
fn holding_torque_of_the_simulator_start() {
    for name in ["prototype_2dof", "planar_square_4", "stadium_camera"] {
        let r = robot(name);
        let m = r.n_cables();
        let tau: Vec<f64> = (0..m).map(|i| 20.0 + 7.0 * i as f64).collect();
        let sim = Simulator::new(
            &r,
            r.home_pose(),
            &vec![0.0; r.dof()],
            &tau,
            SimParams::default(),
        )
        .unwrap();
        let ws = winches(&r);
        let mut est = vec![0.0; m];
        tensions_into(
            &ws[..m],
            sim.torques_nm(),
            &vec![0.0; m],
            &vec![0.0; m],
            &mut est,
        )
        .unwrap();
        for i in 0..m {
            let ea = r.cables()[i].axial_stiffness_n;
            let strain = tau[i] / ea; // e / L_u
            let f = tau[i] + ea * strain * strain / 2.0;
            assert!(
                (est[i] - f).abs() < 1e-9 * f,
                "{name} cable {i}: {} vs {f}",
                est[i]
            );
            assert!((static_drum_force_n(tau[i], ea) - f).abs() < 1e-12 * f);
            assert!((sim.tensions_n()[i] - tau[i]).abs() < 1e-6 * tau[i]);
        }
        let mut back = vec![0.0; m];
        motor_torques_into(&ws[..m], &est, &vec![0.0; m], &vec![0.0; m], &mut back).unwrap();
        for i in 0..m {
            assert!((back[i] - sim.torques_nm()[i]).abs() < 1e-12 * sim.torques_nm()[i]);
        }
    }
}

/// Sign convention `beta = (L0 - L) / r`: in the simulator's ideal-tension mode the drums
/// follow the geometry, and `drum_rate_rad_s` of the finite-differenced geometric length rate
/// is the simulated drum rate (reeling in: L falls, beta rises).
#[test]
fn drum_rate_sign_matches_the_simulator_geometry() {
    let r = robot("planar_square_4");
    let m = r.n_cables();
    let mut sim = Simulator::new(
        &r,
        &[0.05, -0.02],
        &[0.3, 0.2],
        &vec![30.0; m],
        SimParams::default(),
    )
    .unwrap();
    sim.set_ideal_tensions(Some(&vec![30.0; m])).unwrap();
    let ws = winches(&r);
    let dt = sim.dt_s();
    let l0 = sim.cable_lengths_m().to_vec();
    sim.step();
    let rate_before = sim.winch_rates_rad_s().to_vec();
    let l1 = sim.cable_lengths_m().to_vec();
    sim.step();
    let l2 = sim.cable_lengths_m().to_vec();
    for i in 0..m {
        let ldot = (l2[i] - l0[i]) / (2.0 * dt);
        let expect = ws[i].drum_rate_rad_s(ldot);
        assert!(
            (rate_before[i] - expect).abs() < 1e-6 * (1.0 + expect.abs()),
            "cable {i}: {} vs {expect}",
            rate_before[i]
        );
        assert!(l1[i] != l0[i]);
        assert_eq!((l1[i] < l0[i]), (rate_before[i] > 0.0), "cable {i}");
    }
}
