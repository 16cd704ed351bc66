//! Nominal trajectory: rest-to-rest quintic segments through the scenario waypoints.

use crate::scenario::Waypoint;

/// Position, velocity, acceleration of the reference at one time (world frame).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reference {
    /// Position, m.
    pub p: [f64; 3],
    /// Velocity, m/s.
    pub v: [f64; 3],
    /// Acceleration, m/s^2.
    pub a: [f64; 3],
}

/// Quintic time scaling s(x) = 10x^3 - 15x^4 + 6x^5 on [0, 1] and its derivatives.
fn quintic(x: f64) -> (f64, f64, f64) {
    let x = x.clamp(0.0, 1.0);
    let s = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
    let ds = 30.0 * x * x * (1.0 - x) * (1.0 - x);
    let dds = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x);
    (s, ds, dds)
}

/// Reference at time `t_s`: holds the first waypoint before it and the last one after it.
/// Allocation free.
pub fn reference(wps: &[Waypoint], t_s: f64) -> Reference {
    let Some(first) = wps.first() else {
        return Reference::default();
    };
    let mut r = Reference {
        p: first.position_in_world_m,
        ..Reference::default()
    };
    for w in wps.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if t_s >= b.t_s {
            r.p = b.position_in_world_m;
            continue;
        }
        if t_s > a.t_s {
            let dt = b.t_s - a.t_s;
            let (s, ds, dds) = quintic((t_s - a.t_s) / dt);
            for k in 0..3 {
                let d = b.position_in_world_m[k] - a.position_in_world_m[k];
                r.p[k] = a.position_in_world_m[k] + d * s;
                r.v[k] = d * ds / dt;
                r.a[k] = d * dds / (dt * dt);
            }
        }
        break;
    }
    r
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact zeros / holds are exact by construction
mod tests {
    use super::*;

    /// Velocity and acceleration equal finite differences of position.
    #[test]
    fn derivatives_match_finite_differences() {
        let wps = [
            Waypoint {
                t_s: 0.5,
                position_in_world_m: [0.0, 0.0, 0.0],
            },
            Waypoint {
                t_s: 2.5,
                position_in_world_m: [1.0, -2.0, 0.5],
            },
            Waypoint {
                t_s: 3.0,
                position_in_world_m: [0.0, 0.0, 0.0],
            },
        ];
        let h = 1e-5;
        for &t in &[0.7, 1.3, 2.2, 2.7, 2.95] {
            let (r0, rm, rp) = (
                reference(&wps, t),
                reference(&wps, t - h),
                reference(&wps, t + h),
            );
            for k in 0..3 {
                let v_fd = (rp.p[k] - rm.p[k]) / (2.0 * h);
                let a_fd = (rp.v[k] - rm.v[k]) / (2.0 * h);
                assert!((v_fd - r0.v[k]).abs() < 1e-6, "v at {t}");
                assert!((a_fd - r0.a[k]).abs() < 1e-4, "a at {t}");
            }
        }
        // rest at the waypoints, holds outside
        assert_eq!(reference(&wps, 0.0).p, [0.0; 3]);
        assert_eq!(reference(&wps, 2.5).v, [0.0; 3]);
        assert_eq!(reference(&wps, 9.0).p, [0.0; 3]);
        assert!((reference(&wps, 1.5).p[0] - 0.5).abs() < 1e-12); // symmetric midpoint
    }
}
