//! The robot model of the planner: cdpr-model's kinematics kernel
//! ([`Kinematics`]: IK, unit vectors, structure matrix `S` of (2.8)) and its
//! external wrench ([`Dynamics::bias_wrench`] at zero twist: `w_ext = [m g; 0]`).
//! Allocation-free after [`Model::new`].

use crate::MAX_DOF;
use cdpr_model::dynamics::Dynamics;
use cdpr_model::kinematics::{IkStatus, Kinematics};
use cdpr_model::{MotionType, Robot};
use nalgebra::{DMatrixView, Matrix3, Vector3};

/// IK state of one robot plus its constant external wrench.
#[derive(Debug, Clone)]
pub(crate) struct Model {
    ik: Kinematics,
    /// External wrench `[m g; 0]` (N, N m; world), `dof` entries used.
    w_ext: [f64; MAX_DOF],
    /// Platform mass (kg).
    mass_kg: f64,
    /// Inertia about the centre of mass in the platform frame (kg m^2).
    inertia_in_platform_kg_m2: Matrix3<f64>,
}

impl Model {
    /// Model of `robot` (allocates nothing after this).
    pub(crate) fn new(robot: &Robot) -> Self {
        let dof = robot.dof();
        let mut w_ext = [0.0; MAX_DOF];
        // bias_wrench = w_ext - c(xi) with c(0) = 0; pose independent at zero twist
        Dynamics::new(robot).bias_wrench(&[0.0; MAX_DOF][..dof], &mut w_ext[..dof]);
        Self {
            ik: Kinematics::new(robot),
            w_ext,
            mass_kg: robot.mass_kg(),
            inertia_in_platform_kg_m2: robot.inertia_in_platform_kg_m2(),
        }
    }

    /// IK and `S` at `pose` (length `dof`). `false` when the pose is not
    /// finite or an attachment coincides with its anchor (undefined `u_i`).
    pub(crate) fn update(&mut self, pose: &[f64]) -> bool {
        let Some(x) = pose.get(..self.dof()) else {
            return false;
        };
        matches!(self.ik.update(x), Ok(IkStatus::Regular))
    }

    /// Motion type.
    pub(crate) fn motion(&self) -> MotionType {
        self.ik.motion()
    }
    /// Degrees of freedom.
    pub(crate) fn dof(&self) -> usize {
        self.ik.dof()
    }
    /// Number of cables.
    pub(crate) fn m(&self) -> usize {
        self.ik.n_cables()
    }
    /// Number of force components: 2 planar, 3 spatial.
    pub(crate) fn n_force(&self) -> usize {
        self.motion().point_dim()
    }
    /// Platform mass (kg).
    pub(crate) fn mass_kg(&self) -> f64 {
        self.mass_kg
    }
    /// Inertia about the centre of mass, platform frame (kg m^2).
    pub(crate) fn inertia_in_platform_kg_m2(&self) -> &Matrix3<f64> {
        &self.inertia_in_platform_kg_m2
    }
    /// Rotation platform -> world at the last [`Self::update`].
    pub(crate) fn rotation(&self) -> &Matrix3<f64> {
        self.ik.rotation()
    }
    /// Entry `S[r][i]` (row `r` = DOF, column `i` = cable) at the last update.
    pub(crate) fn s(&self, r: usize, i: usize) -> f64 {
        self.ik.structure_slice()[i * self.dof() + r]
    }
    /// Column `i` of `S` (`dof` entries) at the last update.
    pub(crate) fn column(&self, i: usize) -> &[f64] {
        self.ik.structure_column(i)
    }
    /// `S` (dof x m) at the last update.
    pub(crate) fn structure_matrix(&self) -> DMatrixView<'_, f64> {
        self.ik.structure_matrix()
    }
    /// External wrench `[m g; 0]` (`dof` entries).
    pub(crate) fn w_ext(&self) -> &[f64] {
        &self.w_ext[..self.dof()]
    }
}

/// Position of the reference point of `pose` (world, m; `z = 0` planar).
pub(crate) fn position_in_world(motion: MotionType, pose: &[f64]) -> Vector3<f64> {
    if motion.is_planar() {
        Vector3::new(pose[0], pose[1], 0.0)
    } else {
        Vector3::new(pose[0], pose[1], pose[2])
    }
}
