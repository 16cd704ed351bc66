//! The validated, immutable robot description and its parts.

use crate::config::{RawRobot, schema};
use crate::error::ConfigError;
use nalgebra::{Matrix3, Vector3};
use std::path::Path;

/// Motion type of the platform, fixing the generalised coordinates `x`
/// and the twist (velocity) convention.
///
/// | variant | DOF | pose `x` | twist `xi` |
/// |---|---|---|---|
/// | `PlanarPointMass` | 2 | `[x, y]` m | `[vx, vy]` |
/// | `PlanarRigidBody` | 3 | `[x, y, phi]` (m, m, rad) | `[vx, vy, phi_dot]` |
/// | `SpatialPointMass` | 3 | `[x, y, z]` m | `[vx, vy, vz]` |
/// | `SpatialRigidBody` | 6 | `[x, y, z, rx, ry, rz]`, rotation vector (axis*angle, rad) | `[v; omega]`, omega = angular velocity in world, rad/s |
///
/// Planar robots move in the world x-y plane (z = 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum MotionType {
    /// Point mass in the x-y plane, 2 DOF.
    PlanarPointMass,
    /// Rigid body in the x-y plane (translation + rotation about z), 3 DOF.
    PlanarRigidBody,
    /// Point mass in space, 3 DOF.
    SpatialPointMass,
    /// Rigid body in space, 6 DOF.
    SpatialRigidBody,
}

impl MotionType {
    /// Number of degrees of freedom.
    pub const fn dof(self) -> usize {
        match self {
            Self::PlanarPointMass => 2,
            Self::PlanarRigidBody | Self::SpatialPointMass => 3,
            Self::SpatialRigidBody => 6,
        }
    }
    /// Number of coordinates of a point (2 planar, 3 spatial).
    pub const fn point_dim(self) -> usize {
        match self {
            Self::PlanarPointMass | Self::PlanarRigidBody => 2,
            Self::SpatialPointMass | Self::SpatialRigidBody => 3,
        }
    }
    /// True for rigid bodies (rotational DOF present).
    pub const fn is_rigid(self) -> bool {
        matches!(self, Self::PlanarRigidBody | Self::SpatialRigidBody)
    }
    /// True for planar robots.
    pub const fn is_planar(self) -> bool {
        matches!(self, Self::PlanarPointMass | Self::PlanarRigidBody)
    }
    /// The TOML spelling.
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::PlanarPointMass => "planar_point_mass",
            Self::PlanarRigidBody => "planar_rigid_body",
            Self::SpatialPointMass => "spatial_point_mass",
            Self::SpatialRigidBody => "spatial_rigid_body",
        }
    }
    /// Parse the TOML spelling.
    pub fn from_name(s: &str) -> Option<Self> {
        [
            Self::PlanarPointMass,
            Self::PlanarRigidBody,
            Self::SpatialPointMass,
            Self::SpatialRigidBody,
        ]
        .into_iter()
        .find(|m| m.as_str() == s)
    }
}

/// What holds a cable's far end (TOML key `kind`, default `"winch"`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum CableKind {
    /// A motorised winch with an encoder: the drive commands its torque and reports its angle.
    Winch,
    /// A constant-tension cable: a mass hanging over a free pulley at the anchor (the thesis
    /// prototype's third cable, ch. 7: `m3 = 0.513 kg` held up by an electromagnet whose release
    /// simulates the break). No winch, no encoder, no command: the drive reports no angle for
    /// it and its release (the electromagnet) detaches it. Its static tension is
    /// `mass_kg |g|` along the cable (direction following the cable, thesis 6.34-6.35); in
    /// motion the hanging mass rises by the cable's length change, so the tension is
    /// `mass_kg (|g| + L_dd)` (`cdpr_model::sim`). In the validated [`Cable`] it reads as a
    /// winch with a drum of radius 1 m, inertia `mass_kg` kg m^2 (the mass at r = 1 m), no
    /// damping, no encoder (`encoder_counts_per_rev = 0`) and both tension limits equal to
    /// `mass_kg |g|`: a known constant, never a decision variable.
    Counterweight {
        /// The hanging mass, kg (> 0).
        mass_kg: f64,
    },
}

impl CableKind {
    /// The TOML spelling.
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::Winch => "winch",
            Self::Counterweight { .. } => "counterweight",
        }
    }
}

/// One cable with its winch (or its counterweight, [`CableKind::Counterweight`]). Cables are
/// numbered from 0 in config order.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Cable {
    /// What holds the far end: a winch (default) or a counterweight.
    pub kind: CableKind,
    /// Label from the file (or `"cable<i>"`).
    pub name: String,
    /// Anchor A_i (pulley exit point) in world, m. z = 0 for planar robots.
    pub anchor_in_world: Vector3<f64>,
    /// Attachment B_i in the platform frame relative to the centre of mass, m (zero for point masses).
    pub attachment_in_platform: Vector3<f64>,
    /// Minimum admissible tension, N (>= 0).
    pub tension_min_n: f64,
    /// Maximum admissible tension, N.
    pub tension_max_n: f64,
    /// Winch drum radius r_i, m (thesis 2.2).
    pub drum_radius_m: f64,
    /// Winch inertia i_i (motor + drum + brake), kg m^2 (thesis 2.10, Table 4).
    pub winch_inertia_kg_m2: f64,
    /// Winch viscous damping c_i, N m s/rad (thesis 2.10, Table 4).
    pub winch_damping_nm_s_per_rad: f64,
    /// Encoder resolution, counts per drum revolution.
    pub encoder_counts_per_rev: u32,
    /// Axial stiffness E*A, N (elastic cable model of the simulator).
    pub axial_stiffness_n: f64,
    /// Axial damping per unit strain rate, N s (simulator).
    pub axial_damping_n_s: f64,
}

impl Cable {
    /// True for a constant-tension counterweight cable (no winch, no encoder, no command).
    pub fn is_counterweight(&self) -> bool {
        matches!(self.kind, CableKind::Counterweight { .. })
    }
    /// The constant tension of a counterweight cable at rest, `m3 |g|`, N (`gravity_m_s2` =
    /// `|g|`); `None` for a winch.
    pub fn counterweight_tension_n(&self, gravity_m_s2: f64) -> Option<f64> {
        match self.kind {
            CableKind::Counterweight { mass_kg } => Some(mass_kg * gravity_m_s2),
            CableKind::Winch => None,
        }
    }
}

/// Axis-aligned collision-free box in world (workspace bounds incl. the floor), m.
/// For planar robots the z bounds are 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CollisionBox {
    /// Minimum corner, m.
    pub min_in_world: Vector3<f64>,
    /// Maximum corner, m.
    pub max_in_world: Vector3<f64>,
}

impl CollisionBox {
    /// True when the first `dim` coordinates of `p` lie inside the closed box.
    pub fn contains(&self, p: &[f64]) -> bool {
        p.iter()
            .take(3)
            .enumerate()
            .all(|(k, v)| *v >= self.min_in_world[k] && *v <= self.max_in_world[k])
    }
    /// Centre of the box, m.
    pub fn center(&self) -> Vector3<f64> {
        (self.min_in_world + self.max_in_world) * 0.5
    }
}

/// A named point in world (safe points), m. z = 0 for planar robots.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedPoint {
    /// Unique name.
    pub name: String,
    /// Position in world, m.
    pub position_in_world: Vector3<f64>,
}

/// Validated, immutable robot description. Build with [`Robot::from_toml_path`]
/// or [`Robot::from_toml_str`] (or `Robot::try_from(RawRobot)`).
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    pub(crate) name: String,
    pub(crate) description: String,
    pub(crate) motion: MotionType,
    pub(crate) mass_kg: f64,
    pub(crate) inertia: Matrix3<f64>,
    pub(crate) gravity: Vector3<f64>,
    pub(crate) cables: Vec<Cable>,
    pub(crate) collision_box: CollisionBox,
    pub(crate) safe_points: Vec<NamedPoint>,
    pub(crate) home_pose: Vec<f64>,
    pub(crate) hash: u64,
}

impl Robot {
    /// Read and validate a robot description file.
    pub fn from_toml_path(path: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Parse and validate a robot description; `origin` labels the text in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let table: toml::Table =
            text.parse()
                .map_err(|e: toml::de::Error| ConfigError::Syntax {
                    origin: origin.to_owned(),
                    message: e.message().to_owned(),
                })?;
        schema::check_table("", schema::ROOT, &table)?;
        let raw: RawRobot = toml::from_str(text).map_err(|e| ConfigError::Syntax {
            origin: origin.to_owned(),
            message: e.message().to_owned(),
        })?;
        Self::try_from(raw)
    }

    /// Robot name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Free-text description.
    pub fn description(&self) -> &str {
        &self.description
    }
    /// Motion type.
    pub fn motion(&self) -> MotionType {
        self.motion
    }
    /// Degrees of freedom n.
    pub fn dof(&self) -> usize {
        self.motion.dof()
    }
    /// Number of cables m.
    pub fn n_cables(&self) -> usize {
        self.cables.len()
    }
    /// Platform mass, kg.
    pub fn mass_kg(&self) -> f64 {
        self.mass_kg
    }
    /// Platform inertia about the centre of mass in the platform frame, kg m^2.
    /// Zero for point masses; `diag(0, 0, Izz)` for planar rigid bodies.
    pub fn inertia_in_platform_kg_m2(&self) -> Matrix3<f64> {
        self.inertia
    }
    /// Gravity in world, m/s^2 (z = 0 for planar robots).
    pub fn gravity_in_world_m_s2(&self) -> Vector3<f64> {
        self.gravity
    }
    /// Cables in config order (numbered from 0).
    pub fn cables(&self) -> &[Cable] {
        &self.cables
    }
    /// Collision-free box.
    pub fn collision_box(&self) -> &CollisionBox {
        &self.collision_box
    }
    /// Named safe points.
    pub fn safe_points(&self) -> &[NamedPoint] {
        &self.safe_points
    }
    /// Home pose (length [`Robot::dof`]).
    pub fn home_pose(&self) -> &[f64] {
        &self.home_pose
    }
    /// Bit mask of the counterweight cables (bit i = cable i, [`CableKind::Counterweight`]);
    /// 0 for robots whose cables are all winches.
    pub fn counterweight_mask(&self) -> u16 {
        self.cables
            .iter()
            .enumerate()
            .take(16)
            .filter(|(_, c)| c.is_counterweight())
            .fold(0u16, |m, (i, _)| m | (1u16 << i))
    }
    /// Number of winch cables (those with an encoder and a command).
    pub fn n_winches(&self) -> usize {
        self.cables.iter().filter(|c| !c.is_counterweight()).count()
    }
    /// Stable 64-bit hash of the validated description: the first 8 bytes
    /// (little endian) of SHA-256 over a canonical binary serialisation.
    pub fn config_hash(&self) -> u64 {
        self.hash
    }

    /// Canonical serialisation used for [`Robot::config_hash`].
    pub(crate) fn compute_hash(&self) -> u64 {
        use sha2::{Digest, Sha256};
        let mut h = Sha256::new();
        let put_str = |h: &mut Sha256, s: &str| {
            h.update((s.len() as u64).to_le_bytes());
            h.update(s.as_bytes());
        };
        h.update(b"cdpr-model robot v1");
        put_str(&mut h, &self.name);
        put_str(&mut h, self.motion.as_str());
        let mut nums: Vec<f64> = vec![self.mass_kg];
        nums.extend(self.inertia.iter());
        nums.extend(self.gravity.iter());
        nums.extend(self.home_pose.iter());
        nums.extend(self.collision_box.min_in_world.iter());
        nums.extend(self.collision_box.max_in_world.iter());
        for c in &self.cables {
            nums.extend(c.anchor_in_world.iter());
            nums.extend(c.attachment_in_platform.iter());
            nums.extend([
                c.tension_min_n,
                c.tension_max_n,
                c.drum_radius_m,
                c.winch_inertia_kg_m2,
                c.winch_damping_nm_s_per_rad,
                f64::from(c.encoder_counts_per_rev),
                c.axial_stiffness_n,
                c.axial_damping_n_s,
            ]);
        }
        for p in &self.safe_points {
            nums.extend(p.position_in_world.iter());
        }
        h.update((self.cables.len() as u64).to_le_bytes());
        for v in nums {
            // canonical: +0.0 for -0.0
            let v = if v == 0.0 { 0.0 } else { v };
            h.update(v.to_le_bytes());
        }
        for c in &self.cables {
            put_str(&mut h, &c.name);
        }
        for p in &self.safe_points {
            put_str(&mut h, &p.name);
        }
        // counterweights only when present: robots of winches alone keep their hash
        if self.cables.iter().any(Cable::is_counterweight) {
            h.update(b"counterweights");
            for (i, c) in self.cables.iter().enumerate() {
                if let CableKind::Counterweight { mass_kg } = c.kind {
                    h.update((i as u64).to_le_bytes());
                    h.update(mass_kg.to_le_bytes());
                }
            }
        }
        let d = h.finalize();
        let mut b = [0u8; 8];
        b.copy_from_slice(&d[..8]);
        u64::from_le_bytes(b)
    }
}
