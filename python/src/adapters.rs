//! Pure-Rust adapters between `cdpr_model::Robot` and the planners, written in the binding
//! crate (the planner crates take their own minimal descriptions). Public so the reference
//! binary `cdpr-guard-refgen` computes exactly what the bindings compute.

use cdpr_model::Robot;
use recovery_ellipse::{EllipseError, EllipseGeometry};

/// `EllipseGeometry` of `robot` after `broken_cable` breaks: anchors padded to 4,
/// `g = |gravity|` (which must point along -z spatial / -y planar), the tension window
/// `[max_i tension_min_i, min_i tension_max_i]` over the intact cables, the collision box.
///
/// # Errors
/// Rigid bodies or a cable count other than 4 (spatial) / 3 (planar), a broken cable out of
/// range, gravity not along the negative vertical axis.
pub fn ellipse_geometry(robot: &Robot, broken_cable: usize) -> Result<EllipseGeometry, EllipseError> {
    let n = robot.n_cables();
    let planar = robot.motion().is_planar();
    let required = if planar { 3 } else { 4 };
    if robot.motion().is_rigid() || n != required {
        return Err(EllipseError::UnsupportedCableCount { n_cables: n, required, motion: robot.motion().as_str() });
    }
    if broken_cable >= n {
        return Err(EllipseError::BrokenCableOutOfRange { index: broken_cable, n_cables: n });
    }
    let g = robot.gravity_in_world_m_s2();
    let vertical = if planar { 1 } else { 2 };
    let g_mag = g.norm();
    let ok = g_mag > 0.0 && (0..3).all(|k| if k == vertical { g[k] < 0.0 } else { g[k] == 0.0 });
    if !ok {
        return Err(EllipseError::GravityNotVertical { gravity_m_s2: [g[0], g[1], g[2]] });
    }
    let mut anchors = [[0.0; 3]; 4];
    let cables = robot.cables();
    for (a, c) in anchors.iter_mut().zip(cables) {
        *a = [c.anchor_in_world[0], c.anchor_in_world[1], c.anchor_in_world[2]];
    }
    let intact = || cables.iter().enumerate().filter(|(i, _)| *i != broken_cable).map(|(_, c)| c);
    let tension_min_n = intact().map(|c| c.tension_min_n).fold(f64::NEG_INFINITY, f64::max);
    let tension_max_n = intact().map(|c| c.tension_max_n).fold(f64::INFINITY, f64::min);
    let b = robot.collision_box();
    Ok(EllipseGeometry {
        anchors_in_world: anchors,
        n_cables: n,
        broken_cable,
        planar,
        mass_kg: robot.mass_kg(),
        g_m_s2: g_mag,
        tension_min_n,
        tension_max_n,
        box_min_in_world: [b.min_in_world[0], b.min_in_world[1], b.min_in_world[2]],
        box_max_in_world: [b.max_in_world[0], b.max_in_world[1], b.max_in_world[2]],
    })
}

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
