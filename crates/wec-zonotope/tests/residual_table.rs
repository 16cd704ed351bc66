//! Residual tables (offline safe poses of one failed cable) against an independent oracle: every
//! grid pose of the table (entries and rejected poses) is re-decided by a Clarabel LP written
//! here, on a structure matrix computed here from the anchors and attachments (not by
//! `cdpr_model::kinematics`, not by the facet walk or the zonotope):
//!
//!   maximise t  s.t.  S_r tau = -w_gravity,  lo + t <= tau <= hi - t   (lo, hi: degraded bounds)
//!
//! The pose holds iff t* >= 0. Tolerance: a pose counts as decided by the LP when |t*| > 1e-6 N
//! (Clarabel's tolerances are 1e-9); entries must have t* >= -1e-6 N, rejected poses t* <= 1e-6 N,
//! and at most 1 % of the poses may fall in the undecided band. The capacity margin of sampled
//! entries is checked as a radius: a force of 0.99 * margin_n in random directions (moment held
//! at zero) added to the static load is still exertable (same LP with t >= 0).
//! The stamp: a modified robot (mass, one anchor), another cable, another cable count and
//! another format are each rejected with their typed error.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use std::path::PathBuf;

use cdpr_model::{MotionType, Robot};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{Rotation3, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use wec_zonotope::residual_table::{
    RESIDUAL_TABLE_FORMAT, ResidualTable, ResidualTableError, ResidualTableSettings,
    residual_table_file_name,
};

const LP_TOL_N: f64 = 1e-6;

fn robot_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/robots")
        .join(name)
}

fn robot(name: &str) -> Robot {
    Robot::from_toml_path(robot_path(name)).unwrap()
}

fn tmp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("wec-residual-table-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Structure matrix (n x m-1, rows of columns) without the failed cable, from the robot data.
fn structure_without(robot: &Robot, pose: &[f64], failed: usize) -> Vec<Vec<f64>> {
    let motion = robot.motion();
    let (p, rot) = match motion {
        MotionType::SpatialRigidBody => (
            Vector3::new(pose[0], pose[1], pose[2]),
            Rotation3::from_scaled_axis(Vector3::new(pose[3], pose[4], pose[5])),
        ),
        MotionType::PlanarRigidBody => (
            Vector3::new(pose[0], pose[1], 0.0),
            Rotation3::from_axis_angle(&Vector3::z_axis(), pose[2]),
        ),
        MotionType::SpatialPointMass => (
            Vector3::new(pose[0], pose[1], pose[2]),
            Rotation3::identity(),
        ),
        _ => (Vector3::new(pose[0], pose[1], 0.0), Rotation3::identity()),
    };
    let mut cols = Vec::new();
    for (i, c) in robot.cables().iter().enumerate() {
        if i == failed {
            continue;
        }
        let rho = rot * c.attachment_in_platform;
        let v = c.anchor_in_world - p - rho;
        let u = v / v.norm();
        let col = match motion {
            MotionType::SpatialRigidBody => {
                let mo = rho.cross(&u);
                vec![u.x, u.y, u.z, mo.x, mo.y, mo.z]
            }
            MotionType::PlanarRigidBody => vec![u.x, u.y, rho.x * u.y - rho.y * u.x],
            MotionType::SpatialPointMass => vec![u.x, u.y, u.z],
            _ => vec![u.x, u.y],
        };
        cols.push(col);
    }
    cols
}

/// max t s.t. S tau = rhs, lo + t <= tau <= hi - t. `None` when Clarabel finds no solution
/// (infeasible even with t free means rhs is not in the span: reported as -inf).
fn lp_slack(cols: &[Vec<f64>], rhs: &[f64], lo: &[f64], hi: &[f64]) -> f64 {
    let n = rhs.len();
    let m = cols.len();
    let nv = m + 1;
    let rows = n + 2 * m;
    let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
    for i in 0..m {
        for r in 0..n {
            if cols[i][r] != 0.0 {
                rowval.push(r);
                nzval.push(cols[i][r]);
            }
        }
        rowval.push(n + i); // tau_i + t <= hi_i
        nzval.push(1.0);
        rowval.push(n + m + i); // -tau_i + t <= -lo_i
        nzval.push(-1.0);
        colptr.push(rowval.len());
    }
    for i in 0..m {
        rowval.push(n + i);
        nzval.push(1.0);
    }
    for i in 0..m {
        rowval.push(n + m + i);
        nzval.push(1.0);
    }
    colptr.push(rowval.len());
    let a = CscMatrix::new(rows, nv, colptr, rowval, nzval);
    let p = CscMatrix::zeros((nv, nv));
    let mut q = vec![0.0; nv];
    q[m] = -1.0;
    let mut b = rhs.to_vec();
    b.extend_from_slice(hi);
    b.extend(lo.iter().map(|v| -v));
    let cones = [
        SupportedConeT::ZeroConeT(n),
        SupportedConeT::NonnegativeConeT(2 * m),
    ];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-9)
        .tol_gap_rel(1e-9)
        .tol_feas(1e-9)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => solver.solution.x[m],
        _ => f64::NEG_INFINITY,
    }
}

fn bounds(robot: &Robot, failed: usize, margin: f64) -> (Vec<f64>, Vec<f64>) {
    let mut lo = Vec::new();
    let mut hi = Vec::new();
    for (i, c) in robot.cables().iter().enumerate() {
        if i != failed {
            lo.push(c.tension_min_n + margin);
            hi.push(c.tension_max_n - margin);
        }
    }
    (lo, hi)
}

fn gravity_rhs(robot: &Robot) -> Vec<f64> {
    let dim = robot.motion().point_dim();
    let g = robot.gravity_in_world_m_s2() * robot.mass_kg();
    let mut w = vec![0.0; robot.dof()];
    for k in 0..dim {
        w[k] = -g[k];
    }
    w
}

/// Every grid pose of a table, rebuilt from its stamp.
fn grid_poses(t: &ResidualTable, dim: usize) -> Vec<Vec<f64>> {
    let mut out = Vec::new();
    let c = t.grid_counts;
    for i in 0..c[0] {
        for j in 0..c[1] {
            for k in 0..c[2] {
                for o in &t.orientations_rad {
                    let idx = [i, j, k];
                    let mut pose: Vec<f64> = (0..dim)
                        .map(|a| t.grid_origin_in_world_m[a] + t.settings.step_m * idx[a] as f64)
                        .collect();
                    pose.extend_from_slice(o);
                    out.push(pose);
                }
            }
        }
    }
    out
}

fn check_against_lp(
    r: &Robot,
    name: &str,
    failed: usize,
    settings: &ResidualTableSettings,
) -> ResidualTable {
    let t = ResidualTable::build(r, failed, settings, &|_, _| {}).unwrap();
    let dim = r.motion().point_dim();
    let poses = grid_poses(&t, dim);
    assert_eq!(poses.len(), t.poses_evaluated, "{name}: grid size");
    let (lo, hi) = bounds(r, failed, settings.tension_margin_n);
    let rhs = gravity_rhs(r);
    let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9);
    let mut next = 0;
    let (mut undecided, mut agree_in, mut agree_out) = (0, 0, 0);
    for pose in &poses {
        let is_entry = next < t.entries.len() && close(&t.entries[next].pose, pose);
        if is_entry {
            next += 1;
        }
        let slack = lp_slack(&structure_without(r, pose, failed), &rhs, &lo, &hi);
        if slack.abs() <= LP_TOL_N {
            undecided += 1;
            continue;
        }
        if is_entry {
            assert!(
                slack > 0.0,
                "{name} cable {failed}: entry {pose:?} but LP slack {slack} N"
            );
            agree_in += 1;
        } else {
            assert!(
                slack < 0.0,
                "{name} cable {failed}: rejected {pose:?} but LP slack {slack} N"
            );
            agree_out += 1;
        }
    }
    assert_eq!(
        next,
        t.entries.len(),
        "{name}: every entry is a grid pose, in grid order"
    );
    assert!(
        undecided * 100 <= poses.len(),
        "{name}: {undecided} of {} poses within {LP_TOL_N} N of the boundary",
        poses.len()
    );
    println!(
        "{name} cable {failed}: {} poses, {agree_in} holdable and {agree_out} not (both agree \
         with the LP), {undecided} undecided, {} disagreements rejected",
        poses.len(),
        t.disagreements
    );
    t
}

#[test]
fn ipanema_entries_and_rejections_agree_with_lp() {
    let settings = ResidualTableSettings {
        step_m: 0.35,
        tilts_rad: vec![12f64.to_radians()],
        tension_margin_n: 30.0,
    };
    for failed in [0, 5] {
        let t = check_against_lp(&robot("ipanema_8.toml"), "ipanema_8", failed, &settings);
        assert!(
            !t.entries.is_empty(),
            "cable {failed}: residual workspace empty"
        );
        assert!(
            t.entries.len() < t.poses_evaluated,
            "cable {failed}: every pose holdable: the oracle would not test rejections"
        );
    }
}

#[test]
fn planar_rigid_agrees_with_lp() {
    let settings = ResidualTableSettings {
        step_m: 0.1,
        tilts_rad: vec![0.2],
        tension_margin_n: 0.0,
    };
    // horizontal plane, 3 cables left for 3 DOF and tension minima > 0: a square full-rank S_r
    // only has tau = 0 for a zero wrench, so no pose holds (the LP must agree everywhere)
    for failed in 0..4 {
        let t = check_against_lp(
            &robot("planar_rigid_4.toml"),
            "planar_rigid_4",
            failed,
            &settings,
        );
        assert!(
            t.entries.is_empty(),
            "cable {failed}: a horizontal 3-cable hold"
        );
    }
    // the same robot in a vertical plane (gravity -y): the unique tensions are in bounds somewhere
    let text = std::fs::read_to_string(robot_path("planar_rigid_4.toml")).unwrap();
    let vertical = text.replacen(
        "gravity_in_world_m_s2 = [0.0, 0.0]",
        "gravity_in_world_m_s2 = [0.0, -9.81]",
        1,
    );
    assert_ne!(vertical, text, "the gravity line was found");
    let r = Robot::from_toml_str(&vertical, "vertical planar_rigid_4").unwrap();
    let mut holds = 0;
    for failed in 0..4 {
        holds += check_against_lp(&r, "vertical planar_rigid_4", failed, &settings)
            .entries
            .len();
    }
    assert!(holds > 0, "no hold pose in the vertical plane");
}

#[test]
fn margin_is_a_force_radius() {
    let r = robot("ipanema_8.toml");
    let settings = ResidualTableSettings {
        step_m: 0.5,
        tilts_rad: vec![],
        tension_margin_n: 30.0,
    };
    let failed = 2;
    let t = ResidualTable::build(&r, failed, &settings, &|_, _| {}).unwrap();
    let (lo, hi) = bounds(&r, failed, settings.tension_margin_n);
    let rhs = gravity_rhs(&r);
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let mut checked = 0;
    for e in t.entries.iter().step_by(7) {
        let cols = structure_without(&r, &e.pose, failed);
        for _ in 0..8 {
            let mut f: Vector3<f64> = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            f *= 0.99 * e.margin_n / f.norm().max(1e-12);
            let mut w = rhs.clone();
            for k in 0..3 {
                w[k] += f[k];
            }
            let slack = lp_slack(&cols, &w, &lo, &hi);
            assert!(
                slack >= -LP_TOL_N,
                "pose {:?}: a force of 0.99 x margin {} N is not exertable (slack {slack} N)",
                e.pose,
                e.margin_n
            );
            checked += 1;
        }
    }
    assert!(checked > 0, "no entry sampled");
}

#[test]
fn stamp_rejects_stale_tables() {
    let r = robot("ipanema_8.toml");
    let settings = ResidualTableSettings {
        step_m: 0.6,
        tilts_rad: vec![0.1],
        tension_margin_n: 10.0,
    };
    let mut bar = std::sync::Mutex::new((0, 0));
    let t = ResidualTable::build(&r, 3, &settings, &|done, total| {
        let mut g = bar.lock().unwrap();
        *g = (g.0.max(done), total);
    })
    .unwrap();
    let (done, total) = *bar.get_mut().unwrap();
    assert_eq!(
        (done, total),
        (t.poses_evaluated, t.poses_evaluated),
        "progress reaches the end"
    );
    let dir = tmp_dir("stamp");
    let path = dir.join(residual_table_file_name(3));
    t.save(&path).unwrap();
    let back = ResidualTable::load(&path, &r, 3).unwrap();
    assert_eq!(back, t, "JSON round trip");
    assert_eq!(back.format, RESIDUAL_TABLE_FORMAT);

    // modified robot: heavier platform; one anchor moved by 1 mm
    let text = std::fs::read_to_string(robot_path("ipanema_8.toml")).unwrap();
    let heavier = text.replacen("mass_kg = 8.0", "mass_kg = 8.5", 1);
    assert_ne!(heavier, text, "the mass line was found");
    let moved = text.replacen("[2.0, 1.5, 3.0]", "[2.001, 1.5, 3.0]", 1);
    assert_ne!(moved, text, "the anchor line was found");
    for modified in [heavier, moved] {
        let r2 = Robot::from_toml_str(&modified, "modified").unwrap();
        match ResidualTable::load(&path, &r2, 3) {
            Err(ResidualTableError::StaleHash { table, robot, .. }) => {
                assert_eq!(table, r.config_hash());
                assert_eq!(robot, r2.config_hash());
            }
            other => panic!("modified robot accepted or wrong error: {other:?}"),
        }
    }
    // another cable
    assert!(matches!(
        ResidualTable::load(&path, &r, 4),
        Err(ResidualTableError::WrongCable {
            table: 3,
            expected: 4,
            ..
        })
    ));
    // another cable count
    let planar = robot("planar_rigid_4.toml");
    assert!(matches!(
        ResidualTable::load(&path, &planar, 3),
        Err(ResidualTableError::CableCount {
            table: 8,
            robot: 4,
            ..
        })
    ));
    // another format, no format
    let json = std::fs::read_to_string(&path).unwrap();
    let other = json.replacen(
        &format!("\"format\":{RESIDUAL_TABLE_FORMAT}"),
        "\"format\":99",
        1,
    );
    assert_ne!(other, json, "format field found");
    std::fs::write(&path, &other).unwrap();
    assert!(matches!(
        ResidualTable::load(&path, &r, 3),
        Err(ResidualTableError::Format {
            found: Some(99),
            ..
        })
    ));
    std::fs::write(&path, "{\"entries\": []}").unwrap();
    assert!(matches!(
        ResidualTable::load(&path, &r, 3),
        Err(ResidualTableError::Format { found: None, .. })
    ));
    // malformed entry: a pose of the wrong length
    let mut bad = t.clone();
    if let Some(e) = bad.entries.first_mut() {
        e.pose.pop();
    } else {
        panic!("no entries");
    }
    bad.save(&path).unwrap();
    assert!(matches!(
        ResidualTable::load(&path, &r, 3),
        Err(ResidualTableError::Malformed { .. })
    ));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_settings_are_typed_errors() {
    let r = robot("ipanema_8.toml");
    let ok = ResidualTableSettings {
        step_m: 0.5,
        tilts_rad: vec![],
        tension_margin_n: 0.0,
    };
    let with = |f: &dyn Fn(&mut ResidualTableSettings)| {
        let mut s = ok.clone();
        f(&mut s);
        ResidualTable::build(&r, 0, &s, &|_, _| {})
    };
    for bad in [0.0, -0.1, f64::NAN] {
        assert!(matches!(
            with(&|s| s.step_m = bad),
            Err(ResidualTableError::Setting {
                setting: "step_m",
                ..
            })
        ));
    }
    assert!(matches!(
        with(&|s| s.step_m = 1e-4),
        Err(ResidualTableError::Setting {
            setting: "step_m",
            ..
        })
    ));
    assert!(matches!(
        with(&|s| s.tension_margin_n = 2000.0),
        Err(ResidualTableError::Setting {
            setting: "tension_margin_n",
            ..
        })
    ));
    assert!(matches!(
        with(&|s| s.tilts_rad = vec![4.0]),
        Err(ResidualTableError::Setting {
            setting: "tilts_rad",
            ..
        })
    ));
    assert!(matches!(
        ResidualTable::build(&r, 8, &ok, &|_, _| {}),
        Err(ResidualTableError::CableIndex {
            cable: 8,
            n_cables: 8
        })
    ));
    let point = robot("spatial_cube_4.toml");
    assert!(matches!(
        ResidualTable::build(
            &point,
            0,
            &ResidualTableSettings {
                tilts_rad: vec![0.1],
                ..ok.clone()
            },
            &|_, _| {}
        ),
        Err(ResidualTableError::Setting {
            setting: "tilts_rad",
            ..
        })
    ));
}
