//! The drive's plant (`cdpr-model`'s simulator behind `cdpr_drive_sim::Plant`) against
//! independent analytic checks: free fall and free winches after every cable is cut, the
//! pulley equation (2.10) and the force balance at rest under the nominal controller, and the
//! energy balance with winch damping (and a slipping transmission).

#![allow(clippy::unwrap_used, clippy::float_cmp)]

use cdpr_drive_sim::{DriveSim, Fault, FaultKind, Plant, Scenario};
use cdpr_model::MAX_CABLES;
use cdpr_model::sim::SimParams;
use cdpr_wire::EncoderSample;
use nalgebra::Vector3;

fn load(name: &str) -> (cdpr_model::Robot, Scenario) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenarios");
    let sc = Scenario::from_toml_path(root.join(format!("{name}.toml"))).unwrap();
    let robot = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
    (robot, sc)
}

/// All cables cut in flight: the platform falls freely (`p = p_c + v_c t + g t^2 / 2`,
/// exact for RK4) and every winch obeys `I w' = T - C w` with the cycle's constant motor
/// torque T: `w1 = T/C + (w0 - T/C) exp(-C dt / I)`.
#[test]
fn free_fall_and_free_winches_after_all_cables_cut() {
    for (name, cut_s) in [
        ("stadium_camera_ellipse", 5.0),
        ("prototype_2dof_break", 0.9),
    ] {
        let (robot, mut sc) = load(name);
        sc.faults = (0..robot.n_cables())
            .map(|cable| Fault {
                at_s: cut_s,
                kind: FaultKind::CutCable { cable },
            })
            .collect();
        let mut sim = DriveSim::new(&robot, &sc, 1).unwrap();
        let mut s = EncoderSample::ZERO;
        while sim.t_s() < cut_s - 1e-9 {
            sim.step(None, &mut s);
        }
        let st0 = *sim.plant().state();
        let p0 = Vector3::from(st0.position_in_world_m);
        let v0 = Vector3::from(st0.velocity_in_world_m_s);
        assert!(v0.norm() > 0.05, "{name}: cut in flight, v = {}", v0.norm());
        let g = robot.gravity_in_world_m_s2();
        let dt = sc.period_s;
        let mut worst_p: f64 = 0.0;
        let mut worst_w: f64 = 0.0;
        for k in 1..=300 {
            let w_before = sim.plant().state().beta_rate_rad_s;
            sim.step(None, &mut s);
            let st = sim.plant().state();
            let t = f64::from(k) * dt;
            let p = p0 + v0 * t + g * (0.5 * t * t);
            worst_p = worst_p.max((Vector3::from(st.position_in_world_m) - p).norm());
            for (i, c) in robot.cables().iter().enumerate() {
                assert!(st.cut[i] && st.tension_n[i] == 0.0);
                let (inertia, damp) = (c.winch_inertia_kg_m2, c.winch_damping_nm_s_per_rad);
                let w_inf = st.motor_torque_nm[i] / damp;
                let w1 = w_inf + (w_before[i] - w_inf) * (-damp * dt / inertia).exp();
                worst_w = worst_w.max((st.beta_rate_rad_s[i] - w1).abs() / (1.0 + w1.abs()));
            }
        }
        assert!(worst_p < 1e-9, "{name}: free fall off by {worst_p} m");
        assert!(
            worst_w < 1e-8,
            "{name}: winch rate off by {worst_w} (relative)"
        );
        assert_eq!(sim.truth().cuts.len(), robot.n_cables());
    }
}

/// At rest under the nominal controller the platform holds its start point, the cable forces
/// balance the weight (`sum tau_i u_i + m g = 0`, with `u_i` from the geometry) and every
/// winch obeys the pulley equation at rest (2.10 with beta_d = beta_dd = 0): `T_i = r_i f_i`,
/// `f_i = tau_i (1 + tau_i / (2 EA_i))` the drum-side force of the elastic cable.
#[test]
fn static_equilibrium_under_the_nominal_controller() {
    for name in [
        "prototype_2dof_break",
        "stadium_camera_ellipse",
        "planar_square_linear",
    ] {
        let (robot, sc) = load(name);
        let mut sim = DriveSim::new(&robot, &sc, 1).unwrap();
        let mut s = EncoderSample::ZERO;
        let p0 = Vector3::from(sc.waypoints[0].position_in_world_m);
        let hold_s = 0.9 * sc.waypoints[0].t_s;
        while sim.t_s() < hold_s {
            sim.step(None, &mut s);
        }
        let st = sim.plant().state();
        let p = Vector3::from(st.position_in_world_m);
        assert!((p - p0).norm() < 1e-6, "{name}: moved {}", (p - p0).norm());
        assert!(Vector3::from(st.velocity_in_world_m_s).norm() < 1e-5);
        let mut f = robot.gravity_in_world_m_s2() * robot.mass_kg();
        let mut scale = robot.mass_kg() * 9.81;
        for (i, c) in robot.cables().iter().enumerate() {
            let d = c.anchor_in_world - c.attachment_in_platform - p;
            f += d / d.norm() * st.tension_n[i];
            scale = scale.max(st.tension_n[i]);
            let tau = st.tension_n[i];
            assert!(tau >= c.tension_min_n * 0.99 && tau <= c.tension_max_n * 1.01);
            let drum = c.drum_radius_m * tau * (1.0 + 0.5 * tau / c.axial_stiffness_n);
            let torque = st.motor_torque_nm[i];
            assert!(
                (torque - drum).abs() < 1e-4 * drum.abs().max(1e-3),
                "{name} cable {i}: T = {torque}, r f = {drum}"
            );
        }
        assert!(f.norm() < 1e-5 * scale, "{name}: residual force {f}");
    }
}

/// Energy balance of the plant (prototype, vertical plane, gravity on) with the cables'
/// axial damping off and the winches' viscous damping on, under time-varying motor torques,
/// one cable slipping (half the torque reaches its drum):
/// `E(t) - E(0) = sum_i int k_i T_i beta_d_i dt - sum_i int C_i beta_d_i^2 dt`.
/// With T constant over a step the work is exactly `k T (beta_1 - beta_0)`; the dissipation
/// integral is exact for a rate linear over the step.
#[test]
fn energy_balance_with_winch_damping_and_slip() {
    let (robot, sc) = load("prototype_2dof_break");
    let p0 = sc.waypoints[0].position_in_world_m;
    let ctrl = cdpr_drive_sim::NominalController::new(&robot, 1.0, 1.0);
    let tau0 = ctrl.static_tensions(&p0);
    let dt = 2e-5;
    let params = SimParams {
        dt_s: dt,
        winch_damping_scale: 1.0,
        cable_damping_scale: 0.0,
    };
    let mut plant = Plant::with_params(&robot, p0, &tau0, params).unwrap();
    plant.set_slip(0, 0.5);
    let n = robot.n_cables();
    let hold = plant.state().motor_torque_nm;
    let e0 = plant.simulator().energy_j();
    let (mut work, mut work_unslipped, mut dissipated) = (0.0, 0.0, 0.0);
    for k in 0..25_000 {
        let t = f64::from(k) * dt;
        let mut torque = [0.0; MAX_CABLES];
        for i in 0..n {
            torque[i] =
                hold[i] * (1.0 + 0.3 * (2.0 * std::f64::consts::PI * 2.0 * t + i as f64).sin());
        }
        let before = *plant.state();
        plant.step(&torque, dt);
        let after = plant.state();
        for (i, c) in robot.cables().iter().enumerate() {
            let (w0, w1) = (before.beta_rate_rad_s[i], after.beta_rate_rad_s[i]);
            let dbeta = after.beta_rad[i] - before.beta_rad[i];
            work += after.slip_factor[i] * torque[i] * dbeta;
            work_unslipped += torque[i] * dbeta;
            dissipated += c.winch_damping_nm_s_per_rad * dt * (w0 * w0 + w0 * w1 + w1 * w1) / 3.0;
        }
    }
    let de = plant.simulator().energy_j() - e0;
    let scale = work.abs() + dissipated;
    let err = (de - (work - dissipated)).abs();
    assert!(err < 1e-3 * scale, "dE {de} vs W - D {}", work - dissipated);
    // the damping is not negligible: ignoring it would fail the balance
    assert!(dissipated > 20.0 * err, "D {dissipated}, err {err}");
    // the slip acts on the drum: the full motor torque's work would not balance
    let err_unslipped = (de - (work_unslipped - dissipated)).abs();
    assert!(err_unslipped > 20.0 * err, "{err_unslipped} vs {err}");
    let moved = Vector3::from(plant.state().position_in_world_m) - Vector3::from(p0);
    assert!(moved.norm() > 1e-3, "the platform moved {}", moved.norm());
}
