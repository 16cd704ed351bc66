//! Sector tables for the landing: spatial tables (azimuth x elevation bands), the typed
//! errors of a missing, stale, other-format, other-scenario or mismatched table, and the
//! rest-to-rest landing law of 4.2.3 against its table (dense sampling, independent of the
//! planner's 64 samples) and against the exact WEC along the ray (on-line LPs).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use cdpr_model::Robot;
use recovery_linear::{
    LinearRecovery, PlatformState, RecoveryError, RecoverySettings, ScenarioAnalyzer, SectorTable,
    plan_landing_law,
};

fn config(name: &str) -> Robot {
    Robot::from_toml_path(format!(
        "{}/../../configs/robots/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("recovery_linear_tables_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn spatial_table_sectors_round_trip_and_typed_errors() {
    let robot = config("spatial_cube_4");
    let sp: [f64; 3] = robot.safe_points()[0].position_in_world.into();
    let s = RecoverySettings::new(sp);
    let t = SectorTable::compute(&robot, &[3], &s, 12, 1, 0.05).unwrap();
    assert_eq!(t.n_elevation, 6);
    assert_eq!(t.sectors.len(), 72);
    // sector_of: a point straight below the SP lies in the lowest band, one straight
    // above in the highest; a point at azimuth 100 deg, elevation 20 deg in the sector
    // whose angles contain it
    let below = t.sector_of(&[sp[0], sp[1], sp[2] - 0.3]);
    assert!(t.sectors[below].elevation_from_rad <= -1.0);
    let above = t.sector_of(&[sp[0], sp[1], sp[2] + 0.3]);
    assert!(t.sectors[above].elevation_to_rad >= 1.0);
    let (az, el) = (100f64.to_radians(), 20f64.to_radians());
    let p = [
        sp[0] + 0.2 * el.cos() * az.cos(),
        sp[1] + 0.2 * el.cos() * az.sin(),
        sp[2] + 0.2 * el.sin(),
    ];
    let sec = &t.sectors[t.sector_of(&p)];
    assert!(sec.angle_from_rad <= az && az < sec.angle_to_rad, "{sec:?}");
    assert!(
        sec.elevation_from_rad <= el && el < sec.elevation_to_rad,
        "{sec:?}"
    );
    // every sector's bounds are the conservative ones of its corner rays: at the SP's
    // neighbourhood (inside the residual workspace) 0 lies within them
    let (lo, hi) = t.bounds(t.sector_of(&p), 0.05).unwrap();
    assert!(lo <= 0.0 && hi >= 0.0, "({lo}, {hi})");

    let path = tmp("cube_d.json");
    t.save(&path).unwrap();
    assert_eq!(SectorTable::load(&path, &robot, &[3]).unwrap(), t);
    assert!(matches!(
        SectorTable::load(&path, &config("prototype_2dof"), &[3]),
        Err(RecoveryError::StaleTable { .. })
    ));
    assert!(matches!(
        SectorTable::load(&path, &robot, &[0]),
        Err(RecoveryError::ScenarioMismatch { .. })
    ));
    assert!(matches!(
        SectorTable::load(tmp("no_such_table.json"), &robot, &[3]),
        Err(RecoveryError::MissingTable { .. })
    ));
    let mut old = t.clone();
    old.format = 1;
    old.save(tmp("old.json")).unwrap();
    assert!(matches!(
        SectorTable::load(tmp("old.json"), &robot, &[3]),
        Err(RecoveryError::TableFormat {
            found: 1,
            expected: 2
        })
    ));
    // attaching: the planner's safe point and cap must be the table's
    let mut other_sp = s;
    other_sp.safe_point_in_world_m[2] -= 0.1;
    let mut pl = LinearRecovery::new(&robot, &[3], other_sp).unwrap();
    assert!(matches!(
        pl.attach_sector_table(t.clone()),
        Err(RecoveryError::TableMismatch {
            field: "safe_point_in_world_m"
        })
    ));
    let mut capped = s;
    capped.tension_max_after_failure_n = Some(8.0);
    let mut pl = LinearRecovery::new(&robot, &[3], capped).unwrap();
    assert!(matches!(
        pl.attach_sector_table(t.clone()),
        Err(RecoveryError::TableMismatch {
            field: "tension_max_after_failure_n"
        })
    ));
    let mut pl = LinearRecovery::new(&robot, &[0], s).unwrap();
    assert!(matches!(
        pl.attach_sector_table(t.clone()),
        Err(RecoveryError::ScenarioMismatch { .. })
    ));
    let mut pl = LinearRecovery::new(&robot, &[3], s).unwrap();
    pl.attach_sector_table(t).unwrap();
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}

/// The landing law from several points of the prototype's residual workspace (A3 cut):
/// end conditions, force inside the (unshrunk) table bounds at 2000 instants, and inside
/// the exact WEC along the ray at 100 instants (the on-line LPs of the planner at the
/// reference points: the table is conservative for the actual ray only if the rays of
/// the sector bracket it, so this is the check that matters for tracking).
#[test]
fn landing_law_inside_table_and_exact_wec() {
    let robot = config("prototype_2dof");
    let mut an = ScenarioAnalyzer::new(&robot, &[2], None).unwrap();
    let sp = an
        .safe_point_with_clearance(15, 0.2)
        .unwrap()
        .position_in_world_m;
    let s = RecoverySettings::new(sp);
    let t = SectorTable::compute(&robot, &[2], &s, 72, 1, 0.01).unwrap();
    let mass = robot.mass_kg();
    let mut probe = LinearRecovery::new(&robot, &[2], s).unwrap();
    let (mut planned, mut holdable) = (0, 0);
    for k in 0..24 {
        let az = f64::from(k) * 15f64.to_radians() + 0.01;
        for d0 in [0.05, 0.12, 0.25] {
            let p = [sp[0] + d0 * az.cos(), sp[1] + d0 * az.sin()];
            let dir = [-az.cos(), -az.sin(), 0.0];
            // the planner lands from a hold point: statically feasible on its own ray
            let Some((l0, h0)) =
                probe.wec_along(&PlatformState::from_slices(&p, &[0.0, 0.0]).unwrap(), &dir)
            else {
                continue;
            };
            if l0 > 0.0 || h0 < 0.0 {
                continue;
            }
            holdable += 1;
            let sector = t.sector_of(&p);
            let Ok(law) = plan_landing_law(&t, sector, d0, 0.0, mass, 0.25) else {
                continue;
            };
            planned += 1;
            let (a0, b0, c0) = law.sample(0.0);
            let (a1, b1, c1) = law.sample(law.duration_s);
            assert!((a0 - d0).abs() < 1e-12 && b0.abs() < 1e-12 && c0.abs() < 1e-12);
            assert!(a1.abs() < 1e-9 && b1.abs() < 1e-9 && c1.abs() < 1e-9);
            // (t = 0 is the hold point, checked against the exact WEC below: the table's
            // sector bounds there are those of its rays, the law needs f = 0 exactly there)
            for j in 1..=2000 {
                let (d, _, dd) = law.sample(law.duration_s * f64::from(j) / 2000.0);
                let f = -mass * dd;
                let (lo, hi) = t.bounds(sector, d.max(0.0)).unwrap();
                assert!(
                    f >= lo - 1e-9 && f <= hi + 1e-9,
                    "force {f} outside the table [{lo}, {hi}] at d = {d}"
                );
            }
            for j in 0..=100 {
                let (d, _, dd) = law.sample(law.duration_s * f64::from(j) / 100.0);
                if d < 0.01 {
                    continue;
                }
                let q = [sp[0] + d * az.cos(), sp[1] + d * az.sin()];
                let (lo, hi) = probe
                    .wec_along(&PlatformState::from_slices(&q, &[0.0, 0.0]).unwrap(), &dir)
                    .unwrap();
                let f = -mass * dd;
                assert!(
                    f >= lo - 1e-6 && f <= hi + 1e-6,
                    "force {f} outside the WEC [{lo}, {hi}] at d = {d}, az = {az}"
                );
            }
        }
    }
    println!(
        "landing laws planned and checked: {planned} of {holdable} holdable starts (72 tried)"
    );
    assert!(
        planned * 2 >= holdable,
        "only {planned} of {holdable} laws planned"
    );
}
