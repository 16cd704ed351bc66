//! Plant mismatch (`cdpr_drive_sim::mismatch`): the draws stay in their ranges, the identity
//! mismatch is bit-identical to the nominal drive, and the mismatched plant is the physics the
//! draw says (mass, torque bias), checked against equations independent of the simulator.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(clippy::float_cmp)] // exact zeros and identities are exact by construction

use cdpr_drive_sim::plant::Plant;
use cdpr_drive_sim::{DriveSim, Fault, FaultKind, Mismatch, MismatchRanges, Scenario};
use cdpr_model::Robot;
use cdpr_wire::EncoderSample;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn robot_text(name: &str) -> (Robot, String) {
    let p = root().join(format!("configs/robots/{name}.toml"));
    (
        Robot::from_toml_path(&p).unwrap(),
        std::fs::read_to_string(&p).unwrap(),
    )
}

const ROBOTS: [&str; 6] = [
    "prototype_2dof",
    "planar_square_4",
    "stadium_camera",
    "spatial_cube_4",
    "planar_rigid_4",
    "ipanema_2",
];

fn within(x: f64, r: [f64; 2]) -> bool {
    x >= r[0] && x <= r[1]
}

#[test]
fn draws_stay_in_their_ranges_and_the_plant_robot_carries_them() {
    let ranges = MismatchRanges::default();
    let mut seen_delay = [false; 2];
    for name in ROBOTS {
        let (robot, text) = robot_text(name);
        let rigid = robot.motion().is_rigid();
        let planar = robot.motion().is_planar();
        for seed in 0..40u64 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let m = Mismatch::draw(&robot, &ranges, &mut rng).unwrap();
            assert!(
                within(m.mass_scale, [0.9, 1.1]),
                "{name}: mass {}",
                m.mass_scale
            );
            assert!(within(m.encoder_noise_scale, [1.0, 2.0]));
            seen_delay[usize::from(m.sensor_delay)] = true;
            if rigid {
                assert!(within(m.inertia_scale, [0.8, 1.2]));
                assert!(m.com_offset_m.iter().all(|x| x.abs() <= 0.005));
            } else {
                assert_eq!(m.inertia_scale, 1.0);
                assert_eq!(m.com_offset_m, [0.0; 3]);
            }
            if planar {
                assert_eq!(m.com_offset_m[2], 0.0);
            }
            assert_eq!(m.cables.len(), robot.n_cables());
            let pr = m.plant_robot(&text, name).unwrap();
            assert_eq!(pr.motion(), robot.motion());
            assert_ne!(
                pr.config_hash(),
                robot.config_hash(),
                "{name}: the plant differs"
            );
            assert!((pr.mass_kg() / robot.mass_kg() - m.mass_scale).abs() < 1e-12);
            for ((c, nom), got) in m.cables.iter().zip(robot.cables()).zip(pr.cables()) {
                let tref = nom.drum_radius_m * nom.tension_max_n;
                assert!(within(c.winch_inertia_scale, [1.0, 6.0]));
                assert!(within(c.winch_viscous_scale, [0.5, 3.0]));
                assert!(within(c.coulomb_nm, [0.0, 0.01 * tref]));
                assert!(within(c.ea_scale, [0.5, 2.0]));
                assert!(within(c.damping_scale, [0.5, 2.0]));
                assert!(within(c.drum_radius_scale, [0.997, 1.003]));
                assert!(within(c.torque_noise_nm, [0.0, 0.005 * tref]));
                assert!(c.anchor_error_m.iter().all(|x| x.abs() <= 0.005));
                assert!(c.attachment_error_m.iter().all(|x| x.abs() <= 0.005));
                if !rigid {
                    assert_eq!(c.attachment_error_m, [0.0; 3]);
                }
                let rel = |a: f64, b: f64, s: f64| (a / b - s).abs() < 1e-12;
                assert!(rel(
                    got.winch_inertia_kg_m2,
                    nom.winch_inertia_kg_m2,
                    c.winch_inertia_scale
                ));
                assert!(rel(
                    got.axial_stiffness_n,
                    nom.axial_stiffness_n,
                    c.ea_scale
                ));
                assert!(rel(
                    got.drum_radius_m,
                    nom.drum_radius_m,
                    c.drum_radius_scale
                ));
                let da = got.anchor_in_world - nom.anchor_in_world;
                for k in 0..3 {
                    assert!(
                        (da[k] - c.anchor_error_m[k]).abs() < 1e-12,
                        "{name}: anchor"
                    );
                }
                if rigid {
                    let db = got.attachment_in_platform - nom.attachment_in_platform;
                    for k in 0..3 {
                        let want = c.attachment_error_m[k] - m.com_offset_m[k];
                        assert!((db[k] - want).abs() < 1e-12, "{name}: attachment");
                    }
                }
                // the guard's limits are not part of the mismatch
                assert_eq!(got.tension_max_n, nom.tension_max_n);
                assert_eq!(got.encoder_counts_per_rev, nom.encoder_counts_per_rev);
            }
        }
    }
    assert!(
        seen_delay[0] && seen_delay[1],
        "p = 0.5 draws both delay states"
    );
    // bad ranges are refused
    let bad = MismatchRanges {
        ea_scale: [2.0, 0.5],
        ..MismatchRanges::default()
    };
    let (robot, _) = robot_text("prototype_2dof");
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    assert!(Mismatch::draw(&robot, &bad, &mut rng).is_err());
}

/// Samples of two drives, bit for bit, over a scenario with a cut.
fn assert_bit_identical(mut a: DriveSim, mut b: DriveSim, steps: usize, what: &str) {
    let (mut sa, mut sb) = (EncoderSample::ZERO, EncoderSample::ZERO);
    for k in 0..steps {
        let ra = a.step(None, &mut sa);
        let rb = b.step(None, &mut sb);
        assert_eq!(ra, rb, "{what}: step {k}");
        let bits = |s: &EncoderSample| {
            let mut v = vec![s.header.seq, s.header.t_mono_ns, s.header.config_hash];
            for i in 0..s.n_cables as usize {
                v.extend([
                    s.angle_rad[i].to_bits(),
                    s.rate_rad_s[i].to_bits(),
                    s.tension_n[i].to_bits(),
                    s.torque_nm[i].to_bits(),
                ]);
            }
            v
        };
        assert_eq!(bits(&sa), bits(&sb), "{what}: sample {k}");
    }
    assert_eq!(a.plant().state(), b.plant().state(), "{what}: plant state");
}

#[test]
fn zero_mismatch_is_bit_identical_to_the_nominal_drive() {
    for (scen, steps) in [
        ("prototype_2dof_break", 2500),
        ("planar_rigid_4_rotate_cut", 1500),
    ] {
        let sc = Scenario::from_toml_path(root().join(format!("configs/scenarios/{scen}.toml")))
            .unwrap();
        let robot = Robot::from_toml_path(&sc.robot_path).unwrap();
        let text = std::fs::read_to_string(&sc.robot_path).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let zero = Mismatch::draw(&robot, &MismatchRanges::zero(), &mut rng).unwrap();
        assert!(zero.is_none());
        assert_eq!(zero, Mismatch::none(robot.n_cables()));
        let plant = zero.plant_robot(&text, "zero").unwrap();
        assert_eq!(plant, robot, "{scen}: the identity rewrites the same robot");
        let a = DriveSim::new(&robot, &sc, 5).unwrap();
        let b = DriveSim::with_mismatch(&robot, &plant, &sc, 5, &zero).unwrap();
        assert_bit_identical(a, b, steps, scen);
    }
}

/// The mismatched plant starts at rest under its own weight: the start tensions along the
/// cable directions (from the anchors of the plant file, the platform at home) balance
/// `m' g` with `m'` the drawn mass, while the samples keep the nominal config hash.
#[test]
fn mismatched_mass_is_the_plants_weight_and_the_hash_stays_nominal() {
    let sc = Scenario::from_toml_path(root().join("configs/scenarios/prototype_2dof_break.toml"))
        .unwrap();
    let robot = Robot::from_toml_path(&sc.robot_path).unwrap();
    let text = std::fs::read_to_string(&sc.robot_path).unwrap();
    let ranges = MismatchRanges {
        mass_scale: [1.1, 1.1],
        ..MismatchRanges::zero()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let m = Mismatch::draw(&robot, &ranges, &mut rng).unwrap();
    let pr = m.plant_robot(&text, "heavy").unwrap();
    let mut sim = DriveSim::with_mismatch(&robot, &pr, &sc, 1, &m).unwrap();
    let st = *sim.plant().state();
    let p = st.position_in_world_m;
    let mut f = [0.0; 2];
    for (i, c) in pr.cables().iter().enumerate() {
        let d = [c.anchor_in_world[0] - p[0], c.anchor_in_world[1] - p[1]];
        let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
        f[0] += st.tension_n[i] * d[0] / l;
        f[1] += st.tension_n[i] * d[1] / l;
    }
    let w = 1.1 * robot.mass_kg() * 9.81;
    assert!(
        f[0].abs() < 1e-6 * w && (f[1] - w).abs() < 1e-6 * w,
        "{f:?} vs {w}"
    );
    let mut s = EncoderSample::ZERO;
    sim.step(None, &mut s);
    assert_eq!(s.header.config_hash, robot.config_hash());
}

/// A torque bias `b` on a drum at rest changes its acceleration by `b / I` (winch model
/// 2.10: `I beta_dd = T + b - C beta_d - r f`), over one RK4 step before the cable reacts.
#[test]
fn torque_bias_accelerates_the_drum_by_b_over_i() {
    let sc = Scenario {
        faults: vec![],
        ..Scenario::from_toml_path(root().join("configs/scenarios/prototype_2dof_break.toml"))
            .unwrap()
    };
    let robot = Robot::from_toml_path(&sc.robot_path).unwrap();
    let p0 = sc.waypoints[0].position_in_world_m;
    let mut ik = cdpr_model::kinematics::Kinematics::new(&robot);
    let eq = cdpr_model::tension::static_equilibrium(&robot, &mut ik, &p0[..2]).unwrap();
    let mut a = Plant::new(&robot, p0, &eq.tension_n, sc.period_s).unwrap();
    let mut b = a.clone();
    let bias_nm = 0.05;
    b.set_torque_bias(1, bias_nm);
    let h = a.simulator().dt_s();
    let torque = a.state().motor_torque_nm;
    a.step(&torque, h);
    b.step(&torque, h);
    let i = robot.cables()[1].winch_inertia_kg_m2;
    let dv = b.state().beta_rate_rad_s[1] - a.state().beta_rate_rad_s[1];
    let want = bias_nm / i * h;
    assert!((dv - want).abs() < 0.02 * want, "{dv} vs {want}");
    // the other drums do not see it within one step (only through the platform, O(h^2))
    assert!((b.state().beta_rate_rad_s[0] - a.state().beta_rate_rad_s[0]).abs() < 0.02 * want);
}

/// A `torque_bias` fault in a scenario file parses and acts at its time.
#[test]
fn torque_bias_fault_parses_and_is_injected() {
    let text = r#"
name = "bias"
robot = "../robots/prototype_2dof.toml"
duration_s = 0.05
[trajectory]
waypoints = [{ t_s = 0.0, position_m = [0.65, 0.85] }]
[[faults]]
at_s = 0.01
kind = "torque_bias"
cable = 0
bias_nm = -0.02
"#;
    let sc = Scenario::from_toml_str(text, "bias", &root().join("configs/scenarios")).unwrap();
    assert_eq!(
        sc.faults,
        vec![Fault {
            at_s: 0.01,
            kind: FaultKind::TorqueBias {
                cable: 0,
                bias_nm: -0.02
            }
        }]
    );
    let missing = text.replace("bias_nm = -0.02", "");
    assert!(Scenario::from_toml_str(&missing, "bias", &root().join("configs/scenarios")).is_err());
}

/// Coulomb winch friction: the free drum of a cut cable under a constant motor torque `T`
/// follows `I w' = T - F_c - C w` (winch model 2.10 plus the friction, `w > 0` past the
/// regularisation band), i.e. `w(t) = (T - F_c) / C (1 - exp(-C t / I))`; without friction the
/// same with `F_c = 0`.
#[test]
fn coulomb_friction_slows_a_free_drum_as_the_winch_equation_says() {
    let sc = Scenario::from_toml_path(root().join("configs/scenarios/prototype_2dof_break.toml"))
        .unwrap();
    let robot = Robot::from_toml_path(&sc.robot_path).unwrap();
    let c = &robot.cables()[0];
    let (inertia, damping) = (c.winch_inertia_kg_m2, c.winch_damping_nm_s_per_rad);
    let p0 = sc.waypoints[0].position_in_world_m;
    let mut ik = cdpr_model::kinematics::Kinematics::new(&robot);
    let eq = cdpr_model::tension::static_equilibrium(&robot, &mut ik, &p0[..2]).unwrap();
    let (t_nm, fc_nm, t_s) = (0.02, 0.005, 0.5);
    for friction in [0.0, fc_nm] {
        let mut p = Plant::new(&robot, p0, &eq.tension_n, sc.period_s).unwrap();
        p.set_coulomb_friction(&[friction, 0.0, 0.0]);
        p.cut_cable(0);
        let mut torque = p.state().motor_torque_nm;
        torque[0] = t_nm;
        for _ in 0..(t_s / sc.period_s).round() as usize {
            p.step(&torque, sc.period_s);
        }
        let want = (t_nm - friction) / damping * (1.0 - (-damping * t_s / inertia).exp());
        let got = p.state().beta_rate_rad_s[0];
        assert!(
            (got - want).abs() < 0.01 * want,
            "F_c {friction}: {got} vs {want} rad/s"
        );
    }
}
