//! Shared helpers for the integration tests.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(clippy::needless_range_loop, clippy::cast_lossless, clippy::float_cmp)]
#![allow(dead_code)]

use cdpr_model::Robot;

/// Load `configs/robots/<name>.toml`.
pub fn robot(name: &str) -> Robot {
    Robot::from_toml_path(format!(
        "{}/../../configs/robots/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// Every shipped robot.
pub const ALL: &[&str] = &[
    "prototype_2dof",
    "planar_square_4",
    "planar_rigid_4",
    "spatial_cube_4",
    "stadium_camera",
    "ipanema_8",
];

/// A pose from unit-interval samples `u` (length >= 6): position inside the
/// collision box shrunk by `margin` (fraction of each side), orientation
/// within `max_angle` rad.
pub fn pose_from_unit(r: &Robot, u: &[f64], margin: f64, max_angle: f64) -> Vec<f64> {
    let b = r.collision_box();
    let dim = r.motion().point_dim();
    let mut x: Vec<f64> = (0..dim)
        .map(|k| {
            let lo = b.min_in_world[k];
            let hi = b.max_in_world[k];
            let w = hi - lo;
            lo + margin * w + u[k] * (1.0 - 2.0 * margin) * w
        })
        .collect();
    for k in dim..r.dof() {
        x.push((2.0 * u[k] - 1.0) * max_angle);
    }
    x
}

/// A twist from samples in [-1, 1].
pub fn twist_from(r: &Robot, u: &[f64], lin: f64, ang: f64) -> Vec<f64> {
    let dim = r.motion().point_dim();
    (0..r.dof())
        .map(|k| if k < dim { u[k] * lin } else { u[k] * ang })
        .collect()
}
