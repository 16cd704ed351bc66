//! `Robot::config_hash()` follows the canonical form documented in `docs/ipc.md` ("Robot
//! config hash"), so another language can compute it from the TOML file: an independent
//! implementation of that text (from the raw TOML tree, not from `Robot`) must give the same
//! hash for every shipped robot, and the documented reference vectors must hold.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::float_cmp
)] // test code

use std::path::PathBuf;

use cdpr_model::Robot;
use sha2::{Digest, Sha256};
use toml::{Table, Value};

fn robots_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/robots")
}

fn num(v: &Value) -> f64 {
    match v {
        Value::Float(f) => *f,
        Value::Integer(i) => *i as f64,
        other => panic!("not a number: {other:?}"),
    }
}

fn vec3(v: &Value, dim: usize) -> [f64; 3] {
    let a = v.as_array().unwrap();
    assert_eq!(a.len(), dim);
    let mut out = [0.0; 3];
    for (k, x) in a.iter().enumerate() {
        out[k] = num(x);
    }
    out
}

/// The canonical serialisation, written from the documentation's text.
fn documented_canonical_bytes(t: &Table) -> Vec<u8> {
    fn put_str(out: &mut Vec<u8>, s: &str) {
        out.extend_from_slice(&(s.len() as u64).to_le_bytes());
        out.extend_from_slice(s.as_bytes());
    }
    let motion = t["motion"].as_str().unwrap();
    let dim = if motion.starts_with("planar") { 2 } else { 3 };
    let plat = t["platform"].as_table().unwrap();
    let empty = Vec::new();
    let cables = t["cables"].as_array().unwrap();
    let spts = t
        .get("safe_points")
        .and_then(Value::as_array)
        .unwrap_or(&empty);
    let bx = t["collision_box"].as_table().unwrap();
    let mut nums = vec![num(&plat["mass_kg"])];
    let mut inertia = [[0.0f64; 3]; 3]; // [row][col]
    if motion == "planar_rigid_body" {
        inertia[2][2] = num(&plat["inertia_zz_kg_m2"]);
    } else if motion == "spatial_rigid_body" {
        for (i, row) in plat["inertia_in_platform_kg_m2"]
            .as_array()
            .unwrap()
            .iter()
            .enumerate()
        {
            inertia[i] = vec3(row, 3);
        }
    }
    for col in 0..3 {
        for row in inertia {
            nums.push(row[col]); // column-major
        }
    }
    nums.extend(vec3(&plat["gravity_in_world_m_s2"], dim));
    nums.extend(t["home_pose"].as_array().unwrap().iter().map(num));
    nums.extend(vec3(&bx["min_corner_in_world_m"], dim));
    nums.extend(vec3(&bx["max_corner_in_world_m"], dim));
    let g = vec3(&plat["gravity_in_world_m_s2"], dim);
    let g_norm = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    let mut counterweights: Vec<(u64, f64)> = Vec::new();
    for (i, c) in cables.iter().enumerate() {
        let c = c.as_table().unwrap();
        nums.extend(vec3(&c["anchor_in_world_m"], dim));
        nums.extend(vec3(&c["attachment_in_platform_m"], dim));
        if c.get("kind").and_then(Value::as_str) == Some("counterweight") {
            // the derived winch values: m3 |g| twice, drum 1 m, inertia m3, damping 0, 0 counts
            let m3 = num(&c["counterweight_mass_kg"]);
            nums.extend([m3 * g_norm, m3 * g_norm, 1.0, m3, 0.0, 0.0]);
            nums.push(num(&c["axial_stiffness_n"]));
            nums.push(num(&c["axial_damping_n_s"]));
            counterweights.push((i as u64, m3));
            continue;
        }
        for k in [
            "tension_min_n",
            "tension_max_n",
            "drum_radius_m",
            "winch_inertia_kg_m2",
            "winch_damping_nm_s_per_rad",
            "encoder_counts_per_rev",
            "axial_stiffness_n",
            "axial_damping_n_s",
        ] {
            nums.push(num(&c[k]));
        }
    }
    for p in spts {
        nums.extend(vec3(&p["position_in_world_m"], dim));
    }
    let mut out = b"cdpr-model robot v1".to_vec();
    put_str(&mut out, t["name"].as_str().unwrap());
    put_str(&mut out, motion);
    out.extend_from_slice(&(cables.len() as u64).to_le_bytes());
    for v in nums {
        let v = if v == 0.0 { 0.0 } else { v };
        out.extend_from_slice(&v.to_le_bytes());
    }
    for (i, c) in cables.iter().enumerate() {
        let name = c
            .get("name")
            .and_then(Value::as_str)
            .map_or_else(|| format!("cable{i}"), str::to_owned);
        put_str(&mut out, &name);
    }
    for p in spts {
        put_str(&mut out, p["name"].as_str().unwrap());
    }
    if !counterweights.is_empty() {
        out.extend_from_slice(b"counterweights");
        for (i, m3) in counterweights {
            out.extend_from_slice(&i.to_le_bytes());
            out.extend_from_slice(&m3.to_le_bytes());
        }
    }
    out
}

fn documented_hash(text: &str) -> u64 {
    let t: Table = text.parse().unwrap();
    let d = Sha256::digest(documented_canonical_bytes(&t));
    u64::from_le_bytes(d[..8].try_into().unwrap())
}

fn read(name: &str) -> String {
    std::fs::read_to_string(robots_dir().join(name)).unwrap()
}

#[test]
fn every_shipped_robot_hashes_as_documented() {
    let mut n = 0;
    for entry in std::fs::read_dir(robots_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let robot = Robot::from_toml_str(&text, &path.display().to_string()).unwrap();
        assert_eq!(
            robot.config_hash(),
            documented_hash(&text),
            "{}",
            path.display()
        );
        n += 1;
    }
    assert!(n >= 8, "only {n} robot files found");
}

#[test]
fn documented_reference_vectors() {
    // docs/ipc.md, "Robot config hash": reference vectors (16 lower-case hex digits)
    let cases = [
        ("stadium_camera.toml", "95305152db29d3c5"),
        ("planar_rigid_4.toml", "c5a41225e8ce9a07"),
    ];
    for (file, hex) in cases {
        let robot = Robot::from_toml_str(&read(file), file).unwrap();
        assert_eq!(format!("{:016x}", robot.config_hash()), hex, "{file}");
    }
}

#[test]
fn the_hash_covers_values_not_text() {
    let text = read("stadium_camera.toml");
    let base = Robot::from_toml_str(&text, "base").unwrap().config_hash();
    // comments, the description and number spelling are not part of the canonical form
    let respelled = text
        .replace("mass_kg = 30.0", "mass_kg = 30 # integer spelling")
        .replace("description = \"", "description = \"changed ");
    assert_ne!(respelled, text);
    assert_eq!(
        Robot::from_toml_str(&respelled, "respelled")
            .unwrap()
            .config_hash(),
        base
    );
    // -0.0 counts as +0.0
    let neg_zero = text.replacen(
        "gravity_in_world_m_s2 = [0.0,",
        "gravity_in_world_m_s2 = [-0.0,",
        1,
    );
    assert_ne!(neg_zero, text);
    assert_eq!(
        Robot::from_toml_str(&neg_zero, "neg_zero")
            .unwrap()
            .config_hash(),
        base
    );
    // one value (the mass) or one name changes it
    let heavier = text.replace("mass_kg = 30.0", "mass_kg = 30.000000000000004");
    assert_ne!(
        Robot::from_toml_str(&heavier, "heavier")
            .unwrap()
            .config_hash(),
        base
    );
    let renamed = text.replacen("name = \"A1\"", "name = \"A1x\"", 1);
    assert_ne!(
        Robot::from_toml_str(&renamed, "renamed")
            .unwrap()
            .config_hash(),
        base
    );
}
