//! Counterweight cables (`cdpr_model::CableKind::Counterweight`, the thesis prototype's A3):
//! telling the release of a counterweight from the cut of a winch cable with motor data.
//!
//! A counterweight has no encoder, so the detector never watches it, and its release is
//! normally announced by the drive that released it (`Supervisor::declare_external_fault`).
//! Without the announcement the release still shows in the winches: the drive's controller
//! (or the platform's own motion) changes the winch tensions, and the detector may name a
//! winch cable whose tension stepped down. On such a vote the core asks this observer which
//! hypothesis the platform's force balance supports (point masses):
//!
//! * `e = m a - sum_winches tau_hat_i u_i - m g` (N), with `a` the estimated acceleration (the
//!   difference of consecutive velocity estimates), `tau_hat` the winch-model tension
//!   estimates of the measured winches (thesis 2.10, the detector's), `u_i` the unit vectors
//!   to the anchors, low-passed with [`TIME_CONSTANT_S`];
//! * a counterweight `k` still hanging predicts `e = T_k u_k` with its dynamic tension
//!   `T_k = max(0, m3 (|g| + L_dd))`, `L_dd = -u_k . a + (|v|^2 - (u_k . v)^2) / L_k` (the hanging
//!   mass's inertia, `cdpr_model::sim`; after a winch cut the platform swings and the
//!   counterweight's tension moves far from `m3 |g|`); released, it predicts `e = 0` (a cut
//!   winch cable changes neither: its own `tau_hat` drops to zero with its true tension).
//!
//! A winch cut also changes `e`, but it takes that winch's own tension estimate to about zero
//! (its drum runs free) and corrupts the pose estimate (two measured winches for two DOF): no
//! release is considered while a measured winch's estimate is below [`SLACK_FRACTION`] of its
//! lower bound. After a release the winches keep carrying the platform.
//!
//! The vote is re-assigned to counterweight `k` when the released hypothesis explains `e`
//! with less than [`RELEASE_RATIO`] of the residual of the hanging one. Without any vote (the
//! drive flies on with its winches and no winch tension steps down), the release is declared
//! by itself once the released hypothesis has been the better one by that ratio for
//! [`RELEASE_PERSIST_CYCLES`] consecutive cycles in nominal flight. Allocation-free.

use nalgebra::Vector3;

use crate::kin::{CableMask, in_mask};
use crate::params::MAX_CABLES;

/// Time constant of the low-pass on the force residual, s (the detector names a cable a few
/// cycles after a step; the estimate's acceleration noise is ~0.3 m/s^2 per sample).
pub const TIME_CONSTANT_S: f64 = 0.002;
/// The released hypothesis must leave less than this fraction of the hanging hypothesis's
/// force residual.
pub const RELEASE_RATIO: f64 = 0.5;
/// A measured winch whose tension estimate is below this fraction of its lower bound looks
/// slack or cut: no release is considered on that cycle.
pub const SLACK_FRACTION: f64 = 0.5;
/// Consecutive cycles the released hypothesis must win before a release is declared without
/// a detector vote.
pub const RELEASE_PERSIST_CYCLES: u32 = 5;

/// Low-passed force residual of the platform over the measured winches.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ReleaseObserver {
    v_prev: Option<Vector3<f64>>,
    e_n: Vector3<f64>,
    /// Low-passed acceleration (same filter), m/s^2.
    a_m_s2: Vector3<f64>,
    /// A measured winch's estimate (low-passed) was below [`SLACK_FRACTION`] of its lower
    /// bound.
    winch_slack: bool,
    /// Low-passed winch tension estimates, N.
    tau_f_n: [f64; MAX_CABLES],
    /// Consecutive cycles the released hypothesis of `persist_cable` has won.
    persist: u32,
    persist_cable: usize,
}

impl ReleaseObserver {
    /// One cycle: velocity estimate `v` (m/s), winch-model tension estimates `tau_hat_n` (N),
    /// unit vectors platform -> anchor `u`, the cables in `winches` (measured, not broken) with
    /// their lower bounds `tension_min_n` (N), mass (kg), gravity (m/s^2), sample interval
    /// `dt_s` (s).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn update(
        &mut self,
        v: &Vector3<f64>,
        tau_hat_n: &[f64; MAX_CABLES],
        u: &[Vector3<f64>],
        winches: CableMask,
        tension_min_n: &[f64],
        mass_kg: f64,
        gravity_m_s2: &Vector3<f64>,
        dt_s: f64,
    ) {
        let Some(v_prev) = self.v_prev.replace(*v) else {
            self.tau_f_n = *tau_hat_n;
            return;
        };
        if !(dt_s > 0.0 && dt_s.is_finite()) {
            return;
        }
        let a = (v - v_prev) / dt_s;
        let mut e = a * mass_kg - gravity_m_s2 * mass_kg;
        for (i, ui) in u.iter().enumerate().take(MAX_CABLES) {
            if in_mask(winches, i) {
                let t = tau_hat_n[i];
                if !t.is_finite() {
                    return;
                }
                e -= ui * t;
            }
        }
        let alpha = dt_s / (TIME_CONSTANT_S + dt_s);
        self.e_n += (e - self.e_n) * alpha;
        for (f, t) in self.tau_f_n.iter_mut().zip(tau_hat_n) {
            *f += (t - *f) * alpha;
        }
        self.winch_slack = (0..MAX_CABLES).any(|i| {
            in_mask(winches, i)
                && (self.tau_f_n[i].is_nan()
                    || self.tau_f_n[i]
                        < SLACK_FRACTION * tension_min_n.get(i).copied().unwrap_or(0.0))
        });
        self.a_m_s2 += (a - self.a_m_s2) * alpha;
    }

    /// The counterweight (of those in `hanging`, static tensions `tension_n` = `m3 |g|`,
    /// unit vectors `u`, cable lengths `length_m`; gravity magnitude `g_m_s2`) whose release
    /// explains the force residual, if any (see the module docs).
    pub(crate) fn released(
        &self,
        hanging: CableMask,
        tension_n: &[f64],
        u: &[Vector3<f64>],
        length_m: &[f64],
        g_m_s2: f64,
    ) -> Option<usize> {
        let v = self.v_prev?;
        if self.winch_slack {
            return None;
        }
        let mut dyn_n = [0.0; MAX_CABLES];
        let mut all = Vector3::zeros();
        for (i, ui) in u.iter().enumerate().take(MAX_CABLES) {
            if in_mask(hanging, i) {
                let t = tension_n.get(i).copied().unwrap_or(0.0);
                let l = length_m.get(i).copied().unwrap_or(f64::NAN);
                let uv = ui.dot(&v);
                let l_dd = -ui.dot(&self.a_m_s2) + (v.norm_squared() - uv * uv) / l;
                dyn_n[i] = if l > 1e-6 && l_dd.is_finite() && g_m_s2 > 0.0 {
                    (t * (1.0 + l_dd / g_m_s2)).max(0.0)
                } else {
                    t
                };
                all += ui * dyn_n[i];
            }
        }
        let r_hanging = (self.e_n - all).norm();
        let mut best: Option<(usize, f64)> = None;
        for (k, uk) in u.iter().enumerate().take(MAX_CABLES) {
            if !in_mask(hanging, k) {
                continue;
            }
            let r = (self.e_n - (all - uk * dyn_n[k])).norm();
            if r < RELEASE_RATIO * r_hanging && best.is_none_or(|(_, b)| r < b) {
                best = Some((k, r));
            }
        }
        best.map(|(k, _)| k)
    }

    /// [`Self::released`] with persistence: `Some(k)` once counterweight `k` has explained
    /// the residual for [`RELEASE_PERSIST_CYCLES`] consecutive calls (one per cycle).
    pub(crate) fn persistent_release(
        &mut self,
        hanging: CableMask,
        tension_n: &[f64],
        u: &[Vector3<f64>],
        length_m: &[f64],
        g_m_s2: f64,
    ) -> Option<usize> {
        match self.released(hanging, tension_n, u, length_m, g_m_s2) {
            Some(k) if k == self.persist_cable && self.persist > 0 => {
                self.persist = self.persist.saturating_add(1);
            }
            Some(k) => {
                self.persist_cable = k;
                self.persist = 1;
            }
            None => self.persist = 0,
        }
        (self.persist >= RELEASE_PERSIST_CYCLES).then_some(self.persist_cable)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A platform at rest under two winches and a counterweight: hanging fits; the same
    /// winch tensions with the counterweight gone (the platform accelerates by its missing
    /// force) fit the release; a cut winch (its tension estimate 0, the platform accelerating
    /// by the lost winch force) fits hanging.
    #[test]
    fn the_force_balance_tells_a_release_from_a_cut() {
        let g = Vector3::new(0.0, -9.81, 0.0);
        let m = 1.036;
        let p = Vector3::new(0.5, 0.7, 0.0);
        let anchors = [
            Vector3::new(0.43, 1.13, 0.0),
            Vector3::new(0.865, 1.13, 0.0),
            Vector3::new(0.035, 0.87, 0.0),
        ];
        let u: Vec<Vector3<f64>> = anchors.iter().map(|a| (a - p) / (a - p).norm()).collect();
        let t3 = 0.513 * 9.81;
        // static tensions of the winches with the counterweight: Cramer by hand
        let b = -g * m - u[2] * t3;
        let det = u[0].x * u[1].y - u[1].x * u[0].y;
        let t1 = (b.x * u[1].y - u[1].x * b.y) / det;
        let t2 = (u[0].x * b.y - b.x * u[0].y) / det;
        let tens = [t1, t2, t3];
        let dt = 1e-3;
        let run = |tau: [f64; 3], force: Vector3<f64>| {
            let mut o = ReleaseObserver::default();
            let mut v = Vector3::zeros();
            let mut tau_hat = [0.0; MAX_CABLES];
            tau_hat[..3].copy_from_slice(&tau);
            for _ in 0..20 {
                o.update(&v, &tau_hat, &u, 0b011, &[1.0; 3], m, &g, dt);
                v += force / m * dt;
            }
            let l: Vec<f64> = anchors.iter().map(|a| (a - p).norm()).collect();
            o.released(0b100, &tens, &u, &l, 9.81)
        };
        // hanging, at rest
        assert_eq!(run([t1, t2, t3], Vector3::zeros()), None);
        // released: same winch tensions, net force -t3 u3
        assert_eq!(run([t1, t2, 0.0], -u[2] * t3), Some(2));
        // A2 cut: its estimate 0, net force -t2 u2
        assert_eq!(run([t1, 0.0, t3], -u[1] * t2), None);
        // A1 cut
        assert_eq!(run([0.0, t2, t3], -u[0] * t1), None);
    }
}
