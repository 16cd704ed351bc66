//! Hand-built robots for unit tests (the shipped configs are exercised by the integration tests).

use crate::params::{CableParams, MAX_CABLES, RobotParams};

fn robot(
    planar: bool,
    anchors: &[[f64; 3]],
    mass: f64,
    g: [f64; 3],
    t: (f64, f64),
    winch: (f64, f64, f64),
) -> RobotParams {
    let mut cables = [CableParams::ZERO; MAX_CABLES];
    for (i, a) in anchors.iter().enumerate() {
        cables[i] = CableParams {
            anchor_eff_in_world_m: *a,
            tension_min_n: t.0,
            tension_max_n: t.1,
            drum_radius_m: winch.0,
            winch_inertia_kg_m2: winch.1,
            winch_damping_nm_s_per_rad: winch.2,
            length_at_zero_angle_m: 1.0,
        };
    }
    RobotParams {
        planar,
        n_cables: anchors.len(),
        cables,
        mass_kg: mass,
        gravity_in_world_m_s2: g,
        box_min_in_world_m: [-10.0, -10.0, -10.0],
        box_max_in_world_m: [200.0, 10.0, 10.0],
        config_hash: 0xABCD,
    }
}

/// Stadium camera of thesis section 5.x: l = 120 m, h = 80 m, H = 30 m, 30 kg, 12 kN.
pub fn stadium() -> RobotParams {
    let mut r = robot(
        false,
        &[
            [0.0, 0.0, 0.0],
            [120.0, 0.0, 0.0],
            [120.0, -80.0, 0.0],
            [0.0, -80.0, 0.0],
        ],
        30.0,
        [0.0, 0.0, -9.81],
        (10.0, 12_000.0),
        (0.1, 0.05, 0.01),
    );
    r.box_min_in_world_m = [0.0, -80.0, -30.0];
    r.box_max_in_world_m = [120.0, 0.0, 0.0];
    r
}

/// Planar 1 m square with 4 cables, 1 kg point mass, gravity along -y.
pub fn square_planar() -> RobotParams {
    let mut r = robot(
        true,
        &[
            [-0.5, 0.5, 0.0],
            [0.5, 0.5, 0.0],
            [0.5, -0.5, 0.0],
            [-0.5, -0.5, 0.0],
        ],
        1.0,
        [0.0, -9.81, 0.0],
        (1.0, 50.0),
        (0.02, 1e-4, 1e-4),
    );
    r.box_min_in_world_m = [-0.5, -0.5, 0.0];
    r.box_max_in_world_m = [0.5, 0.5, 0.0];
    r
}
