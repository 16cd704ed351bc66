//! Raw serde mirror of the TOML schema (documented in `configs/robots/README.md`).
//! `deny_unknown_fields` everywhere; no defaults for geometry or limits.
//! Converted into [`crate::Robot`] by `TryFrom<RawRobot>`.

use serde::Deserialize;

/// Top level of a robot description.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRobot {
    /// Robot name.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
    /// `planar_point_mass`, `planar_rigid_body`, `spatial_point_mass`, `spatial_rigid_body`.
    pub motion: String,
    /// Home pose, generalised coordinates (length = DOF).
    pub home_pose: Vec<f64>,
    /// Platform inertial data.
    pub platform: RawPlatform,
    /// Collision-free box.
    pub collision_box: RawBox,
    /// Cables, numbered from 0 in this order.
    pub cables: Vec<RawCable>,
    /// Named safe points.
    #[serde(default)]
    pub safe_points: Vec<RawSafePoint>,
}

/// `[platform]` table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPlatform {
    /// Platform mass, kg.
    pub mass_kg: f64,
    /// Gravity in world, m/s^2 (2 entries planar, 3 spatial).
    pub gravity_in_world_m_s2: Vec<f64>,
    /// Planar rigid body only: inertia about z through the centre of mass, kg m^2.
    #[serde(default)]
    pub inertia_zz_kg_m2: Option<f64>,
    /// Spatial rigid body only: 3x3 inertia about the centre of mass in the platform frame.
    #[serde(default)]
    pub inertia_in_platform_kg_m2: Option<Vec<Vec<f64>>>,
}

/// `[collision_box]` table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBox {
    /// Minimum corner in world, m.
    pub min_corner_in_world_m: Vec<f64>,
    /// Maximum corner in world, m.
    pub max_corner_in_world_m: Vec<f64>,
}

/// One `[[cables]]` entry. The winch keys are required for `kind = "winch"` (the default)
/// and not allowed for `kind = "counterweight"` (checked with the field path in validation).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCable {
    /// Optional label.
    #[serde(default)]
    pub name: Option<String>,
    /// `"winch"` (default) or `"counterweight"`.
    #[serde(default)]
    pub kind: Option<String>,
    /// Counterweight only: the hanging mass, kg.
    #[serde(default)]
    pub counterweight_mass_kg: Option<f64>,
    /// Anchor (pulley exit point) in world, m.
    pub anchor_in_world_m: Vec<f64>,
    /// Attachment point in the platform frame, m.
    pub attachment_in_platform_m: Vec<f64>,
    /// Minimum admissible tension, N (winch).
    #[serde(default)]
    pub tension_min_n: Option<f64>,
    /// Maximum admissible tension, N (winch).
    #[serde(default)]
    pub tension_max_n: Option<f64>,
    /// Winch drum radius, m.
    #[serde(default)]
    pub drum_radius_m: Option<f64>,
    /// Winch rotational inertia (motor + drum), kg m^2.
    #[serde(default)]
    pub winch_inertia_kg_m2: Option<f64>,
    /// Winch viscous damping, N m s/rad.
    #[serde(default)]
    pub winch_damping_nm_s_per_rad: Option<f64>,
    /// Encoder resolution, counts per drum revolution.
    #[serde(default)]
    pub encoder_counts_per_rev: Option<i64>,
    /// Axial stiffness E*A of the cable, N.
    pub axial_stiffness_n: f64,
    /// Axial damping per unit strain rate, N s.
    pub axial_damping_n_s: f64,
}

/// One `[[safe_points]]` entry.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSafePoint {
    /// Unique name.
    pub name: String,
    /// Position in world, m.
    pub position_in_world_m: Vec<f64>,
}
