//! Shared fixtures: the thesis stadium (5.5) and the planar prototype (Table 4).
#![allow(dead_code, clippy::unwrap_used)]
use recovery_ellipse::{EllipseGeometry, EllipsePlanner, PlannerSettings};

pub const L: f64 = 120.0;
pub const H_SIDE: f64 = 80.0;
pub const HEIGHT: f64 = 30.0;

pub fn stadium(broken: usize) -> EllipseGeometry {
    EllipseGeometry {
        anchors_in_world: [
            [0.0, -80.0, 0.0],
            [0.0, 0.0, 0.0],
            [120.0, 0.0, 0.0],
            [120.0, -80.0, 0.0],
        ],
        n_cables: 4,
        broken_cable: broken,
        planar: false,
        mass_kg: 30.0,
        g_m_s2: 9.81,
        tension_min_n: 0.0,
        tension_max_n: 12_000.0,
        box_min_in_world: [0.0, -80.0, -30.0],
        box_max_in_world: [120.0, 0.0, -0.01],
    }
}

pub fn stadium_planner(broken: usize) -> EllipsePlanner {
    EllipsePlanner::new(stadium(broken), PlannerSettings::thesis(false)).unwrap()
}

/// Prototype of Table 4 (world y up, anchors at y = 1.13 m), third cable broken,
/// tau_max = 200 N for the ellipse (section 7.2).
pub fn prototype() -> EllipseGeometry {
    EllipseGeometry {
        anchors_in_world: [
            [0.43, 1.13, 0.0],
            [0.865, 1.13, 0.0],
            [0.035, 0.87, 0.0],
            [0.0; 3],
        ],
        n_cables: 3,
        broken_cable: 2,
        planar: true,
        mass_kg: 1.036,
        g_m_s2: 9.81,
        tension_min_n: 0.0,
        tension_max_n: 200.0,
        box_min_in_world: [0.0, 0.0, 0.0],
        box_max_in_world: [0.865, 1.12, 0.0],
    }
}

pub fn prototype_planner() -> EllipsePlanner {
    EllipsePlanner::new(prototype(), PlannerSettings::thesis(true)).unwrap()
}

/// Thesis 5.5 failure state: on the line [24,-24,-6] -> [96,-64,-15] at |v| = 7.31 m/s.
pub fn thesis_failure() -> ([f64; 3], [f64; 3]) {
    let d: [f64; 3] = [72.0, -40.0, -9.0];
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    (
        [84.26, -57.48, -13.53],
        [7.31 * d[0] / n, 7.31 * d[1] / n, 7.31 * d[2] / n],
    )
}

/// Uneven stadium rig of `configs/robots/stadium_uneven.toml` (anchors at 32-48 m, trapezoid
/// footprint, z up from the floor), tension window of its weaker cables.
pub fn uneven(broken: usize) -> EllipseGeometry {
    EllipseGeometry {
        anchors_in_world: [
            [0.0, 0.0, 36.0],
            [118.0, 6.0, 44.0],
            [104.0, 78.0, 32.0],
            [10.0, 70.0, 48.0],
        ],
        n_cables: 4,
        broken_cable: broken,
        planar: false,
        mass_kg: 45.0,
        g_m_s2: 9.81,
        tension_min_n: 50.0,
        tension_max_n: 4000.0,
        box_min_in_world: [14.0, 10.0, 1.0],
        box_max_in_world: [100.0, 66.0, 30.0],
    }
}

pub fn uneven_planner(broken: usize) -> EllipsePlanner {
    EllipsePlanner::new(uneven(broken), PlannerSettings::thesis(false)).unwrap()
}

/// Mid-pass failure of the shipped uneven scenario (cable 3 cut at 8.8 m/s).
pub fn uneven_failure() -> ([f64; 3], [f64; 3]) {
    ([61.0, 39.5, 10.5], [7.81, 3.91, 0.47])
}
