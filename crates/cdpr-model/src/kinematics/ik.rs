//! Inverse kinematics (thesis 2.1, 2.8, 6.1-6.4): cable vectors, lengths,
//! unit vectors and the structure matrix S, into a preallocated buffer.

use crate::error::{ModelError, check_slice};
use crate::robot::{MotionType, Robot};
use crate::rotation::rotation_of_pose;
use crate::{MAX_CABLES, MAX_DOF};
use nalgebra::{DMatrixView, Matrix3, Vector3};

/// Lengths below this (m) make a cable direction undefined.
pub const MIN_LENGTH_M: f64 = 1e-9;

/// Outcome of an IK evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum IkStatus {
    /// All cable lengths are positive; all unit vectors are defined.
    Regular,
    /// The attachment of this cable coincides with its anchor: its unit vector
    /// (and S column) is set to zero.
    ZeroLength {
        /// Cable index.
        cable: usize,
    },
}

/// Preallocated inverse-kinematics state of one robot at one pose.
///
/// `update` is real-time safe: no allocation, no panic, fixed capacity
/// ([`MAX_CABLES`], [`MAX_DOF`]).
#[derive(Debug, Clone)]
pub struct Kinematics {
    motion: MotionType,
    m: usize,
    anchors: [Vector3<f64>; MAX_CABLES],
    attach_p: [Vector3<f64>; MAX_CABLES],
    pub(crate) pose: [f64; MAX_DOF],
    pub(crate) rot: Matrix3<f64>,
    pub(crate) lever: [Vector3<f64>; MAX_CABLES],
    pub(crate) cable_vec: [Vector3<f64>; MAX_CABLES],
    pub(crate) lengths: [f64; MAX_CABLES],
    pub(crate) unit: [Vector3<f64>; MAX_CABLES],
    s: [f64; MAX_DOF * MAX_CABLES],
}

impl Kinematics {
    /// Allocate the buffer for `robot` (evaluated at its home pose).
    pub fn new(robot: &Robot) -> Self {
        let mut anchors = [Vector3::zeros(); MAX_CABLES];
        let mut attach_p = [Vector3::zeros(); MAX_CABLES];
        for (i, c) in robot.cables().iter().enumerate() {
            anchors[i] = c.anchor_in_world;
            attach_p[i] = c.attachment_in_platform;
        }
        let mut k = Self {
            motion: robot.motion(),
            m: robot.n_cables(),
            anchors,
            attach_p,
            pose: [0.0; MAX_DOF],
            rot: Matrix3::identity(),
            lever: [Vector3::zeros(); MAX_CABLES],
            cable_vec: [Vector3::zeros(); MAX_CABLES],
            lengths: [0.0; MAX_CABLES],
            unit: [Vector3::zeros(); MAX_CABLES],
            s: [0.0; MAX_DOF * MAX_CABLES],
        };
        // the home pose is validated finite and of the right length
        let _ = k.update(robot.home_pose());
        k
    }

    /// Evaluate IK at pose `x` (length DOF, see [`MotionType`]).
    /// Real-time safe (no allocation).
    pub fn update(&mut self, x: &[f64]) -> Result<IkStatus, ModelError> {
        let n = self.motion.dof();
        check_slice("x", x, n)?;
        self.pose[..n].copy_from_slice(x);
        Ok(self.update_unchecked())
    }

    pub(crate) fn update_unchecked(&mut self) -> IkStatus {
        let n = self.motion.dof();
        let x = &self.pose[..n];
        self.rot = rotation_of_pose(self.motion, x);
        let p = if self.motion.point_dim() == 2 {
            Vector3::new(x[0], x[1], 0.0)
        } else {
            Vector3::new(x[0], x[1], x[2])
        };
        let mut status = IkStatus::Regular;
        let rot = self.rot;
        let motion = self.motion;
        let rigid = motion.is_rigid();
        for i in 0..self.m {
            // point masses: the rotation is the identity (the product would be exact anyway)
            let rho = if rigid {
                rot * self.attach_p[i]
            } else {
                self.attach_p[i]
            };
            let s = self.anchors[i] - p - rho; // (2.1): s_i = a_i - x_G - r_i
            let l = s.norm();
            let u = if l > MIN_LENGTH_M {
                s * (1.0 / l)
            } else {
                if status == IkStatus::Regular {
                    status = IkStatus::ZeroLength { cable: i };
                }
                Vector3::zeros()
            };
            self.lever[i] = rho;
            self.cable_vec[i] = s;
            self.lengths[i] = l;
            self.unit[i] = u;
            // column i of S (2.8), stored contiguously (column-major dof x m)
            let c = i * n;
            match motion {
                MotionType::PlanarPointMass => {
                    self.s[c] = u.x;
                    self.s[c + 1] = u.y;
                }
                MotionType::PlanarRigidBody => {
                    self.s[c] = u.x;
                    self.s[c + 1] = u.y;
                    self.s[c + 2] = rho.x * u.y - rho.y * u.x;
                }
                MotionType::SpatialPointMass => {
                    self.s[c] = u.x;
                    self.s[c + 1] = u.y;
                    self.s[c + 2] = u.z;
                }
                MotionType::SpatialRigidBody => {
                    let mo = rho.cross(&u);
                    let col: &mut [f64; 6] = match (&mut self.s[c..c + 6]).try_into() {
                        Ok(col) => col,
                        Err(_) => continue, // unreachable: c + 6 <= MAX_DOF * MAX_CABLES
                    };
                    *col = [u.x, u.y, u.z, mo.x, mo.y, mo.z];
                }
            }
        }
        status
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
        self.m
    }
    /// Pose of the last update.
    pub fn pose(&self) -> &[f64] {
        &self.pose[..self.motion.dof()]
    }
    /// Rotation platform -> world of the last pose.
    pub fn rotation(&self) -> &Matrix3<f64> {
        &self.rot
    }
    /// Cable lengths L_i, m (2.1).
    pub fn lengths_m(&self) -> &[f64] {
        &self.lengths[..self.m]
    }
    /// Unit vectors u_i from the platform attachment towards the anchor, world (2.8).
    pub fn unit_vectors(&self) -> &[Vector3<f64>] {
        &self.unit[..self.m]
    }
    /// Cable vectors s_i = a_i - x_G - R b_i, world, m.
    pub fn cable_vectors_in_world(&self) -> &[Vector3<f64>] {
        &self.cable_vec[..self.m]
    }
    /// Lever arms r_i = R b_i from the centre of mass to the attachment, world, m.
    pub fn lever_arms_in_world(&self) -> &[Vector3<f64>] {
        &self.lever[..self.m]
    }
    /// Anchor points in world, m.
    pub fn anchors_in_world(&self) -> &[Vector3<f64>] {
        &self.anchors[..self.m]
    }
    /// Structure matrix S (dof x m, column-major, contiguous), thesis (2.8):
    /// column i = `[u_i; r_i x u_i]` (moment row only the z component for
    /// planar rigid bodies). Wrench of the cables = S tau.
    pub fn structure_matrix(&self) -> DMatrixView<'_, f64> {
        let n = self.motion.dof();
        DMatrixView::from_slice(&self.s[..n * self.m], n, self.m)
    }
    /// Column i of S (length dof).
    pub fn structure_column(&self, i: usize) -> &[f64] {
        let n = self.motion.dof();
        &self.s[i * n..(i + 1) * n]
    }
    /// Raw column-major storage of S (length dof * m).
    pub fn structure_slice(&self) -> &[f64] {
        &self.s[..self.motion.dof() * self.m]
    }

    /// Write the cable wrench `S tau` into `out` (length dof). Real-time safe.
    pub fn wrench_from_tensions(&self, tau: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        let n = self.motion.dof();
        check_slice("tau", tau, self.m)?;
        if out.len() != n {
            return Err(ModelError::SizeMismatch {
                input: "out",
                found: out.len(),
                required: n,
            });
        }
        out.fill(0.0);
        for (i, t) in tau.iter().enumerate() {
            for (o, s) in out.iter_mut().zip(self.structure_column(i)) {
                *o += s * t;
            }
        }
        Ok(())
    }
}
