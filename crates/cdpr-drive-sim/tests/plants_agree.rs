//! The built-in point-mass plant and `cdpr-model`'s RK4 simulator (through `ModelPlant`)
//! are independent implementations of the same physics: under the same nominal controller
//! and the same cut they must fly the same path and produce the same encoder readings.

#![allow(clippy::unwrap_used, clippy::float_cmp)]

use cdpr_drive_sim::{DriveSim, Plant, Scenario};
use cdpr_wire::EncoderSample;

fn compare(name: &str, pos_tol_m: f64, after_cut_s: f64) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenarios");
    let mut sc = Scenario::from_toml_path(root.join(format!("{name}.toml"))).unwrap();
    sc.encoder.angle_noise_counts = 0.0;
    sc.encoder.rate_noise_rad_s = 0.0;
    let robot = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
    let (cable, cut_s) = sc.first_cut().unwrap();
    let mut a = DriveSim::new(&robot, &sc, 1).unwrap();
    let mut b = DriveSim::with_model_simulator(&robot, &sc, 1).unwrap();
    let (mut sa, mut sb) = (EncoderSample::ZERO, EncoderSample::ZERO);
    let mut worst: f64 = 0.0;
    let mut worst_beta: f64 = 0.0;
    while a.t_s() < cut_s + after_cut_s {
        a.step(None, &mut sa);
        b.step(None, &mut sb);
        let (pa, pb) = (a.plant().state(), b.plant().state());
        let d: f64 = (0..3)
            .map(|k| (pa.position_in_world_m[k] - pb.position_in_world_m[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        worst = worst.max(d);
        for i in 0..robot.n_cables() {
            worst_beta = worst_beta
                .max((pa.beta_rad[i] - pb.beta_rad[i]).abs() * robot.cables()[i].drum_radius_m);
        }
    }
    assert!(worst < pos_tol_m, "{name}: plants diverge by {worst} m");
    assert!(
        worst_beta < pos_tol_m,
        "{name}: reeled lengths diverge by {worst_beta} m"
    );
    assert_eq!(b.plant().state().tension_n[cable], 0.0);
    assert!(b.plant().state().cut[cable]);
}

#[test]
fn planar_square_plants_agree() {
    compare("planar_square_linear", 2e-3, 0.2);
}

#[test]
fn stadium_plants_agree() {
    compare("stadium_camera_ellipse", 5e-2, 0.3);
}
