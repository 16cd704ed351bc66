//! `TryFrom<RawRobot> for Robot`: every physical invariant, each failing with
//! the field path it concerns.

use super::raw::{RawCable, RawRobot};
use crate::MAX_CABLES;
use crate::error::ConfigError;
use crate::robot::{Cable, CableKind, CollisionBox, MotionType, NamedPoint, Robot};
use nalgebra::{Matrix3, Vector3};

/// Anchors closer than this (m) count as coincident.
const ANCHOR_EPS_M: f64 = 1e-9;

fn finite(path: &str, v: f64) -> Result<f64, ConfigError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ConfigError::NonFinite {
            path: path.to_owned(),
        })
    }
}

fn positive(path: String, v: f64) -> Result<f64, ConfigError> {
    finite(&path, v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(ConfigError::OutOfRange {
            path,
            rule: "must be > 0",
        })
    }
}

fn non_negative(path: String, v: f64) -> Result<f64, ConfigError> {
    finite(&path, v)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(ConfigError::OutOfRange {
            path,
            rule: "must be >= 0",
        })
    }
}

/// Vector of `dim` finite entries, padded with zeros to 3.
fn point(path: String, v: &[f64], dim: usize) -> Result<Vector3<f64>, ConfigError> {
    if v.len() != dim {
        return Err(ConfigError::WrongLength {
            path,
            expected: dim,
            found: v.len(),
        });
    }
    let mut out = Vector3::zeros();
    for (i, x) in v.iter().enumerate() {
        out[i] = finite(&format!("{path}[{i}]"), *x)?;
    }
    Ok(out)
}

/// A winch key of a `[[cables]]` entry: required for a winch (`MissingField`).
fn winch_key<T: Copy>(i: usize, key: &str, v: Option<T>) -> Result<T, ConfigError> {
    v.ok_or_else(|| ConfigError::MissingField {
        path: format!("cables[{i}].{key}"),
    })
}

fn cable(
    i: usize,
    c: &RawCable,
    dim: usize,
    rigid: bool,
    gravity_m_s2: f64,
) -> Result<Cable, ConfigError> {
    let p = |k: &str| format!("cables[{i}].{k}");
    let anchor = point(p("anchor_in_world_m"), &c.anchor_in_world_m, dim)?;
    let attach = point(
        p("attachment_in_platform_m"),
        &c.attachment_in_platform_m,
        dim,
    )?;
    if !rigid && attach.norm() > 0.0 {
        return Err(ConfigError::OutOfRange {
            path: p("attachment_in_platform_m"),
            rule: "must be zero for a point mass",
        });
    }
    let name = c.name.clone().unwrap_or_else(|| format!("cable{i}"));
    let axial_stiffness_n = positive(p("axial_stiffness_n"), c.axial_stiffness_n)?;
    let axial_damping_n_s = non_negative(p("axial_damping_n_s"), c.axial_damping_n_s)?;
    match c.kind.as_deref() {
        None | Some("winch") => {
            if c.counterweight_mass_kg.is_some() {
                return Err(ConfigError::UnknownField {
                    path: p("counterweight_mass_kg"),
                });
            }
        }
        Some("counterweight") => {
            // no winch, no encoder, no tension limits: the tension is m3 |g|
            let winch_keys = [
                ("tension_min_n", c.tension_min_n.is_some()),
                ("tension_max_n", c.tension_max_n.is_some()),
                ("drum_radius_m", c.drum_radius_m.is_some()),
                ("winch_inertia_kg_m2", c.winch_inertia_kg_m2.is_some()),
                (
                    "winch_damping_nm_s_per_rad",
                    c.winch_damping_nm_s_per_rad.is_some(),
                ),
                ("encoder_counts_per_rev", c.encoder_counts_per_rev.is_some()),
            ];
            if let Some((k, _)) = winch_keys.iter().find(|(_, set)| *set) {
                return Err(ConfigError::UnknownField { path: p(k) });
            }
            let mass_kg = positive(
                p("counterweight_mass_kg"),
                winch_key(i, "counterweight_mass_kg", c.counterweight_mass_kg)?,
            )?;
            if gravity_m_s2.is_nan() || gravity_m_s2 <= 0.0 {
                return Err(ConfigError::OutOfRange {
                    path: p("kind"),
                    rule: "a counterweight needs gravity (platform.gravity_in_world_m_s2 != 0)",
                });
            }
            let t = mass_kg * gravity_m_s2;
            if !(t.is_finite() && t > 0.0) {
                return Err(ConfigError::OutOfRange {
                    path: p("counterweight_mass_kg"),
                    rule: "the tension m3 |g| must be finite and > 0",
                });
            }
            return Ok(Cable {
                kind: CableKind::Counterweight { mass_kg },
                name,
                anchor_in_world: anchor,
                attachment_in_platform: attach,
                tension_min_n: t,
                tension_max_n: t,
                drum_radius_m: 1.0,
                winch_inertia_kg_m2: mass_kg,
                winch_damping_nm_s_per_rad: 0.0,
                encoder_counts_per_rev: 0,
                axial_stiffness_n,
                axial_damping_n_s,
            });
        }
        Some(_) => {
            return Err(ConfigError::OutOfRange {
                path: p("kind"),
                rule: "must be \"winch\" or \"counterweight\"",
            });
        }
    }
    let tmin = non_negative(
        p("tension_min_n"),
        winch_key(i, "tension_min_n", c.tension_min_n)?,
    )?;
    let tmax = positive(
        p("tension_max_n"),
        winch_key(i, "tension_max_n", c.tension_max_n)?,
    )?;
    if tmin >= tmax {
        return Err(ConfigError::TensionLimits {
            path: p("tension_max_n"),
            min_n: tmin,
            max_n: tmax,
        });
    }
    let counts = u32::try_from(winch_key(
        i,
        "encoder_counts_per_rev",
        c.encoder_counts_per_rev,
    )?)
    .ok()
    .filter(|n| *n > 0)
    .ok_or(ConfigError::OutOfRange {
        path: p("encoder_counts_per_rev"),
        rule: "must be an integer in 1..=4294967295",
    })?;
    Ok(Cable {
        kind: CableKind::Winch,
        name,
        anchor_in_world: anchor,
        attachment_in_platform: attach,
        tension_min_n: tmin,
        tension_max_n: tmax,
        drum_radius_m: positive(
            p("drum_radius_m"),
            winch_key(i, "drum_radius_m", c.drum_radius_m)?,
        )?,
        winch_inertia_kg_m2: positive(
            p("winch_inertia_kg_m2"),
            winch_key(i, "winch_inertia_kg_m2", c.winch_inertia_kg_m2)?,
        )?,
        winch_damping_nm_s_per_rad: non_negative(
            p("winch_damping_nm_s_per_rad"),
            winch_key(
                i,
                "winch_damping_nm_s_per_rad",
                c.winch_damping_nm_s_per_rad,
            )?,
        )?,
        encoder_counts_per_rev: counts,
        axial_stiffness_n,
        axial_damping_n_s,
    })
}

fn inertia(raw: &RawRobot, motion: MotionType) -> Result<Matrix3<f64>, ConfigError> {
    let zz = &raw.platform.inertia_zz_kg_m2;
    let full = &raw.platform.inertia_in_platform_kg_m2;
    let not_allowed = |k: &str| ConfigError::UnknownField {
        path: format!("platform.{k}"),
    };
    let missing = |k: &str| ConfigError::MissingField {
        path: format!("platform.{k}"),
    };
    match motion {
        MotionType::PlanarPointMass | MotionType::SpatialPointMass => {
            if zz.is_some() {
                return Err(not_allowed("inertia_zz_kg_m2"));
            }
            if full.is_some() {
                return Err(not_allowed("inertia_in_platform_kg_m2"));
            }
            Ok(Matrix3::zeros())
        }
        MotionType::PlanarRigidBody => {
            if full.is_some() {
                return Err(not_allowed("inertia_in_platform_kg_m2"));
            }
            let v = zz.ok_or_else(|| missing("inertia_zz_kg_m2"))?;
            finite("platform.inertia_zz_kg_m2", v)?;
            if v <= 0.0 {
                return Err(ConfigError::InertiaNotPositiveDefinite {
                    path: "platform.inertia_zz_kg_m2".into(),
                });
            }
            Ok(Matrix3::from_diagonal(&Vector3::new(0.0, 0.0, v)))
        }
        MotionType::SpatialRigidBody => {
            if zz.is_some() {
                return Err(not_allowed("inertia_zz_kg_m2"));
            }
            let rows = full
                .as_ref()
                .ok_or_else(|| missing("inertia_in_platform_kg_m2"))?;
            let path = "platform.inertia_in_platform_kg_m2";
            if rows.len() != 3 {
                return Err(ConfigError::WrongLength {
                    path: path.into(),
                    expected: 3,
                    found: rows.len(),
                });
            }
            let mut m = Matrix3::zeros();
            for (i, row) in rows.iter().enumerate() {
                let r = point(format!("{path}[{i}]"), row, 3)?;
                for j in 0..3 {
                    m[(i, j)] = r[j];
                }
            }
            let sym = (m - m.transpose()).abs().max() <= 1e-12 * m.abs().max().max(1.0);
            if !sym || m.cholesky().is_none() {
                return Err(ConfigError::InertiaNotPositiveDefinite { path: path.into() });
            }
            Ok(m)
        }
    }
}

impl TryFrom<RawRobot> for Robot {
    type Error = ConfigError;

    fn try_from(raw: RawRobot) -> Result<Self, ConfigError> {
        let motion =
            MotionType::from_name(&raw.motion).ok_or_else(|| ConfigError::UnknownMotion {
                path: "motion".into(),
                found: raw.motion.clone(),
            })?;
        let dim = motion.point_dim();
        let dof = motion.dof();
        let mass_kg = positive("platform.mass_kg".into(), raw.platform.mass_kg)?;
        let gravity = point(
            "platform.gravity_in_world_m_s2".into(),
            &raw.platform.gravity_in_world_m_s2,
            dim,
        )?;
        let inertia = inertia(&raw, motion)?;
        let n = raw.cables.len();
        if n < dof || n > MAX_CABLES {
            return Err(ConfigError::CableCount {
                path: "cables".into(),
                found: n,
                min: dof,
                max: MAX_CABLES,
            });
        }
        let mut cables = Vec::with_capacity(n);
        for (i, c) in raw.cables.iter().enumerate() {
            let c = cable(i, c, dim, motion.is_rigid(), gravity.norm())?;
            for (j, prev) in cables.iter().enumerate() {
                let prev: &Cable = prev;
                if (prev.anchor_in_world - c.anchor_in_world).norm() < ANCHOR_EPS_M {
                    return Err(ConfigError::CoincidentAnchors {
                        path: format!("cables[{i}].anchor_in_world_m"),
                        other: j,
                    });
                }
            }
            cables.push(c);
        }
        let bmin = point(
            "collision_box.min_corner_in_world_m".into(),
            &raw.collision_box.min_corner_in_world_m,
            dim,
        )?;
        let bmax = point(
            "collision_box.max_corner_in_world_m".into(),
            &raw.collision_box.max_corner_in_world_m,
            dim,
        )?;
        for axis in 0..dim {
            if bmin[axis] >= bmax[axis] {
                return Err(ConfigError::EmptyBox {
                    path: "collision_box.max_corner_in_world_m".into(),
                    axis,
                });
            }
        }
        let collision_box = CollisionBox {
            min_in_world: bmin,
            max_in_world: bmax,
        };
        let mut safe_points: Vec<NamedPoint> = Vec::with_capacity(raw.safe_points.len());
        for (i, sp) in raw.safe_points.iter().enumerate() {
            let path = format!("safe_points[{i}].position_in_world_m");
            let p = point(path.clone(), &sp.position_in_world_m, dim)?;
            if !collision_box.contains(p.as_slice()) {
                return Err(ConfigError::OutsideBox { path });
            }
            if safe_points.iter().any(|q| q.name == sp.name) {
                return Err(ConfigError::DuplicateName {
                    path: format!("safe_points[{i}].name"),
                });
            }
            safe_points.push(NamedPoint {
                name: sp.name.clone(),
                position_in_world: p,
            });
        }
        if raw.home_pose.len() != dof {
            return Err(ConfigError::WrongLength {
                path: "home_pose".into(),
                expected: dof,
                found: raw.home_pose.len(),
            });
        }
        for (i, v) in raw.home_pose.iter().enumerate() {
            finite(&format!("home_pose[{i}]"), *v)?;
        }
        if !collision_box.contains(&raw.home_pose[..dim]) {
            return Err(ConfigError::OutsideBox {
                path: "home_pose".into(),
            });
        }
        let mut robot = Robot {
            name: raw.name.clone(),
            description: raw.description.clone().unwrap_or_default(),
            motion,
            mass_kg,
            inertia,
            gravity,
            cables,
            collision_box,
            safe_points,
            home_pose: raw.home_pose.clone(),
            hash: 0,
        };
        robot.hash = robot.compute_hash();
        Ok(robot)
    }
}
