//! Pure-Rust adapters between `cdpr_model::Robot` and the planners, written in the binding
//! crate. Public so the reference example `refgen` computes exactly what the bindings compute.

use cdpr_model::Robot;

/// The default safe point of a linear recovery: the robot's safe point named
/// `sp_cable<i>_broken` for the first broken cable `i` (the convention of the robot configs),
/// else the first safe point, else the collision-box centre. World, m.
pub fn default_safe_point(robot: &Robot, broken: &[usize]) -> [f64; 3] {
    let pts = robot.safe_points();
    let want = broken.first().map(|i| format!("sp_cable{i}_broken"));
    let p = pts
        .iter()
        .find(|p| Some(&p.name) == want.as_ref())
        .or_else(|| pts.first())
        .map_or_else(|| robot.collision_box().center(), |p| p.position_in_world);
    [p[0], p[1], p[2]]
}
