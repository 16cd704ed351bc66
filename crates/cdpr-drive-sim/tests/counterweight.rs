//! The drive with a counterweight cable (the thesis prototype as built): its controller counts
//! the counterweight's constant force (the flight is tracked as well as with winches alone),
//! the counterweight's sample slot says "nothing measured", the release detaches it (true
//! tension 0) and is announced, and scenarios that would drive or cut a counterweight are
//! refused. Oracles: the scenario's own reference (quintic, evaluated here), `m3 g`.
#![allow(clippy::unwrap_used, clippy::panic, clippy::float_cmp)]

use cdpr_drive_sim::{DriveSim, FaultKind, Scenario};
use cdpr_wire::EncoderSample;

const M3_G_N: f64 = 0.513 * 9.81;

fn load(name: &str) -> (cdpr_model::Robot, Scenario) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenarios");
    let sc = Scenario::from_toml_path(root.join(format!("{name}.toml"))).unwrap();
    let robot = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
    (robot, sc)
}

/// Quintic rest-to-rest position between the scenario's two waypoints (independent of the
/// drive's trajectory module).
fn reference(sc: &Scenario, t: f64) -> [f64; 2] {
    let (a, b) = (&sc.waypoints[0], &sc.waypoints[1]);
    let s = ((t - a.t_s) / (b.t_s - a.t_s)).clamp(0.0, 1.0);
    let h = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
    [
        a.position_in_world_m[0] + h * (b.position_in_world_m[0] - a.position_in_world_m[0]),
        a.position_in_world_m[1] + h * (b.position_in_world_m[1] - a.position_in_world_m[1]),
    ]
}

#[test]
fn the_drive_flies_with_the_counterweight_and_releases_it() {
    for name in [
        "thesis_test_a",
        "thesis_test_b",
        "thesis_test_c",
        "thesis_test_d",
    ] {
        let (robot, sc) = load(name);
        let (cable, release_s) = sc.first_cut().unwrap();
        assert_eq!(cable, 2);
        assert!(robot.cables()[2].is_counterweight());
        let mut sim = DriveSim::new(&robot, &sc, 5).unwrap();
        let mut s = EncoderSample::ZERO;
        let mut worst_track: f64 = 0.0;
        let mut worst_cw: f64 = 0.0;
        while sim.t_s() < release_s - 1e-9 {
            sim.step(None, &mut s);
            let t = sim.t_s();
            let p = sim.plant().state().position_in_world_m;
            let r = reference(&sc, t);
            worst_track = worst_track.max((p[0] - r[0]).hypot(p[1] - r[1]));
            // no encoder, no motor, no tension reading in the counterweight's slot
            assert_eq!(s.angle_rad[2], 0.0);
            assert_eq!(s.rate_rad_s[2], 0.0);
            assert_eq!(s.torque_nm[2], 0.0);
            assert!(s.tension_n[2].is_nan());
            assert!(
                s.angle_rad[0] != 0.0 || t < 0.6,
                "{name}: winch 0 reads its angle"
            );
            // the true counterweight tension m3 (g + L_dd) (bound below)
            worst_cw = worst_cw.max((sim.plant().state().tension_n[2] - M3_G_N).abs());
        }
        let v = sim.plant().state().velocity_in_world_m_s;
        let speed = v[0].hypot(v[1]);
        assert!(
            (speed - 0.5).abs() < 0.05,
            "{name}: |v| {speed} at the release"
        );
        // the controller counts the counterweight: the flight is tracked within 5 mm (an
        // unmodelled 5 N on a 1 kg platform under the 2 Hz loop would be off by ~3 cm)
        assert!(worst_track < 5e-3, "{name}: tracking {worst_track}");
        // tau3 = m3 (g + L_dd): |L_dd| <= the quintic's peak acceleration 5.7735 D / T^2 plus
        // the centripetal |v|^2 / L3 (L3 >= 0.5 m here, |v| <= 0.5 m/s), plus 0.5 m/s^2 for the
        // tracking loop's corrections
        let (a, b) = (&sc.waypoints[0], &sc.waypoints[1]);
        let d = (b.position_in_world_m[0] - a.position_in_world_m[0])
            .hypot(b.position_in_world_m[1] - a.position_in_world_m[1]);
        let tt = b.t_s - a.t_s;
        let bound = 0.513 * (5.7735 * d / (tt * tt) + 0.25 / 0.5 + 0.5);
        assert!(worst_cw < bound, "{name}: {worst_cw} > {bound}");
        // the release: tension 0 at once, announced with the first sample after it
        sim.step(None, &mut s);
        let cut = sim.truth().cuts[0];
        assert_eq!(cut.cable, 2);
        assert_eq!(cut.first_seq_after, s.header.seq);
        for _ in 0..50 {
            sim.step(None, &mut s);
            assert_eq!(sim.plant().state().tension_n[2], 0.0);
            assert!(sim.plant().state().cut[2]);
        }
        println!(
            "{name}: tracking {worst_track:.2e} m, |tau3 - m3 g| <= {worst_cw:.3} N, |v| {speed:.3}"
        );
    }
}

#[test]
fn scenarios_that_drive_or_cut_a_counterweight_are_refused() {
    let (robot, sc) = load("thesis_test_a");
    let mut bad = sc.clone();
    bad.faults[0].kind = FaultKind::CutCable { cable: 2 };
    let e = DriveSim::new(&robot, &bad, 1).unwrap_err().to_string();
    assert!(
        e.contains("faults[0]") && e.contains("counterweight"),
        "{e}"
    );
    let mut bad = sc.clone();
    bad.faults[0].kind = FaultKind::ReleaseCounterweight { cable: 0 };
    let e = DriveSim::new(&robot, &bad, 1).unwrap_err().to_string();
    assert!(
        e.contains("faults[0].cable") && e.contains("not a counterweight"),
        "{e}"
    );
    // the three-winch model of the same rig refuses a release too
    let w = cdpr_model::Robot::from_toml_path(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../configs/robots/prototype_2dof.toml"),
    )
    .unwrap();
    let mut bad = sc.clone();
    bad.faults[0].kind = FaultKind::ReleaseCounterweight { cable: 2 };
    let e = DriveSim::new(&w, &bad, 1).unwrap_err().to_string();
    assert!(e.contains("not a counterweight"), "{e}");
}
