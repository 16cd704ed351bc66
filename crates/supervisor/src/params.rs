//! Fixed-capacity robot parameters and supervisor tuning used by the real-time core.
//!
//! [`RobotParams`] is the core's plain copy (arrays, `Copy`) of the validated robot's limits
//! and geometry, read by the validation stage and the recovery planners (hold checks,
//! fallback target, readiness). It has no physics: estimation,
//! detection residuals, the winch model and the tension distribution are the cdpr-model
//! kernel's (`crate::kin::Kernel`); the winch fields are copies for the adapters.

use crate::error::SupervisorError;

pub use cdpr_model::{MAX_CABLES, MAX_DOF};

/// Per-cable parameters copied from the validated robot description.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableParams {
    /// Effective anchor point in the world frame, m: `anchor_in_world - attachment_in_platform`
    /// (a point-mass platform translates only, so the attachment offset folds into the anchor;
    /// for rigid bodies it is the anchor at the home orientation only, see `anchor_in_world_m`).
    pub anchor_eff_in_world_m: [f64; 3],
    /// Anchor (frame exit) point in the world frame, m.
    pub anchor_in_world_m: [f64; 3],
    /// Lower tension bound, N.
    pub tension_min_n: f64,
    /// Upper tension bound, N.
    pub tension_max_n: f64,
    /// Drum radius r, m (thesis 2.10).
    pub drum_radius_m: f64,
    /// Winch inertia I_m, kg m^2 (thesis 2.10).
    pub winch_inertia_kg_m2: f64,
    /// Winch viscous damping C_m, N m s / rad (thesis 2.10).
    pub winch_damping_nm_s_per_rad: f64,
    /// Cable length at pulley angle zero, m: `L = L0 - r * beta` (thesis 2.10, beta = (L0 - L)/r).
    pub length_at_zero_angle_m: f64,
}

impl CableParams {
    /// A zeroed placeholder used to fill unused slots of fixed arrays.
    pub const ZERO: CableParams = CableParams {
        anchor_eff_in_world_m: [0.0; 3],
        anchor_in_world_m: [0.0; 3],
        tension_min_n: 0.0,
        tension_max_n: 0.0,
        drum_radius_m: 1.0,
        winch_inertia_kg_m2: 0.0,
        winch_damping_nm_s_per_rad: 0.0,
        length_at_zero_angle_m: 0.0,
    };
}

/// Robot parameters in fixed capacity (point masses: planar 2 DOF, spatial 3 DOF; rigid
/// bodies: planar 3 DOF, spatial 6 DOF).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotParams {
    /// `true` for a planar robot moving in the world x-y plane (z fixed at 0).
    pub planar: bool,
    /// Motion type (pose and twist convention of `cdpr_model::MotionType`).
    pub motion: cdpr_model::MotionType,
    /// Home orientation of a rigid body: rotation vector platform -> world, rad (`[0, 0, phi]`
    /// planar; zero for point masses).
    pub home_rotation_rad: [f64; 3],
    /// Number of cables m.
    pub n_cables: usize,
    /// Cables in config order (first `n_cables` slots used).
    pub cables: [CableParams; MAX_CABLES],
    /// Platform mass, kg.
    pub mass_kg: f64,
    /// Gravity in the world frame, m/s^2.
    pub gravity_in_world_m_s2: [f64; 3],
    /// Collision box minimum corner in the world frame, m.
    pub box_min_in_world_m: [f64; 3],
    /// Collision box maximum corner in the world frame, m.
    pub box_max_in_world_m: [f64; 3],
    /// Stable hash of the robot description (stamped on every wire frame).
    pub config_hash: u64,
}

impl RobotParams {
    /// Coordinates of the platform's position (2 planar, 3 spatial): the dimensions of the
    /// collision box.
    pub fn point_dim(&self) -> usize {
        if self.planar { 2 } else { 3 }
    }

    /// Degrees of freedom of the platform (2 / 3 point masses, 3 / 6 rigid bodies).
    pub fn dof(&self) -> usize {
        self.motion.dof()
    }

    /// `true` for rigid-body platforms (rotational degrees of freedom).
    pub fn is_rigid(&self) -> bool {
        self.motion.is_rigid()
    }

    /// Checks that the parameters are usable by the core (finite, positive radii, bounds ordered).
    ///
    /// # Errors
    /// [`SupervisorError::InvalidParameter`] naming the field and cable.
    pub fn validate(&self) -> Result<(), SupervisorError> {
        if self.n_cables < self.dof() || self.n_cables > MAX_CABLES {
            return Err(SupervisorError::InvalidParameter {
                field: "n_cables",
                cable: None,
                value: self.n_cables as f64,
            });
        }
        if !(self.mass_kg.is_finite() && self.mass_kg > 0.0) {
            return Err(SupervisorError::InvalidParameter {
                field: "mass_kg",
                cable: None,
                value: self.mass_kg,
            });
        }
        for (i, c) in self.cables[..self.n_cables].iter().enumerate() {
            let checks: [(&'static str, f64, bool); 5] = [
                ("drum_radius_m", c.drum_radius_m, c.drum_radius_m > 0.0),
                ("tension_min_n", c.tension_min_n, c.tension_min_n >= 0.0),
                // equal limits: a constant tension (a counterweight cable, `cdpr_model`)
                (
                    "tension_max_n",
                    c.tension_max_n,
                    c.tension_max_n >= c.tension_min_n,
                ),
                (
                    "winch_inertia_kg_m2",
                    c.winch_inertia_kg_m2,
                    c.winch_inertia_kg_m2 >= 0.0,
                ),
                (
                    "length_at_zero_angle_m",
                    c.length_at_zero_angle_m,
                    c.length_at_zero_angle_m.is_finite(),
                ),
            ];
            for (field, value, ok) in checks {
                if !(ok && value.is_finite()) {
                    return Err(SupervisorError::InvalidParameter {
                        field,
                        cable: Some(i),
                        value,
                    });
                }
            }
        }
        Ok(())
    }
}

/// Tuning of the supervisor core. Defaults are the values calibrated by the nominal-run
/// tests (see `docs/safety.md`); every field is a tuning knob, never geometry.
///
/// Serialized (serde, field names as below) into the flight log's run metadata, from which
/// replay rebuilds the core: every field is required and unknown fields are rejected.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupervisorConfig {
    /// Nominal cycle period, ns (1 kHz default).
    pub cycle_ns: u64,
    /// No valid sample for more than this many cycles -> stale (SUP-REQ-004).
    pub stale_cycles: u32,
    /// Consecutive invalid samples that force `SafeStop` (SUP-REQ-003).
    pub invalid_limit: u32,
    /// A sample whose drive timestamp lags `now` by more than this is stale on arrival, ns.
    pub max_sample_age_ns: u64,
    /// Slack threshold as a fraction of `tension_min_n`: an estimated tension below
    /// `slack_fraction * tension_min_n` votes for a break (SUP-REQ-006).
    pub slack_fraction: f64,
    /// Absolute slack threshold floor, N (the vote needs tension below
    /// `max(slack_fraction * tension_min_n, slack_floor_n)`).
    pub slack_floor_n: f64,
    /// A slack vote also needs `expected - estimate > noise_factor * mean_abs_deviation`
    /// of the tension estimate (calibrated on nominal noisy runs).
    pub noise_factor: f64,
    /// Consecutive voting cycles before `Break(i)` is declared (debounce).
    pub debounce_cycles: u32,
    /// Debounce for a second break while a recovery executes (cycles).
    pub recovery_debounce_cycles: u32,
    /// Leave-one-out FK residual threshold, m (redundancy >= 2 only).
    pub loo_residual_m: f64,
    /// Largest plausible pulley rate, rad/s (range check).
    pub max_rate_rad_s: f64,
    /// Largest plausible motor torque, N m (range check).
    pub max_torque_nm: f64,
    /// Task-space proportional gain, 1/s^2.
    pub kp_per_s2: f64,
    /// Task-space derivative gain, 1/s.
    pub kd_per_s: f64,
    /// Platform speed below which it counts as at rest, m/s.
    pub rest_speed_m_s: f64,
    /// Angular rate of a rigid-body platform below which it counts as at rest, rad/s (the
    /// rest criterion needs both; point masses have no angular rate).
    pub rest_angular_rate_rad_s: f64,
    /// Consecutive at-rest cycles before `Recovery` -> `Hold`.
    pub rest_cycles: u32,
    /// Time constant of the fallback braking profile, s.
    pub brake_time_constant_s: f64,
    /// Tension margin kept from the bounds after a break (degraded state is stricter), fraction of the range.
    pub degraded_margin: f64,
    /// The guard's declared uncertainty of its winch model (the plant's winches may differ
    /// from the robot file within these ranges); the slack votes of nominal flight hold for
    /// every winch in them (`docs/detection.md`). Optional in serialized configs (older
    /// logs): missing means [`WinchUncertainty::default`].
    #[serde(default)]
    pub winch_uncertainty: WinchUncertainty,
}

/// Declared uncertainty of the winch model `T = I beta_dd + C beta_d + F_c sign(beta_d) + r
/// tau` (thesis 2.10 plus Coulomb friction): the plant's inertia is the file's times a factor
/// in `[inertia_scale_min, inertia_scale_max]`, its viscous damping the file's times a factor
/// in `[viscous_scale_min, viscous_scale_max]`, its Coulomb friction `F_c` in `[0,
/// coulomb_frac * r * tension_max_n]`. The defaults are the randomized campaign's plant
/// ranges (issue 14: winch inertia x[1, 6], viscous x[0.5, 3], Coulomb up to 1 % of `r
/// tau_max`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WinchUncertainty {
    /// Smallest plant winch inertia, multiple of the file's.
    pub inertia_scale_min: f64,
    /// Largest plant winch inertia, multiple of the file's.
    pub inertia_scale_max: f64,
    /// Smallest plant viscous winch damping, multiple of the file's.
    pub viscous_scale_min: f64,
    /// Largest plant viscous winch damping, multiple of the file's.
    pub viscous_scale_max: f64,
    /// Largest Coulomb friction torque at the drum, fraction of `r * tension_max_n`.
    pub coulomb_frac: f64,
}

impl Default for WinchUncertainty {
    fn default() -> Self {
        Self {
            inertia_scale_min: 1.0,
            inertia_scale_max: 6.0,
            viscous_scale_min: 0.5,
            viscous_scale_max: 3.0,
            coulomb_frac: 0.01,
        }
    }
}

impl WinchUncertainty {
    /// No uncertainty (the plant is the robot file).
    pub const NONE: WinchUncertainty = WinchUncertainty {
        inertia_scale_min: 1.0,
        inertia_scale_max: 1.0,
        viscous_scale_min: 1.0,
        viscous_scale_max: 1.0,
        coulomb_frac: 0.0,
    };

    /// Offsets `(lo, hi)`, N, such that the true tension lies in `[est + lo, est + hi]` for
    /// every winch of the declared ranges, where `est` is the nominal winch-model tension
    /// estimate, `inertia_term_n = I beta_dd / r` and `viscous_term_n = C beta_d / r` its
    /// nominal inertia and damping terms (one sample, or means over a window), `rate_rad_s`
    /// the drum rate (its mean over the window: the sign of the Coulomb friction; within
    /// `deadband_rad_s` of 0 either sign) and `tension_max_n` the cable's upper bound.
    pub fn tension_band_n(
        &self,
        inertia_term_n: f64,
        viscous_term_n: f64,
        rate_rad_s: f64,
        deadband_rad_s: f64,
        tension_max_n: f64,
    ) -> (f64, f64) {
        // tau = est - (s_I - 1) I beta_dd / r - (s_C - 1) C beta_d / r - F_c sign(beta_d) / r
        let a = -(self.inertia_scale_min - 1.0) * inertia_term_n;
        let b = -(self.inertia_scale_max - 1.0) * inertia_term_n;
        let c = -(self.viscous_scale_min - 1.0) * viscous_term_n;
        let d = -(self.viscous_scale_max - 1.0) * viscous_term_n;
        let f = self.coulomb_frac * tension_max_n;
        let (f_lo, f_hi) = if rate_rad_s > deadband_rad_s {
            (-f, 0.0)
        } else if rate_rad_s < -deadband_rad_s {
            (0.0, f)
        } else {
            (-f, f)
        };
        (a.min(b) + c.min(d) + f_lo, a.max(b) + c.max(d) + f_hi)
    }
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        Self {
            cycle_ns: 1_000_000,
            stale_cycles: 20,
            invalid_limit: 20,
            max_sample_age_ns: 50_000_000,
            slack_fraction: 0.35,
            slack_floor_n: 0.5,
            noise_factor: 4.0,
            debounce_cycles: 2,
            recovery_debounce_cycles: 100,
            loo_residual_m: 0.02,
            max_rate_rad_s: 2_000.0,
            max_torque_nm: 1.0e5,
            kp_per_s2: 9.0,
            kd_per_s: 5.0,
            rest_speed_m_s: 0.02,
            rest_angular_rate_rad_s: 0.02,
            rest_cycles: 200,
            brake_time_constant_s: 0.4,
            degraded_margin: 0.02,
            winch_uncertainty: WinchUncertainty::default(),
        }
    }
}
