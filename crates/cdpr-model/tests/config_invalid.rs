//! Each invalid robot description fails with a typed error naming its field path.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(clippy::needless_range_loop, clippy::cast_lossless, clippy::float_cmp)]

use cdpr_model::{ConfigError, Robot};

fn read(name: &str) -> String {
    let p = format!(
        "{}/../../configs/robots/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::read_to_string(p).unwrap()
}

/// Replace the `n`-th (0-based) occurrence of `from` by `to`.
fn replace_nth(text: &str, from: &str, to: &str, n: usize) -> String {
    let (idx, _) = text
        .match_indices(from)
        .nth(n)
        .unwrap_or_else(|| panic!("pattern {from:?} #{n} not found"));
    format!("{}{}{}", &text[..idx], to, &text[idx + from.len()..])
}

fn err_of(text: &str) -> ConfigError {
    match Robot::from_toml_str(text, "test") {
        Ok(_) => panic!("invalid config accepted"),
        Err(e) => e,
    }
}

fn expect_path(text: &str, path: &str) -> ConfigError {
    let e = err_of(text);
    assert_eq!(e.field_path(), Some(path), "error was: {e}");
    e
}

#[test]
fn base_files_are_valid() {
    for f in [
        "prototype_2dof",
        "planar_rigid_4",
        "ipanema_8",
        "stadium_camera",
    ] {
        Robot::from_toml_str(&read(f), f).unwrap();
    }
}

#[test]
fn missing_field() {
    let t = replace_nth(&read("prototype_2dof"), "tension_max_n = 20.0", "", 2);
    let e = expect_path(&t, "cables[2].tension_max_n");
    assert!(matches!(e, ConfigError::MissingField { .. }));
}

#[test]
fn unknown_key() {
    let t = replace_nth(
        &read("prototype_2dof"),
        "drum_radius_m",
        "drum_radius_mm = 1.0\ndrum_radius_m",
        1,
    );
    let e = expect_path(&t, "cables[1].drum_radius_mm");
    assert!(matches!(e, ConfigError::UnknownField { .. }));
    let t = format!("colour = \"red\"\n{}", read("prototype_2dof"));
    expect_path(&t, "colour");
}

#[test]
fn wrong_type() {
    let t = replace_nth(
        &read("prototype_2dof"),
        "mass_kg = 1.036",
        "mass_kg = \"heavy\"",
        0,
    );
    let e = expect_path(&t, "platform.mass_kg");
    assert!(matches!(e, ConfigError::WrongType { .. }));
}

#[test]
fn non_finite_number() {
    let t = replace_nth(
        &read("prototype_2dof"),
        "drum_radius_m = 0.03825",
        "drum_radius_m = nan",
        1,
    );
    let e = expect_path(&t, "cables[1].drum_radius_m");
    assert!(matches!(e, ConfigError::NonFinite { .. }));
    let t = replace_nth(&read("prototype_2dof"), "[0.865, 1.13]", "[inf, 1.13]", 0);
    expect_path(&t, "cables[1].anchor_in_world_m[0]");
}

#[test]
fn tension_min_not_below_max() {
    let t = replace_nth(
        &read("prototype_2dof"),
        "tension_min_n = 1.0",
        "tension_min_n = 20.0",
        2,
    );
    let e = expect_path(&t, "cables[2].tension_max_n");
    assert!(matches!(e, ConfigError::TensionLimits { .. }));
}

#[test]
fn negative_tension_min() {
    let t = replace_nth(
        &read("prototype_2dof"),
        "tension_min_n = 1.0",
        "tension_min_n = -1.0",
        0,
    );
    let e = expect_path(&t, "cables[0].tension_min_n");
    assert!(matches!(e, ConfigError::OutOfRange { .. }));
}

#[test]
fn coincident_anchors() {
    let t = replace_nth(&read("prototype_2dof"), "[0.035, 0.87]", "[0.43, 1.13]", 0);
    let e = expect_path(&t, "cables[2].anchor_in_world_m");
    assert!(matches!(e, ConfigError::CoincidentAnchors { other: 0, .. }));
}

#[test]
fn zero_or_negative_drum_radius() {
    for v in ["0.0", "-0.01"] {
        let t = replace_nth(
            &read("prototype_2dof"),
            "drum_radius_m = 0.03825",
            &format!("drum_radius_m = {v}"),
            0,
        );
        expect_path(&t, "cables[0].drum_radius_m");
    }
}

#[test]
fn wrong_array_size_for_motion_type() {
    // planar robot given a 3-vector
    let t = replace_nth(
        &read("prototype_2dof"),
        "[0.865, 1.13]",
        "[0.865, 1.13, 0.0]",
        0,
    );
    let e = expect_path(&t, "cables[1].anchor_in_world_m");
    assert!(matches!(
        e,
        ConfigError::WrongLength {
            expected: 2,
            found: 3,
            ..
        }
    ));
    // spatial robot given a 2-vector gravity
    let t = replace_nth(&read("ipanema_8"), "[0.0, 0.0, -9.81]", "[0.0, -9.81]", 0);
    expect_path(&t, "platform.gravity_in_world_m_s2");
    // home pose of the wrong length
    let t = replace_nth(
        &read("ipanema_8"),
        "home_pose = [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]",
        "home_pose = [0.0, 0.0, 1.5]",
        0,
    );
    expect_path(&t, "home_pose");
}

#[test]
fn fewer_cables_than_dof() {
    let text = read("prototype_2dof");
    // keep only the first [[cables]] table
    let first = text.match_indices("[[cables]]").nth(1).unwrap().0;
    let e = expect_path(&text[..first], "cables");
    assert!(matches!(
        e,
        ConfigError::CableCount {
            found: 1,
            min: 2,
            ..
        }
    ));
}

#[test]
fn more_than_twelve_cables() {
    let text = read("ipanema_8");
    let start = text.find("[[cables]]").unwrap();
    let mut extra = String::new();
    // four more cables with distinct anchors -> 12 is fine, 13 is not
    for k in 0..5 {
        let c = replace_nth(
            &text[start..text[start + 1..].find("[[cables]]").unwrap() + start + 1],
            "anchor_in_world_m = [2.0, 1.5, 3.0]",
            &format!("anchor_in_world_m = [2.0, 1.5, {}]", 3.1 + 0.1 * k as f64),
            0,
        );
        extra.push_str(&c);
    }
    let twelve = format!(
        "{text}\n{}",
        &extra[..extra.match_indices("[[cables]]").nth(4).unwrap().0]
    );
    Robot::from_toml_str(&twelve, "12").unwrap();
    let thirteen = format!("{text}\n{extra}");
    let e = expect_path(&thirteen, "cables");
    assert!(matches!(
        e,
        ConfigError::CableCount {
            found: 13,
            max: 12,
            ..
        }
    ));
}

#[test]
fn zero_mass() {
    let t = replace_nth(
        &read("prototype_2dof"),
        "mass_kg = 1.036",
        "mass_kg = 0.0",
        0,
    );
    expect_path(&t, "platform.mass_kg");
}

#[test]
fn inertia_not_positive_definite() {
    let t = replace_nth(&read("ipanema_8"), "[[0.086667", "[[-0.086667", 0);
    let e = expect_path(&t, "platform.inertia_in_platform_kg_m2");
    assert!(matches!(e, ConfigError::InertiaNotPositiveDefinite { .. }));
    // asymmetric
    let t = replace_nth(
        &read("ipanema_8"),
        "[[0.086667, 0.0, 0.0]",
        "[[0.086667, 0.01, 0.0]",
        0,
    );
    expect_path(&t, "platform.inertia_in_platform_kg_m2");
    // planar rigid: zero Izz
    let t = replace_nth(
        &read("planar_rigid_4"),
        "inertia_zz_kg_m2 = 0.027083",
        "inertia_zz_kg_m2 = 0.0",
        0,
    );
    expect_path(&t, "platform.inertia_zz_kg_m2");
    // rigid body without inertia
    let t = replace_nth(
        &read("planar_rigid_4"),
        "inertia_zz_kg_m2 = 0.027083",
        "",
        0,
    );
    let e = expect_path(&t, "platform.inertia_zz_kg_m2");
    assert!(matches!(e, ConfigError::MissingField { .. }));
}

#[test]
fn empty_collision_box() {
    let t = replace_nth(
        &read("prototype_2dof"),
        "max_corner_in_world_m = [0.966, 1.10]",
        "max_corner_in_world_m = [0.966, 0.05]",
        0,
    );
    let e = expect_path(&t, "collision_box.max_corner_in_world_m");
    assert!(matches!(e, ConfigError::EmptyBox { axis: 1, .. }));
}

#[test]
fn safe_point_outside_box() {
    let t = replace_nth(
        &read("prototype_2dof"),
        "position_in_world_m = [0.65, 0.85]",
        "position_in_world_m = [0.65, 1.5]",
        0,
    );
    let e = expect_path(&t, "safe_points[0].position_in_world_m");
    assert!(matches!(e, ConfigError::OutsideBox { .. }));
}

#[test]
fn unknown_motion_type() {
    let t = replace_nth(
        &read("prototype_2dof"),
        "\"planar_point_mass\"",
        "\"hovercraft\"",
        0,
    );
    expect_path(&t, "motion");
}

#[test]
fn attachment_offset_on_a_point_mass() {
    let t = replace_nth(
        &read("prototype_2dof"),
        "attachment_in_platform_m = [0.0, 0.0]",
        "attachment_in_platform_m = [0.1, 0.0]",
        1,
    );
    expect_path(&t, "cables[1].attachment_in_platform_m");
}

#[test]
fn syntax_error_is_typed() {
    let e = err_of("name = ");
    assert!(matches!(e, ConfigError::Syntax { .. }));
    assert!(e.field_path().is_none());
}

#[test]
fn hash_depends_on_physics_not_on_description() {
    let base = Robot::from_toml_str(&read("prototype_2dof"), "a").unwrap();
    let t = replace_nth(
        &read("prototype_2dof"),
        "description = \"",
        "description = \"changed ",
        0,
    );
    assert_eq!(
        Robot::from_toml_str(&t, "b").unwrap().config_hash(),
        base.config_hash()
    );
    let t = replace_nth(
        &read("prototype_2dof"),
        "drum_radius_m = 0.03825",
        "drum_radius_m = 0.03826",
        2,
    );
    assert_ne!(
        Robot::from_toml_str(&t, "c").unwrap().config_hash(),
        base.config_hash()
    );
}
