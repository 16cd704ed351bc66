//! Structure matrix adapter (thesis 2.1, 4.3): unit vectors `u_i` from the
//! platform attachment to the anchor and moment rows `b_i x u_i`, computed into
//! fixed-size buffers for any motion type. Allocation-free.
//!
//! (`cdpr-model` provides the same quantities; this small copy keeps the
//! planner's per-cycle path self-contained on fixed arrays.)

use crate::{MAX_CABLES, MAX_DOF};
use cdpr_model::{MotionType, Robot};

/// Fixed geometry of a robot needed by the planner (copied at construction).
#[derive(Debug, Clone)]
pub struct Geometry {
    /// Motion type.
    pub motion: MotionType,
    /// Degrees of freedom.
    pub dof: usize,
    /// Number of cables.
    pub m: usize,
    /// Anchors in world (m).
    pub anchor_in_world: [[f64; 3]; MAX_CABLES],
    /// Attachments in platform (m).
    pub attachment_in_platform: [[f64; 3]; MAX_CABLES],
    /// Platform mass (kg).
    pub mass_kg: f64,
    /// Inertia about the centre of mass, platform frame (kg m^2).
    pub inertia_kg_m2: [[f64; 3]; 3],
    /// Gravity in world (m/s^2).
    pub gravity_m_s2: [f64; 3],
}

impl Geometry {
    /// Copies the geometry of `robot`.
    #[must_use]
    pub fn from_robot(robot: &Robot) -> Self {
        let mut anchor = [[0.0; 3]; MAX_CABLES];
        let mut att = [[0.0; 3]; MAX_CABLES];
        for (i, c) in robot.cables().iter().enumerate().take(MAX_CABLES) {
            anchor[i] = [
                c.anchor_in_world.x,
                c.anchor_in_world.y,
                c.anchor_in_world.z,
            ];
            att[i] = [
                c.attachment_in_platform.x,
                c.attachment_in_platform.y,
                c.attachment_in_platform.z,
            ];
        }
        let inn = robot.inertia_in_platform_kg_m2();
        let g = robot.gravity_in_world_m_s2();
        Self {
            motion: robot.motion(),
            dof: robot.dof(),
            m: robot.n_cables().min(MAX_CABLES),
            anchor_in_world: anchor,
            attachment_in_platform: att,
            mass_kg: robot.mass_kg(),
            inertia_kg_m2: [
                [inn[(0, 0)], inn[(0, 1)], inn[(0, 2)]],
                [inn[(1, 0)], inn[(1, 1)], inn[(1, 2)]],
                [inn[(2, 0)], inn[(2, 1)], inn[(2, 2)]],
            ],
            gravity_m_s2: [g.x, g.y, g.z],
        }
    }

    /// Position of the reference point (world, m), padded to 3-D.
    #[must_use]
    pub fn position(&self, pose: &[f64]) -> [f64; 3] {
        match self.motion {
            MotionType::PlanarPointMass | MotionType::PlanarRigidBody => [pose[0], pose[1], 0.0],
            _ => [pose[0], pose[1], pose[2]],
        }
    }

    /// Number of force (translational) components: 2 planar, 3 spatial.
    #[must_use]
    pub fn n_force(&self) -> usize {
        if self.motion.is_planar() { 2 } else { 3 }
    }

    /// Rotation matrix of the platform (identity for point masses).
    #[must_use]
    pub fn rotation(&self, pose: &[f64]) -> [[f64; 3]; 3] {
        match self.motion {
            MotionType::PlanarRigidBody => {
                let (s, c) = pose[2].sin_cos();
                [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
            }
            MotionType::SpatialRigidBody => rotvec_to_matrix([pose[3], pose[4], pose[5]]),
            _ => [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        }
    }

    /// Writes the structure matrix (`dof` rows x `m` columns, row-major) and the
    /// external wrench (gravity, `dof` entries) for `pose`. Returns `false` when
    /// an attachment coincides with its anchor.
    pub fn structure(
        &self,
        pose: &[f64],
        s: &mut [[f64; MAX_CABLES]; MAX_DOF],
        w_ext: &mut [f64; MAX_DOF],
    ) -> bool {
        let p = self.position(pose);
        let rot = self.rotation(pose);
        for i in 0..self.m {
            let b = mat_vec(&rot, &self.attachment_in_platform[i]);
            let d = [
                self.anchor_in_world[i][0] - p[0] - b[0],
                self.anchor_in_world[i][1] - p[1] - b[1],
                self.anchor_in_world[i][2] - p[2] - b[2],
            ];
            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            if l.is_nan() || l <= 1e-12 {
                return false;
            }
            let u = [d[0] / l, d[1] / l, d[2] / l];
            match self.motion {
                MotionType::PlanarPointMass => {
                    s[0][i] = u[0];
                    s[1][i] = u[1];
                }
                MotionType::PlanarRigidBody => {
                    s[0][i] = u[0];
                    s[1][i] = u[1];
                    s[2][i] = b[0] * u[1] - b[1] * u[0];
                }
                MotionType::SpatialPointMass => {
                    s[0][i] = u[0];
                    s[1][i] = u[1];
                    s[2][i] = u[2];
                }
                MotionType::SpatialRigidBody => {
                    s[0][i] = u[0];
                    s[1][i] = u[1];
                    s[2][i] = u[2];
                    s[3][i] = b[1] * u[2] - b[2] * u[1];
                    s[4][i] = b[2] * u[0] - b[0] * u[2];
                    s[5][i] = b[0] * u[1] - b[1] * u[0];
                }
                _ => return false,
            }
        }
        *w_ext = [0.0; MAX_DOF];
        let g = self.gravity_m_s2;
        for k in 0..self.n_force() {
            w_ext[k] = self.mass_kg * g[k];
        }
        true
    }
}

/// Rodrigues' formula: rotation vector (axis * angle, rad) to a rotation matrix.
#[must_use]
pub fn rotvec_to_matrix(r: [f64; 3]) -> [[f64; 3]; 3] {
    let th = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    if th < 1e-12 {
        return [[1.0, -r[2], r[1]], [r[2], 1.0, -r[0]], [-r[1], r[0], 1.0]];
    }
    let k = [r[0] / th, r[1] / th, r[2] / th];
    let (s, c) = th.sin_cos();
    let v = 1.0 - c;
    [
        [
            c + k[0] * k[0] * v,
            k[0] * k[1] * v - k[2] * s,
            k[0] * k[2] * v + k[1] * s,
        ],
        [
            k[1] * k[0] * v + k[2] * s,
            c + k[1] * k[1] * v,
            k[1] * k[2] * v - k[0] * s,
        ],
        [
            k[2] * k[0] * v - k[1] * s,
            k[2] * k[1] * v + k[0] * s,
            c + k[2] * k[2] * v,
        ],
    ]
}

fn mat_vec(m: &[[f64; 3]; 3], v: &[f64; 3]) -> [f64; 3] {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}
