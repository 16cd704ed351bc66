//! Algorithm outcomes (`Copy` status enums, never errors).

/// Outcome of a planning request.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum PlanStatus {
    /// A plan was found (and, for the verified entry points, passed exact verification).
    Feasible,
    /// The failure state is outside the collision box below `z_max` (5.28).
    OutsideCollisionBox,
    /// No natural frequency satisfies (5.33c): the failure speed exceeds what any ellipse
    /// from this state can absorb (`v_f > v_f,max` in the worst direction, 5.34).
    SpeedTooHigh,
    /// The omega range exists but every candidate `Gamma(omega)` (5.28-5.29, 5.40) is empty.
    NoLandingRegion,
    /// Landing points exist but none gives a finite conservative time (5.26 has no root).
    NoFiniteTime,
    /// The candidate plan failed exact inverse-dynamics verification (never returned as a plan).
    VerificationFailed,
    /// `v_f > v_f,max` and no braking transition reached a state with a feasible ellipse.
    TransitionFailed,
}

impl PlanStatus {
    /// Snake-case name, as logged by the supervisor and returned by the Python bindings.
    pub fn name(self) -> &'static str {
        match self {
            Self::Feasible => "feasible",
            Self::OutsideCollisionBox => "outside_collision_box",
            Self::SpeedTooHigh => "speed_too_high",
            Self::NoLandingRegion => "no_landing_region",
            Self::NoFiniteTime => "no_finite_time",
            Self::VerificationFailed => "verification_failed",
            Self::TransitionFailed => "transition_failed",
        }
    }
}

/// Why an exact verification failed (first violation found).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Violation {
    /// No violation.
    None,
    /// A tension fell below the lower bound.
    TensionLow,
    /// A tension exceeded the upper bound.
    TensionHigh,
    /// The path left the collision box.
    Collision,
    /// A non-finite value appeared.
    NonFinite,
}
