//! Typed errors for bad input (never used for algorithm outcomes, see [`crate::PlanStatus`]).

/// Bad input to the elliptical-recovery planner.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EllipseError {
    /// The robot has a number of cables the planner does not support.
    #[error("unsupported cable count {n_cables} for a {motion} robot (need {required})")]
    UnsupportedCableCount {
        /// Cables in the robot description.
        n_cables: usize,
        /// Cables required (4 spatial, 3 planar before the break).
        required: usize,
        /// Motion type name.
        motion: &'static str,
    },
    /// The broken cable index is out of range.
    #[error("broken cable index {index} out of range (robot has {n_cables} cables)")]
    BrokenCableOutOfRange {
        /// Index given (0-based, config order).
        index: usize,
        /// Number of cables.
        n_cables: usize,
    },
    /// The intact anchors do not form the right-angled corner of a rectangle (spatial case),
    /// or coincide (planar case).
    #[error("intact anchors do not form a rectangle corner (cos of corner angle {cos_angle})")]
    NotRectangleCorner {
        /// Cosine of the best corner angle found (0 for a right angle).
        cos_angle: f64,
    },
    /// The horizontal projection of the intact anchors is (nearly) a line: no anchor triangle.
    #[error(
        "intact anchors are collinear in plan view (twice the triangle area {twice_area_m2} m^2)"
    )]
    DegenerateAnchors {
        /// Twice the area of the projected anchor triangle, m^2.
        twice_area_m2: f64,
    },
    /// The layout is not aligned with the world axes of the collision box.
    #[error("rectangle edges are not aligned with the collision box axes")]
    NotAxisAligned,
    /// Gravity is not along -z (spatial) / -y (planar) of the world.
    #[error("gravity must point along the negative vertical axis, got {gravity_m_s2:?}")]
    GravityNotVertical {
        /// Gravity vector in world, m/s^2.
        gravity_m_s2: [f64; 3],
    },
    /// A scalar parameter is not finite or out of its valid range.
    #[error("parameter `{name}` = {value} is invalid ({reason})")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Value given.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
    /// The collision box top is above the anchor plane over its whole footprint.
    #[error("collision box top {box_top_m} m must lie below the anchor plane {anchor_height_m} m")]
    BoxAboveAnchors {
        /// Top of the box (world vertical), m.
        box_top_m: f64,
        /// Anchor plane height, m.
        anchor_height_m: f64,
    },
    /// A caller buffer has the wrong length.
    #[error("buffer `{name}` has length {len}, need at least {required}")]
    BufferTooSmall {
        /// Buffer name.
        name: &'static str,
        /// Its length.
        len: usize,
        /// Minimum length.
        required: usize,
    },
    /// The robot description could not be converted.
    #[error("robot model error: {0}")]
    Model(String),
}
