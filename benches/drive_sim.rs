//! cdpr-drive-sim benches: one drive cycle (`DriveSim::step`: fault check, nominal
//! controller, `cdpr-model` RK4 plant over one 1 ms period, encoder model, sealing) in nominal
//! flight on the shipped scenarios. Baseline in the same run: the plant alone
//! (`Plant::step` over one period with constant holding torques), i.e. the RK4 sub-steps.
//! The 1 kHz budget is 1000 us per cycle.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use cdpr_drive_sim::{DriveSim, NominalController, Plant, Scenario};
use cdpr_wire::EncoderSample;
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;

fn load(name: &str) -> (cdpr_model::Robot, Scenario) {
    let p = format!(
        "{}/configs/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let mut sc = Scenario::from_toml_path(p).unwrap();
    sc.faults.clear(); // nominal flight
    sc.duration_s = 1e9;
    let robot = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
    (robot, sc)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("drive_sim");
    group
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_secs(1))
        .sample_size(30);
    for name in [
        "planar_square_linear",
        "prototype_2dof_break",
        "stadium_camera_ellipse",
    ] {
        let (robot, sc) = load(name);
        let p0 = sc.waypoints[0].position_in_world_m;
        let ctrl = NominalController::new(&robot, 1.0, 1.0);
        let tau0 = ctrl.static_tensions(&p0);
        let mut plant = Plant::new(&robot, p0, &tau0, sc.period_s).unwrap();
        let hold = plant.state().motor_torque_nm;
        group.bench_function(format!("plant_step_1ms/{name}"), |b| {
            b.iter(|| {
                plant.step(black_box(&hold), sc.period_s);
                black_box(plant.state().t_s)
            });
        });
        let mut sim = DriveSim::new(&robot, &sc, 1).unwrap();
        let mut s = EncoderSample::ZERO;
        // start in flight (the first waypoint's hold is shorter than a measurement)
        while sim.t_s() < sc.waypoints[0].t_s + 0.3 {
            sim.step(None, &mut s);
        }
        group.bench_function(format!("drive_step/{name}"), |b| {
            b.iter(|| black_box(sim.step(None, &mut s)));
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
