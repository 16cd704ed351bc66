//! Adapter from the validated `cdpr_model::Robot` to the core's fixed-capacity [`RobotParams`]
//! (point masses and rigid bodies). Runs once at start-up; allocates only in the error path.

use nalgebra::Vector3;

use cdpr_model::MotionType;

use crate::error::SupervisorError;
use crate::params::{CableParams, MAX_CABLES, RobotParams};

/// Copies a validated robot into [`RobotParams`]. The length at zero pulley angle `L_i0` is the
/// cable length at the robot's home pose (thesis 2.10: `beta_i = (L_i0 - L_i) / r_i`), the
/// convention shared with the drive (`docs/ipc.md`).
///
/// For rigid bodies `length_at_zero_angle_m` is still the length at the home pose (the
/// kernel's `Kernel::length_at_zero_angle_m` is the one the estimate uses).
///
/// # Errors
/// [`SupervisorError::InvalidParameter`] when the parameters are unusable.
pub fn params_from_robot(
    robot: &cdpr_model::Robot,
) -> Result<(RobotParams, Vec<[f64; 3]>), SupervisorError> {
    let motion = robot.motion();
    let planar = motion.is_planar();
    let home_pose = robot.home_pose();
    let pd = motion.point_dim();
    let mut home = Vector3::zeros();
    for (k, v) in home_pose.iter().take(pd).enumerate() {
        home[k] = *v;
    }
    let mut home_rotation_rad = [0.0; 3];
    match motion {
        MotionType::PlanarRigidBody => {
            home_rotation_rad[2] = home_pose.get(2).copied().unwrap_or(0.0)
        }
        MotionType::SpatialRigidBody => {
            for k in 0..3 {
                home_rotation_rad[k] = home_pose.get(3 + k).copied().unwrap_or(0.0);
            }
        }
        _ => {}
    }
    let rot = cdpr_model::rotation::rotation_of_pose(motion, home_pose);
    let mut cables = [CableParams::ZERO; MAX_CABLES];
    for (i, c) in robot.cables().iter().take(MAX_CABLES).enumerate() {
        let a = c.anchor_in_world - c.attachment_in_platform;
        let attach_home = home + rot * c.attachment_in_platform;
        let l0 = if motion.is_rigid() {
            (c.anchor_in_world - attach_home).norm()
        } else {
            (a - home).norm()
        };
        cables[i] = CableParams {
            anchor_eff_in_world_m: a.into(),
            anchor_in_world_m: c.anchor_in_world.into(),
            tension_min_n: c.tension_min_n,
            tension_max_n: c.tension_max_n,
            drum_radius_m: c.drum_radius_m,
            winch_inertia_kg_m2: c.winch_inertia_kg_m2,
            winch_damping_nm_s_per_rad: c.winch_damping_nm_s_per_rad,
            length_at_zero_angle_m: l0,
        };
    }
    let b = robot.collision_box();
    let p = RobotParams {
        planar,
        motion,
        home_rotation_rad,
        n_cables: robot.n_cables().min(MAX_CABLES),
        cables,
        mass_kg: robot.mass_kg(),
        gravity_in_world_m_s2: robot.gravity_in_world_m_s2().into(),
        box_min_in_world_m: b.min_in_world.into(),
        box_max_in_world_m: b.max_in_world.into(),
        config_hash: robot.config_hash(),
    };
    p.validate()?;
    let safe = robot
        .safe_points()
        .iter()
        .map(|s| s.position_in_world.into())
        .collect();
    Ok((p, safe))
}
