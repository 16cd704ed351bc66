//! Adapter from the validated `cdpr_model::Robot` to the core's fixed-capacity [`RobotParams`]
//! (point-mass platforms). Runs once at start-up; allocates only in the error path.

use nalgebra::Vector3;

use crate::error::SupervisorError;
use crate::params::{CableParams, MAX_CABLES, RobotParams};

/// Copies a validated robot into [`RobotParams`]. The length at zero pulley angle `L_i0` is the
/// cable length at the robot's home pose (thesis 2.10: `beta_i = (L_i0 - L_i) / r_i`), the
/// convention shared with the drive (`docs/ipc.md`).
///
/// # Errors
/// [`SupervisorError::UnsupportedMotion`] for rigid-body platforms (the core estimates a point).
pub fn params_from_robot(
    robot: &cdpr_model::Robot,
) -> Result<(RobotParams, Vec<[f64; 3]>), SupervisorError> {
    let motion = robot.motion();
    if motion.is_rigid() {
        return Err(SupervisorError::UnsupportedMotion {
            robot: robot.name().to_string(),
            motion: motion.as_str().to_string(),
        });
    }
    let planar = motion.is_planar();
    let mut home = Vector3::zeros();
    for (k, v) in robot.home_pose().iter().take(3).enumerate() {
        home[k] = *v;
    }
    let mut cables = [CableParams::ZERO; MAX_CABLES];
    for (i, c) in robot.cables().iter().take(MAX_CABLES).enumerate() {
        let a = c.anchor_in_world - c.attachment_in_platform;
        cables[i] = CableParams {
            anchor_eff_in_world_m: a.into(),
            tension_min_n: c.tension_min_n,
            tension_max_n: c.tension_max_n,
            drum_radius_m: c.drum_radius_m,
            winch_inertia_kg_m2: c.winch_inertia_kg_m2,
            winch_damping_nm_s_per_rad: c.winch_damping_nm_s_per_rad,
            length_at_zero_angle_m: (a - home).norm(),
        };
    }
    let b = robot.collision_box();
    let p = RobotParams {
        planar,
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
