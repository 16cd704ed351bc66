//! Counterweight (constant-tension) cables: the schema (typed errors with field paths), the
//! tension distribution (a known constant, the winches take the rest) and the simulator (the
//! hanging mass's inertia along the cable), each against an oracle written here: Atwood's
//! machine in closed form, energy conservation, and the static balance worked by hand.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::float_cmp
)]

use cdpr_model::kinematics::Kinematics;
use cdpr_model::sim::{SimParams, Simulator, counterweight_static_tension_n};
use cdpr_model::tension::{DistributionStatus, distribute_tensions, static_equilibrium};
use cdpr_model::{CableKind, ConfigError, Robot};

const G: f64 = 9.81;
const M3_KG: f64 = 0.513;

fn text(name: &str) -> String {
    std::fs::read_to_string(format!(
        "{}/../../configs/robots/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

fn robot() -> Robot {
    Robot::from_toml_str(&text("prototype_2dof_counterweight"), "test").unwrap()
}

fn err_of(t: &str) -> ConfigError {
    match Robot::from_toml_str(t, "test") {
        Ok(_) => panic!("invalid config accepted"),
        Err(e) => e,
    }
}

#[test]
fn the_prototype_as_built_loads_with_a_counterweight_third_cable() {
    let r = robot();
    assert_eq!(r.n_cables(), 3);
    assert_eq!(r.n_winches(), 2);
    assert_eq!(r.counterweight_mask(), 0b100);
    let c = &r.cables()[2];
    assert_eq!(c.kind, CableKind::Counterweight { mass_kg: M3_KG });
    assert!(c.is_counterweight());
    assert!((c.tension_min_n - M3_KG * G).abs() < 1e-12);
    assert_eq!(c.tension_min_n, c.tension_max_n);
    assert_eq!(c.encoder_counts_per_rev, 0);
    assert!((c.counterweight_tension_n(G).unwrap() - 5.03253).abs() < 1e-5);
    assert!(r.cables()[0].counterweight_tension_n(G).is_none());
    // the same geometry as the 3-winch model, but not the same robot
    let w = Robot::from_toml_str(&text("prototype_2dof"), "w").unwrap();
    assert_eq!(w.counterweight_mask(), 0);
    assert_ne!(w.config_hash(), r.config_hash());
    // the mass enters the hash
    let heavier = text("prototype_2dof_counterweight").replace(
        "counterweight_mass_kg = 0.513",
        "counterweight_mass_kg = 0.514",
    );
    let h = Robot::from_toml_str(&heavier, "h").unwrap();
    assert_ne!(h.config_hash(), r.config_hash());
}

#[test]
fn bad_counterweight_entries_are_typed_errors_with_their_field_path() {
    let base = text("prototype_2dof_counterweight");
    let cases: Vec<(String, &str)> = vec![
        (
            base.replace(
                "counterweight_mass_kg = 0.513",
                "counterweight_mass_kg = 0.513\ndrum_radius_m = 0.03",
            ),
            "cables[2].drum_radius_m",
        ),
        (
            base.replace(
                "counterweight_mass_kg = 0.513",
                "counterweight_mass_kg = 0.513\ntension_max_n = 20.0",
            ),
            "cables[2].tension_max_n",
        ),
        (
            base.replace(
                "counterweight_mass_kg = 0.513",
                "counterweight_mass_kg = 0.513\nencoder_counts_per_rev = 10",
            ),
            "cables[2].encoder_counts_per_rev",
        ),
        (
            base.replace("counterweight_mass_kg = 0.513", ""),
            "cables[2].counterweight_mass_kg",
        ),
        (
            base.replace(
                "counterweight_mass_kg = 0.513",
                "counterweight_mass_kg = -0.5",
            ),
            "cables[2].counterweight_mass_kg",
        ),
        (
            base.replace(
                "counterweight_mass_kg = 0.513",
                "counterweight_mass_kg = nan",
            ),
            "cables[2].counterweight_mass_kg",
        ),
        (
            base.replace(
                "counterweight_mass_kg = 0.513",
                "counterweight_mass_kg = 1e308",
            ),
            "cables[2].counterweight_mass_kg",
        ),
        (
            base.replace("kind = \"counterweight\"", "kind = \"Counterweight\""),
            "cables[2].kind",
        ),
        (
            base.replace("kind = \"counterweight\"", "kind = 3"),
            "cables[2].kind",
        ),
        (
            base.replace(
                "gravity_in_world_m_s2 = [0.0, -9.81]",
                "gravity_in_world_m_s2 = [0.0, 0.0]",
            ),
            "cables[2].kind",
        ),
        // a winch without a winch key, and a winch with a counterweight mass
        (
            base.replacen("drum_radius_m = 0.03825", "", 1),
            "cables[0].drum_radius_m",
        ),
        (
            base.replacen(
                "name = \"A2\"",
                "name = \"A2\"\ncounterweight_mass_kg = 1.0",
                1,
            ),
            "cables[1].counterweight_mass_kg",
        ),
    ];
    for (t, path) in cases {
        let e = err_of(&t);
        assert_eq!(e.field_path(), Some(path), "{e}");
        assert!(e.to_string().contains(path), "{e}");
    }
    // the winch robots keep every key required (a missing key still names its path)
    let w = text("prototype_2dof").replacen("tension_min_n = 1.0", "", 1);
    assert_eq!(err_of(&w).field_path(), Some("cables[0].tension_min_n"));
}

/// Unit vector platform -> anchor, by hand.
fn unit(a: [f64; 2], p: [f64; 2]) -> [f64; 2] {
    let d = [a[0] - p[0], a[1] - p[1]];
    let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
    [d[0] / l, d[1] / l]
}

#[test]
fn the_distribution_keeps_the_counterweight_at_m3_g_and_the_winches_balance_the_rest() {
    let r = robot();
    let mut ik = Kinematics::new(&r);
    let mut feasible = 0;
    for p in [
        [0.65, 0.85],
        [0.40, 0.70],
        [0.55, 0.60],
        [0.60, 1.00],
        [0.20, 0.30],
        [0.90, 0.20],
    ] {
        let eq = static_equilibrium(&r, &mut ik, &p).unwrap();
        let t3 = M3_KG * G;
        assert_eq!(eq.tension_n[2], t3);
        // by hand: u1 t1 + u2 t2 = m g e_y - t3 u3 (2x2 Cramer)
        let (u1, u2, u3) = (
            unit([0.43, 1.13], p),
            unit([0.865, 1.13], p),
            unit([0.035, 0.87], p),
        );
        let b = [-t3 * u3[0], 1.036 * G - t3 * u3[1]];
        let det = u1[0] * u2[1] - u2[0] * u1[1];
        let t1 = (b[0] * u2[1] - u2[0] * b[1]) / det;
        let t2 = (u1[0] * b[1] - b[0] * u1[1]) / det;
        let inside = [t1, t2].iter().all(|t| (1.0..=20.0).contains(t));
        if !inside {
            // the winches would leave [1, 20] N: no equilibrium, and never the counterweight
            // named as the blocking cable
            assert_eq!(
                eq.status,
                DistributionStatus::Infeasible,
                "{p:?}: {t1} {t2}"
            );
            assert!(eq.blocking.is_some_and(|(i, _)| i < 2), "{p:?}: {eq:?}");
            continue;
        }
        feasible += 1;
        assert_eq!(eq.status, DistributionStatus::Feasible, "{p:?}");
        assert!((eq.tension_n[0] - t1).abs() < 1e-9, "{p:?}: {eq:?} vs {t1}");
        assert!((eq.tension_n[1] - t2).abs() < 1e-9, "{p:?}: {eq:?} vs {t2}");
        // a general wrench too
        let w = [1.5, 12.0];
        let mut tau = [0.0; 3];
        ik.update(&p).unwrap();
        let st = distribute_tensions(&r, &ik, &w, &mut tau).unwrap();
        assert_eq!(st, DistributionStatus::Feasible);
        assert_eq!(tau[2], t3);
        let f = [
            u1[0] * tau[0] + u2[0] * tau[1] + u3[0] * tau[2],
            u1[1] * tau[0] + u2[1] * tau[1] + u3[1] * tau[2],
        ];
        assert!((f[0] - w[0]).abs() < 1e-9 && (f[1] - w[1]).abs() < 1e-9);
    }
    assert!(feasible >= 3, "{feasible}");
}

fn sim_at(r: &Robot, p: [f64; 2], dt_s: f64, damped: bool) -> Simulator {
    let params = SimParams {
        dt_s,
        winch_damping_scale: if damped { 1.0 } else { 0.0 },
        cable_damping_scale: if damped { 1.0 } else { 0.0 },
    };
    Simulator::new(r, &p, &[0.0, 0.0], &[2.0, 2.0, 0.0], params).unwrap()
}

/// Atwood's machine: the platform (m) hangs straight below the counterweight's pulley on that
/// cable alone (the winch cables cut), the counterweight (m3) on the other side. Closed form:
/// `a = (m - m3) g / (m + m3)` downwards, tension `2 m m3 g / (m + m3)`.
#[test]
fn platform_and_counterweight_alone_are_atwoods_machine() {
    let r = robot();
    let (m, m3) = (1.036, M3_KG);
    let y0 = 0.50;
    let mut sim = sim_at(&r, [0.035, y0], 2e-5, true);
    // at rest under the weight alone, before the cuts, the counterweight cable's tension is
    // the static tension of the hanging weight
    let t_static = counterweight_static_tension_n(m3 * G, 78500.0);
    assert!((sim.tensions_n()[2] - t_static).abs() < 1e-9);
    assert!((t_static - m3 * G).abs() < 1e-3);
    sim.cut_cable(0).unwrap();
    sim.cut_cable(1).unwrap();
    let a = (m - m3) * G / (m + m3);
    let t_atwood = 2.0 * m * m3 * G / (m + m3);
    let steps = (0.3 / 2e-5) as usize;
    let mut t_mean = 0.0;
    let mut n_mean = 0;
    for k in 0..steps {
        sim.step();
        if k * 3 >= steps * 2 {
            t_mean += sim.tensions_n()[2];
            n_mean += 1;
        }
    }
    let t = sim.time_s();
    let mut x = [0.0; 2];
    sim.pose(&mut x).unwrap();
    let y_exact = y0 - 0.5 * a * t * t;
    assert!((x[1] - y_exact).abs() < 1e-3, "y {} vs {y_exact}", x[1]);
    assert!(
        (x[0] - 0.035).abs() < 1e-9,
        "stays on the vertical: {}",
        x[0]
    );
    let t_mean = t_mean / f64::from(n_mean);
    assert!(
        (t_mean - t_atwood).abs() < 0.02 * t_atwood,
        "tension {t_mean} vs {t_atwood}"
    );
    // a constant tension (no counterweight inertia) would give a = g - m3 g / m
    let a_wrong = G - m3 * G / m;
    assert!((x[1] - (y0 - 0.5 * a_wrong * t * t)).abs() > 0.05);
}

/// Undamped, the platform swinging on the winches and the counterweight conserves the total
/// energy including the hanging mass's kinetic and potential energy.
#[test]
fn energy_is_conserved_with_the_counterweight_swinging() {
    let r = robot();
    let mut sim = sim_at(&r, [0.30, 0.55], 2e-5, false);
    // no motor work: winch 0 free (zero torque), cable 1 cut; the platform swings on A1's
    // free drum and the counterweight
    sim.cut_cable(1).unwrap();
    sim.set_torques(&[0.0, 0.0, 123.0]).unwrap();
    // the counterweight's entry is ignored: its torque stays its weight
    assert!((sim.torques_nm()[2] - M3_KG * G).abs() < 1e-12);
    let e0 = sim.energy_j();
    let mut v_max: f64 = 0.0;
    for _ in 0..(0.5 / 2e-5) as usize {
        sim.step();
        let mut v = [0.0; 2];
        sim.twist(&mut v).unwrap();
        v_max = v_max.max(v[0].hypot(v[1]));
    }
    let e1 = sim.energy_j();
    assert!(v_max > 0.2, "the platform moved: {v_max}");
    assert!(
        (e1 - e0).abs() < 1e-5 * (1.0 + e0.abs()),
        "energy {e0} -> {e1}"
    );
    // released: the cable carries nothing
    sim.cut_cable(2).unwrap();
    sim.step();
    assert_eq!(sim.tensions_n()[2], 0.0);
}
