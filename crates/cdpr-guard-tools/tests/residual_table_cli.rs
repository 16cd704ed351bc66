//! `cdpr-guard-tools residual-table`: the files it writes load and verify against the robot,
//! hold what the summary line says, and carry the requested grid (step, tilts, margin).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::PathBuf;
use std::process::Command;

use wec_zonotope::residual_table::{ResidualTable, residual_table_file_name};

fn robot_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/robots")
        .join(name)
}

fn run(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_cdpr-guard-tools"))
        .arg("residual-table")
        .args(args)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "exit {:?}\nstdout {stdout}\nstderr {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// `(feasible, evaluated)` from the line `cable <i>: <f> of <e> poses hold ...`.
fn counts(stdout: &str, cable: usize) -> (usize, usize) {
    let line = stdout
        .lines()
        .find(|l| l.starts_with(&format!("cable {cable}: ")))
        .unwrap_or_else(|| panic!("no line for cable {cable} in {stdout}"));
    let w: Vec<&str> = line.split_whitespace().collect();
    (w[2].parse().unwrap(), w[4].parse().unwrap())
}

#[test]
fn writes_verified_tables_per_cable() {
    let out = std::env::temp_dir().join(format!("residual-cli-{}", std::process::id()));
    let robot = robot_path("ipanema_8.toml");
    let stdout = run(&[
        "--robot",
        robot.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--step-m",
        "0.5",
        "--margin",
        "25",
        "--tilt-deg",
        "8,16",
        "--cable",
        "1,6",
        "--quiet",
    ]);
    let model = cdpr_model::Robot::from_toml_path(&robot).unwrap();
    for cable in [1, 6] {
        let t =
            ResidualTable::load(out.join(residual_table_file_name(cable)), &model, cable).unwrap();
        assert_eq!(counts(&stdout, cable), (t.entries.len(), t.poses_evaluated));
        assert!(!t.entries.is_empty());
        assert!((t.settings.step_m - 0.5).abs() < 1e-12);
        assert!((t.settings.tension_margin_n - 25.0).abs() < 1e-12);
        assert_eq!(t.orientations_rad.len(), 1 + 4 * 2, "home + 4 per tilt");
    }
    assert!(
        !out.join(residual_table_file_name(0)).exists(),
        "only the cables asked for"
    );
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn default_grid_is_relative_to_the_box() {
    let out = std::env::temp_dir().join(format!("residual-cli-def-{}", std::process::id()));
    let robot = robot_path("planar_rigid_4.toml");
    let stdout = run(&[
        "--robot",
        robot.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let model = cdpr_model::Robot::from_toml_path(&robot).unwrap();
    let b = model.collision_box();
    let longest = (b.max_in_world - b.min_in_world).max();
    for cable in 0..4 {
        let t =
            ResidualTable::load(out.join(residual_table_file_name(cable)), &model, cable).unwrap();
        assert!((t.settings.step_m - longest / 20.0).abs() < 1e-12);
        assert_eq!(
            t.orientations_rad.len(),
            3,
            "home +- the default 10 deg tilt"
        );
        let widest = model
            .cables()
            .iter()
            .map(|c| c.tension_max_n - c.tension_min_n)
            .fold(0.0, f64::max);
        assert!((t.settings.tension_margin_n - 0.02 * widest).abs() < 1e-12);
        // horizontal plane, 3 cables for 3 DOF with positive minima: no static hold
        assert_eq!(counts(&stdout, cable).0, 0);
        assert!(stdout.contains("best margin none"));
    }
    std::fs::remove_dir_all(&out).ok();
}
