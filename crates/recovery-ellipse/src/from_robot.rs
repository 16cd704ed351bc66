//! Adapter from a validated `cdpr_model::Robot` (configs/robots/*.toml) to [`EllipseGeometry`].

use crate::error::EllipseError;
use crate::geometry::EllipseGeometry;
use cdpr_model::{MotionType, Robot};

/// Tension window used by the ellipse planner instead of the config's, N. The thesis runs the
/// prototype's ellipse tests with `tau_max = 200 N` (section 7.2) while the config's normal
/// operation limit is 20 N; pass `Some(..)` to override (both ends must be given).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TensionOverride {
    /// Lower bound, N.
    pub tension_min_n: f64,
    /// Upper bound, N.
    pub tension_max_n: f64,
}

impl EllipseGeometry {
    /// Geometry after `broken_cable` breaks, from a robot description. Tension window: the
    /// tightest over the intact cables (largest minimum, smallest maximum) unless overridden.
    ///
    /// # Errors
    /// Unsupported motion type or cable count, broken index out of range, gravity not along
    /// the negative vertical axis.
    pub fn from_robot(
        robot: &Robot,
        broken_cable: usize,
        tensions: Option<TensionOverride>,
    ) -> Result<Self, EllipseError> {
        let planar = match robot.motion() {
            MotionType::PlanarPointMass => true,
            MotionType::SpatialPointMass => false,
            other => {
                return Err(EllipseError::UnsupportedCableCount {
                    n_cables: robot.n_cables(),
                    required: if other.is_planar() { 3 } else { 4 },
                    motion: other.as_str(),
                });
            }
        };
        let required = if planar { 3 } else { 4 };
        if robot.n_cables() != required {
            return Err(EllipseError::UnsupportedCableCount {
                n_cables: robot.n_cables(),
                required,
                motion: robot.motion().as_str(),
            });
        }
        if broken_cable >= robot.n_cables() {
            return Err(EllipseError::BrokenCableOutOfRange {
                index: broken_cable,
                n_cables: robot.n_cables(),
            });
        }
        let gv = robot.gravity_in_world_m_s2();
        let g = gv.norm();
        let vert = if planar { 1 } else { 2 };
        let off: f64 = (0..3).filter(|&k| k != vert).map(|k| gv[k].abs()).sum();
        if !(gv[vert] < 0.0) || off > 1e-9 * g {
            return Err(EllipseError::GravityNotVertical {
                gravity_m_s2: [gv[0], gv[1], gv[2]],
            });
        }
        let mut anchors = [[0.0; 3]; 4];
        let (mut tmin, mut tmax) = (0.0_f64, f64::INFINITY);
        for (i, c) in robot.cables().iter().enumerate() {
            anchors[i] = [
                c.anchor_in_world[0],
                c.anchor_in_world[1],
                c.anchor_in_world[2],
            ];
            if i != broken_cable {
                tmin = tmin.max(c.tension_min_n);
                tmax = tmax.min(c.tension_max_n);
            }
        }
        if let Some(t) = tensions {
            tmin = t.tension_min_n;
            tmax = t.tension_max_n;
        }
        let b = robot.collision_box();
        Ok(Self {
            anchors_in_world: anchors,
            n_cables: robot.n_cables(),
            broken_cable,
            planar,
            mass_kg: robot.mass_kg(),
            g_m_s2: g,
            tension_min_n: tmin,
            tension_max_n: tmax,
            box_min_in_world: [b.min_in_world[0], b.min_in_world[1], b.min_in_world[2]],
            box_max_in_world: [b.max_in_world[0], b.max_in_world[1], b.max_in_world[2]],
        })
    }
}
