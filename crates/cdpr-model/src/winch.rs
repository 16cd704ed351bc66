//! The winch (actuated pulley) equation, thesis (2.10) / (6.25): the one implementation every
//! crate uses.
//!
//! Per winch `i`, with the drum radius `r` (m), the inertia `I` reflected to the drum axis
//! (motor + drum + brake, kg m^2) and the viscous damping `C` (N m s/rad):
//!
//! ```text
//! T = I beta_dd + C beta_d + r tau
//! ```
//!
//! Sign conventions (thesis 2.2a / 2.2b, `docs/ipc.md`):
//! * `beta = (L0 - L) / r`, rad: reeling the cable in makes `beta` grow, so
//!   `beta_d = -L_d / r` and `beta_dd = -L_dd / r` ([`Winch::drum_rate_rad_s`],
//!   [`Winch::drum_acceleration_from_length_rad_s2`]);
//! * `T`, N m: the motor torque on the drum, **positive winds the cable in** (it pulls against
//!   the cable);
//! * `tau >= 0`, N: the cable tension pulling on the drum's rim (for the elastic cable of
//!   [`crate::sim`] the drum-side force `f`, see [`crate::sim::static_drum_force_n`]).
//!
//! A drum held still at tension `tau` needs `T = r tau > 0` ([`Winch::holding_torque_nm`]); a
//! free drum (`tau = 0`) accelerates in the winding direction under a positive torque.
//!
//! The equation is used in three directions: the motor torque for a desired tension and drum
//! motion ([`Winch::motor_torque_nm`], inverse dynamics / feed-forward), the tension estimate
//! from the applied torque and the measured drum motion ([`Winch::tension_n`], and its
//! integral over a window [`Winch::mean_tension_n`]), and the drum acceleration of the plant
//! ([`Winch::drum_acceleration_rad_s2`], the simulator's drum ODE). All of them are
//! allocation-free, panic-free and do not check their inputs: non-finite values propagate
//! (callers decide what a NaN means); the array forms check lengths only.

use crate::error::ModelError;
use crate::robot::Cable;
use crate::{MAX_CABLES, Robot};

/// One winch's parameters (thesis 2.10 / Table 4). `Copy`; build with [`Winch::from_cable`] or
/// [`Winch::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Winch {
    /// Drum radius r, m (> 0).
    pub drum_radius_m: f64,
    /// Inertia I reflected to the drum axis (motor + drum + brake), kg m^2 (>= 0).
    pub inertia_kg_m2: f64,
    /// Viscous damping C at the drum axis, N m s/rad (>= 0).
    pub damping_nm_s_per_rad: f64,
}

impl Winch {
    /// From explicit parameters (radius m, inertia kg m^2, damping N m s/rad).
    pub const fn new(drum_radius_m: f64, inertia_kg_m2: f64, damping_nm_s_per_rad: f64) -> Self {
        Self {
            drum_radius_m,
            inertia_kg_m2,
            damping_nm_s_per_rad,
        }
    }

    /// The winch of a validated cable (`drum_radius_m`, `winch_inertia_kg_m2`,
    /// `winch_damping_nm_s_per_rad`).
    pub fn from_cable(cable: &Cable) -> Self {
        Self::new(
            cable.drum_radius_m,
            cable.winch_inertia_kg_m2,
            cable.winch_damping_nm_s_per_rad,
        )
    }

    /// The same winch with its viscous damping multiplied by `scale` (e.g. the simulator's
    /// `SimParams::winch_damping_scale`).
    pub fn with_damping_scale(self, scale: f64) -> Self {
        Self {
            damping_nm_s_per_rad: self.damping_nm_s_per_rad * scale,
            ..self
        }
    }

    /// Motor torque, N m, for the cable tension `tension_n` (N) with the drum at rate
    /// `beta_d_rad_s` (rad/s) and acceleration `beta_dd_rad_s2` (rad/s^2):
    /// `T = I beta_dd + C beta_d + r tau` (2.10 / 6.25).
    #[inline]
    pub fn motor_torque_nm(&self, tension_n: f64, beta_d_rad_s: f64, beta_dd_rad_s2: f64) -> f64 {
        self.inertia_kg_m2 * beta_dd_rad_s2
            + self.damping_nm_s_per_rad * beta_d_rad_s
            + self.drum_radius_m * tension_n
    }

    /// Torque, N m, that holds the drum still against the tension `tension_n` (N): `r tau`
    /// ([`Winch::motor_torque_nm`] at zero rate and acceleration).
    #[inline]
    pub fn holding_torque_nm(&self, tension_n: f64) -> f64 {
        self.drum_radius_m * tension_n
    }

    /// Cable tension estimate, N, from the motor torque `torque_nm` (N m) and the drum rate
    /// `beta_d_rad_s` (rad/s) and acceleration `beta_dd_rad_s2` (rad/s^2):
    /// `tau = (T - I beta_dd - C beta_d) / r` (2.10 solved for tau).
    #[inline]
    pub fn tension_n(&self, torque_nm: f64, beta_d_rad_s: f64, beta_dd_rad_s2: f64) -> f64 {
        (torque_nm - self.inertia_kg_m2 * beta_dd_rad_s2 - self.damping_nm_s_per_rad * beta_d_rad_s)
            / self.drum_radius_m
    }

    /// Mean cable tension over a window of `duration_s` (s), N, from (2.10) integrated over
    /// it: `mean tau = (int T dt - I delta beta_d - C delta beta) / (r duration)`, with
    /// `torque_impulse_nm_s = int T dt` (N m s), `rate_change_rad_s = beta_d(end) -
    /// beta_d(start)` (rad/s) and `angle_change_rad = int beta_d dt = beta(end) - beta(start)`
    /// (rad). Needs no acceleration (no differentiated rates).
    #[inline]
    pub fn mean_tension_n(
        &self,
        torque_impulse_nm_s: f64,
        rate_change_rad_s: f64,
        angle_change_rad: f64,
        duration_s: f64,
    ) -> f64 {
        (torque_impulse_nm_s
            - self.inertia_kg_m2 * rate_change_rad_s
            - self.damping_nm_s_per_rad * angle_change_rad)
            / (self.drum_radius_m * duration_s)
    }

    /// Drum acceleration, rad/s^2, under the motor torque `torque_nm` (N m) and the cable
    /// tension `tension_n` (N) at the drum rate `beta_d_rad_s` (rad/s):
    /// `beta_dd = (T - C beta_d - r tau) / I` (2.10 solved for beta_dd; the plant's drum ODE).
    /// Needs `I > 0`.
    #[inline]
    pub fn drum_acceleration_rad_s2(
        &self,
        torque_nm: f64,
        tension_n: f64,
        beta_d_rad_s: f64,
    ) -> f64 {
        (torque_nm - self.damping_nm_s_per_rad * beta_d_rad_s - self.drum_radius_m * tension_n)
            / self.inertia_kg_m2
    }

    /// Drum rate, rad/s, of a cable whose length changes at `length_rate_m_s` (m/s):
    /// `beta_d = -L_d / r` (2.2b).
    #[inline]
    pub fn drum_rate_rad_s(&self, length_rate_m_s: f64) -> f64 {
        -length_rate_m_s / self.drum_radius_m
    }

    /// Drum acceleration, rad/s^2, of a cable whose length accelerates at
    /// `length_accel_m_s2` (m/s^2): `beta_dd = -L_dd / r` (2.2b differentiated).
    #[inline]
    pub fn drum_acceleration_from_length_rad_s2(&self, length_accel_m_s2: f64) -> f64 {
        -length_accel_m_s2 / self.drum_radius_m
    }
}

/// The winches of `robot` in cable order; entries from `n_cables` on are unit-radius,
/// massless, undamped placeholders (never used by the model).
pub fn winches(robot: &Robot) -> [Winch; MAX_CABLES] {
    let mut w = [Winch::new(1.0, 0.0, 0.0); MAX_CABLES];
    for (wi, c) in w.iter_mut().zip(robot.cables()) {
        *wi = Winch::from_cable(c);
    }
    w
}

fn check_len(input: &'static str, found: usize, required: usize) -> Result<(), ModelError> {
    if found == required {
        Ok(())
    } else {
        Err(ModelError::SizeMismatch {
            input,
            found,
            required,
        })
    }
}

/// [`Winch::motor_torque_nm`] for every winch: `torque_out_nm[i] = T_i(tension_n[i],
/// beta_d_rad_s[i], beta_dd_rad_s2[i])`. All slices must have the length of `winches`
/// (else [`ModelError::SizeMismatch`] naming the first wrong one); values are not checked.
pub fn motor_torques_into(
    winches: &[Winch],
    tension_n: &[f64],
    beta_d_rad_s: &[f64],
    beta_dd_rad_s2: &[f64],
    torque_out_nm: &mut [f64],
) -> Result<(), ModelError> {
    let m = winches.len();
    check_len("tension_n", tension_n.len(), m)?;
    check_len("beta_d_rad_s", beta_d_rad_s.len(), m)?;
    check_len("beta_dd_rad_s2", beta_dd_rad_s2.len(), m)?;
    check_len("torque_out_nm", torque_out_nm.len(), m)?;
    for i in 0..m {
        torque_out_nm[i] =
            winches[i].motor_torque_nm(tension_n[i], beta_d_rad_s[i], beta_dd_rad_s2[i]);
    }
    Ok(())
}

/// [`Winch::tension_n`] for every winch: `tension_out_n[i] = tau_i(torque_nm[i],
/// beta_d_rad_s[i], beta_dd_rad_s2[i])`. All slices must have the length of `winches`
/// (else [`ModelError::SizeMismatch`] naming the first wrong one); values are not checked.
pub fn tensions_into(
    winches: &[Winch],
    torque_nm: &[f64],
    beta_d_rad_s: &[f64],
    beta_dd_rad_s2: &[f64],
    tension_out_n: &mut [f64],
) -> Result<(), ModelError> {
    let m = winches.len();
    check_len("torque_nm", torque_nm.len(), m)?;
    check_len("beta_d_rad_s", beta_d_rad_s.len(), m)?;
    check_len("beta_dd_rad_s2", beta_dd_rad_s2.len(), m)?;
    check_len("tension_out_n", tension_out_n.len(), m)?;
    for i in 0..m {
        tension_out_n[i] = winches[i].tension_n(torque_nm[i], beta_d_rad_s[i], beta_dd_rad_s2[i]);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::float_cmp)]
    use super::*;

    /// The prototype's winch (Table 4 order of magnitude).
    const W: Winch = Winch::new(0.05, 2e-3, 1e-2);

    /// Hand-derived: T = 2e-3 * (-4) + 1e-2 * 3 + 0.05 * 100 = -0.008 + 0.03 + 5 = 5.022 N m.
    #[test]
    fn hand_derived_torque_and_its_inverse() {
        assert!((W.motor_torque_nm(100.0, 3.0, -4.0) - 5.022).abs() < 1e-12);
        assert!((W.tension_n(5.022, 3.0, -4.0) - 100.0).abs() < 1e-9);
        assert!((W.drum_acceleration_rad_s2(5.022, 100.0, 3.0) + 4.0).abs() < 1e-9);
        // held drum: T = r tau = 0.05 * 100 = 5 N m, positive
        assert_eq!(W.holding_torque_nm(100.0), 5.0);
        assert_eq!(
            W.motor_torque_nm(100.0, 0.0, 0.0),
            W.holding_torque_nm(100.0)
        );
        // free drum, positive torque: winds in (beta grows), 1 N m / 2e-3 kg m^2 = 500 rad/s^2
        assert!((W.drum_acceleration_rad_s2(1.0, 0.0, 0.0) - 500.0).abs() < 1e-9);
        // reeling in (L shrinking at 0.1 m/s) turns the drum forward at 0.1 / 0.05 = 2 rad/s
        assert!((W.drum_rate_rad_s(-0.1) - 2.0).abs() < 1e-12);
        assert!((W.drum_acceleration_from_length_rad_s2(0.2) + 4.0).abs() < 1e-12);
    }

    #[test]
    fn array_forms_check_lengths() {
        let w = [W; 3];
        let mut out = [0.0; 3];
        let err = motor_torques_into(&w, &[1.0; 3], &[0.0; 2], &[0.0; 3], &mut out);
        assert!(matches!(
            err,
            Err(ModelError::SizeMismatch {
                input: "beta_d_rad_s",
                found: 2,
                required: 3
            })
        ));
        let err = tensions_into(&w, &[1.0; 3], &[0.0; 3], &[0.0; 3], &mut out[..1]);
        assert!(matches!(
            err,
            Err(ModelError::SizeMismatch {
                input: "tension_out_n",
                ..
            })
        ));
    }
}
