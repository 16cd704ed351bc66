//! Structural pre-check of a robot description: walks the untyped TOML tree
//! against a static schema, so missing keys, unknown keys and wrong types are
//! reported with their exact field path (`cables[2].tension_max_n`) before the
//! typed serde parse (which uses `deny_unknown_fields` as a second line).

use crate::error::ConfigError;
use toml::{Table, Value};

/// Kind of value a key must hold.
#[derive(Clone, Copy)]
pub(crate) enum Kind {
    Str,
    Num,
    Int,
    NumArray,
    NumMatrix,
    Table(&'static [Key]),
    TableArray(&'static [Key]),
}

/// One key of a table in the schema.
pub(crate) struct Key {
    pub name: &'static str,
    pub kind: Kind,
    pub required: bool,
}

const fn req(name: &'static str, kind: Kind) -> Key {
    Key {
        name,
        kind,
        required: true,
    }
}
const fn opt(name: &'static str, kind: Kind) -> Key {
    Key {
        name,
        kind,
        required: false,
    }
}

const PLATFORM: &[Key] = &[
    req("mass_kg", Kind::Num),
    req("gravity_in_world_m_s2", Kind::NumArray),
    opt("inertia_zz_kg_m2", Kind::Num),
    opt("inertia_in_platform_kg_m2", Kind::NumMatrix),
];
const BOX: &[Key] = &[
    req("min_corner_in_world_m", Kind::NumArray),
    req("max_corner_in_world_m", Kind::NumArray),
];
/// The winch keys are optional here: required for winch cables and refused for counterweight
/// cables by the validation (`config::validate`), with the same field paths.
const CABLE: &[Key] = &[
    opt("name", Kind::Str),
    opt("kind", Kind::Str),
    opt("counterweight_mass_kg", Kind::Num),
    req("anchor_in_world_m", Kind::NumArray),
    req("attachment_in_platform_m", Kind::NumArray),
    opt("tension_min_n", Kind::Num),
    opt("tension_max_n", Kind::Num),
    opt("drum_radius_m", Kind::Num),
    opt("winch_inertia_kg_m2", Kind::Num),
    opt("winch_damping_nm_s_per_rad", Kind::Num),
    opt("encoder_counts_per_rev", Kind::Int),
    req("axial_stiffness_n", Kind::Num),
    req("axial_damping_n_s", Kind::Num),
];
const SAFE_POINT: &[Key] = &[
    req("name", Kind::Str),
    req("position_in_world_m", Kind::NumArray),
];
/// Top-level schema of a robot description.
pub(crate) const ROOT: &[Key] = &[
    req("name", Kind::Str),
    opt("description", Kind::Str),
    req("motion", Kind::Str),
    req("home_pose", Kind::NumArray),
    req("platform", Kind::Table(PLATFORM)),
    req("collision_box", Kind::Table(BOX)),
    req("cables", Kind::TableArray(CABLE)),
    opt("safe_points", Kind::TableArray(SAFE_POINT)),
];

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_owned()
    } else {
        format!("{prefix}.{key}")
    }
}

fn is_num(v: &Value) -> bool {
    matches!(v, Value::Float(_) | Value::Integer(_))
}

fn wrong(path: String, expected: &'static str) -> ConfigError {
    ConfigError::WrongType { path, expected }
}

fn check_value(path: String, kind: Kind, v: &Value) -> Result<(), ConfigError> {
    match kind {
        Kind::Str => v
            .as_str()
            .map(|_| ())
            .ok_or_else(|| wrong(path, "a string")),
        Kind::Num => {
            if is_num(v) {
                Ok(())
            } else {
                Err(wrong(path, "a number"))
            }
        }
        Kind::Int => v
            .as_integer()
            .map(|_| ())
            .ok_or_else(|| wrong(path, "an integer")),
        Kind::NumArray => {
            let arr = v
                .as_array()
                .ok_or_else(|| wrong(path.clone(), "an array of numbers"))?;
            for (i, e) in arr.iter().enumerate() {
                if !is_num(e) {
                    return Err(wrong(format!("{path}[{i}]"), "a number"));
                }
            }
            Ok(())
        }
        Kind::NumMatrix => {
            let rows = v
                .as_array()
                .ok_or_else(|| wrong(path.clone(), "an array of arrays of numbers"))?;
            for (i, row) in rows.iter().enumerate() {
                check_value(format!("{path}[{i}]"), Kind::NumArray, row)?;
            }
            Ok(())
        }
        Kind::Table(keys) => {
            let t = v.as_table().ok_or_else(|| wrong(path.clone(), "a table"))?;
            check_table(&path, keys, t)
        }
        Kind::TableArray(keys) => {
            let arr = v
                .as_array()
                .ok_or_else(|| wrong(path.clone(), "an array of tables"))?;
            for (i, e) in arr.iter().enumerate() {
                let p = format!("{path}[{i}]");
                let t = e.as_table().ok_or_else(|| wrong(p.clone(), "a table"))?;
                check_table(&p, keys, t)?;
            }
            Ok(())
        }
    }
}

/// Check one table against its schema (recursively).
pub(crate) fn check_table(prefix: &str, keys: &[Key], t: &Table) -> Result<(), ConfigError> {
    for k in t.keys() {
        if !keys.iter().any(|s| s.name == k) {
            return Err(ConfigError::UnknownField {
                path: join(prefix, k),
            });
        }
    }
    for key in keys {
        match t.get(key.name) {
            None if key.required => {
                return Err(ConfigError::MissingField {
                    path: join(prefix, key.name),
                });
            }
            None => {}
            Some(v) => check_value(join(prefix, key.name), key.kind, v)?,
        }
    }
    Ok(())
}
