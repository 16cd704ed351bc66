//! Planner settings (tuning knobs with defaults; the geometry comes from the robot).

use crate::error::RecoveryError;

/// How the connecting-path tensions are chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ConnectingPathMethod {
    /// The exact LP (4.2) planar / (4.7) spatial, see [`crate::lp`].
    ExactLp,
    /// The 2-cable quadrant rule of 6.2 with the proportional braking (6.43),
    /// planar robots only (`v_max_m_s`: maximum platform speed of the robot).
    QuadrantRule {
        /// `v_max` of (6.43), m/s (Table 4: 1.5 m/s).
        v_max_m_s: f64,
    },
}

/// Settings of [`crate::LinearRecovery`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecoverySettings {
    /// Safe point in world (m; planar robots use x, y).
    pub safe_point_in_world_m: [f64; 3],
    /// After-failure safety cap on every cable's `tau_max` (N), e.g. 7.5 N in 4.2.4.
    /// `None` keeps the configured limits.
    pub tension_max_after_failure_n: Option<f64>,
    /// Control period (s).
    pub cycle_s: f64,
    /// End of the connecting path: `|v_t| < v_t*` (m/s), 1e-3 in 4.2.4 / 4.3.3.
    pub v_t_threshold_m_s: f64,
    /// Straight line: the braking force is `max(lambda_min, -m |v| / T_b)`; the
    /// time constant `T_b` (s) only shapes the last millimetres per second.
    pub brake_time_constant_s: f64,
    /// Hold is entered below this speed (m/s) inside the residual workspace.
    pub rest_speed_m_s: f64,
    /// Hold: position gain (1/s^2) of the acceleration demand around the rest point.
    pub hold_kp_1_s2: f64,
    /// Hold: velocity gain (1/s).
    pub hold_kd_1_s: f64,
    /// Rigid bodies: angular damping gain (1/s) of the moment rows kept as equalities.
    pub attitude_kd_1_s: f64,
    /// Optional cap on the net force towards the safe point during the connecting
    /// path (N): LP (4.2)/(4.7) with `0 <= f_r <= cap` instead of `f_r >= 0`.
    /// `None` (default) is the thesis LP; a cap keeps light, strong robots from
    /// gaining radial speed while the tangential velocity is braked.
    pub radial_force_max_n: Option<f64>,
    /// 6.2 phase 1: brake at once when a force opposing the velocity exists at
    /// the failure instant (test D of 7.1). `false` is the chapter-4 flow
    /// (connecting path first).
    pub brake_first_if_possible: bool,
    /// Connecting-path method.
    pub method: ConnectingPathMethod,
    /// Landing (with a sector table): fraction by which the table's force bounds are
    /// shrunk towards 0 when the law is planned (room for the tracking feedback), in [0, 1).
    pub landing_margin_fraction: f64,
    /// Landing: distance to the safe point (m) under which the platform counts as landed.
    pub landing_tolerance_m: f64,
}

impl RecoverySettings {
    /// Defaults (1 kHz, thesis thresholds) for a given safe point.
    #[must_use]
    pub fn new(safe_point_in_world_m: [f64; 3]) -> Self {
        Self {
            safe_point_in_world_m,
            tension_max_after_failure_n: None,
            cycle_s: 1e-3,
            v_t_threshold_m_s: 1e-3,
            brake_time_constant_s: 0.02,
            rest_speed_m_s: 5e-4,
            hold_kp_1_s2: 100.0,
            hold_kd_1_s: 20.0,
            attitude_kd_1_s: 10.0,
            radial_force_max_n: None,
            brake_first_if_possible: true,
            method: ConnectingPathMethod::ExactLp,
            landing_margin_fraction: 0.25,
            landing_tolerance_m: 1e-3,
        }
    }

    pub(crate) fn validate(&self) -> Result<(), RecoveryError> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if !self.safe_point_in_world_m.iter().all(|v| v.is_finite()) {
            return Err(RecoveryError::NonFinite {
                input: "safe_point_in_world_m",
            });
        }
        let checks: [(&'static str, f64); 7] = [
            ("cycle_s", self.cycle_s),
            ("v_t_threshold_m_s", self.v_t_threshold_m_s),
            ("brake_time_constant_s", self.brake_time_constant_s),
            ("rest_speed_m_s", self.rest_speed_m_s),
            ("hold_kp_1_s2", self.hold_kp_1_s2),
            ("hold_kd_1_s", self.hold_kd_1_s),
            ("attitude_kd_1_s", self.attitude_kd_1_s),
        ];
        for (name, v) in checks {
            if !pos(v) {
                return Err(RecoveryError::Setting {
                    setting: name,
                    rule: "must be finite and > 0",
                });
            }
        }
        if self.tension_max_after_failure_n.is_some_and(|t| !pos(t)) {
            return Err(RecoveryError::Setting {
                setting: "tension_max_after_failure_n",
                rule: "must be finite and > 0",
            });
        }
        if !(0.0..1.0).contains(&self.landing_margin_fraction) {
            return Err(RecoveryError::Setting {
                setting: "landing_margin_fraction",
                rule: "must be in [0, 1)",
            });
        }
        if !pos(self.landing_tolerance_m) {
            return Err(RecoveryError::Setting {
                setting: "landing_tolerance_m",
                rule: "must be finite and > 0",
            });
        }
        if self.radial_force_max_n.is_some_and(|t| !pos(t)) {
            return Err(RecoveryError::Setting {
                setting: "radial_force_max_n",
                rule: "must be finite and > 0",
            });
        }
        if let ConnectingPathMethod::QuadrantRule { v_max_m_s } = self.method
            && !pos(v_max_m_s)
        {
            return Err(RecoveryError::Setting {
                setting: "method.v_max_m_s",
                rule: "must be finite and > 0",
            });
        }
        Ok(())
    }
}
