//! The 2-cable quadrant rule of section 6.2 with the proportional braking (6.43).
//!
//! In the rotated frame `d` (towards the safe point) / `o` (tangential), a cable
//! whose unit vector has `u.d > 0` pushes towards the safe point and one with
//! `-sgn(v_o) u.o > 0` brakes the undesired component `v_o`. The cable in the
//! quadrant satisfying both (largest braking projection `tau_max |u.o|` if
//! several) is set to the proportional tension `tau_max |v_f| / v_max`
//! (6.43: `f_o,des = f_o,max |v_f| / v_max`, `f_o,max` = its braking force at
//! `tau_max`), all others to `tau_min`. The weight is a candidate "cable" of
//! fixed tension: if it wins, every cable is at `tau_min`. With no candidate in
//! that quadrant, the braking candidate with the largest `d` component (least
//! harm to `f_d`) is selected.

use crate::MAX_CABLES;
use crate::frames::dot;

/// Which element the quadrant rule selected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QuadrantChoice {
    /// Active cable (index into the columns given).
    Cable(usize),
    /// The weight: every cable at `tau_min`.
    Weight,
    /// Nothing brakes `v_o`: every cable at `tau_min`.
    None,
}

/// Inputs of [`quadrant_rule`] (unit vectors of the cables in world, planar in x-y).
#[derive(Debug, Clone, Copy)]
pub struct QuadrantInput<'a> {
    /// Unit vectors of the `n` active cables (platform to anchor).
    pub unit_vectors: &'a [[f64; 3]],
    /// Lower bounds (N).
    pub tau_min: &'a [f64],
    /// Upper bounds (N, after-failure).
    pub tau_max: &'a [f64],
    /// Weight `m g` (N).
    pub weight_n: [f64; 3],
    /// Direction towards the safe point (unit).
    pub d: [f64; 3],
    /// Tangential direction (unit), `v_o = o . v`.
    pub o: [f64; 3],
    /// `v_o` (m/s).
    pub v_o: f64,
    /// Speed at the failure instant `|v_f|` (m/s).
    pub speed_at_failure_m_s: f64,
    /// `v_max` of (6.43) (m/s).
    pub v_max_m_s: f64,
}

/// Applies the rule, writing `n` tensions into `tau_out`. Allocation-free.
pub fn quadrant_rule(inp: &QuadrantInput<'_>, tau_out: &mut [f64]) -> QuadrantChoice {
    let n = inp.unit_vectors.len().min(MAX_CABLES).min(tau_out.len());
    let s = if inp.v_o >= 0.0 { 1.0 } else { -1.0 };
    let mut best_pink: Option<(QuadrantChoice, f64)> = None;
    let mut best_brake: Option<(QuadrantChoice, f64)> = None;
    let mut consider = |choice: QuadrantChoice, dir_unit_d: f64, brake: f64| {
        if brake <= 0.0 {
            return;
        }
        if dir_unit_d > 0.0 && best_pink.is_none_or(|(_, b)| brake > b) {
            best_pink = Some((choice, brake));
        }
        if best_brake.is_none_or(|(_, b)| dir_unit_d > b) {
            best_brake = Some((choice, dir_unit_d));
        }
    };
    for i in 0..n {
        let u = &inp.unit_vectors[i];
        consider(QuadrantChoice::Cable(i), dot(u, &inp.d), -s * dot(u, &inp.o) * inp.tau_max[i]);
    }
    let wn = dot(&inp.weight_n, &inp.weight_n).sqrt();
    if wn > 0.0 {
        let wd = dot(&inp.weight_n, &inp.d) / wn;
        consider(QuadrantChoice::Weight, wd, -s * dot(&inp.weight_n, &inp.o));
    }
    let choice = best_pink.or(best_brake).map_or(QuadrantChoice::None, |(c, _)| c);
    for i in 0..n {
        tau_out[i] = inp.tau_min[i];
    }
    if let QuadrantChoice::Cable(i) = choice {
        let k = (inp.speed_at_failure_m_s / inp.v_max_m_s).clamp(0.0, 1.0);
        tau_out[i] = (inp.tau_max[i] * k).clamp(inp.tau_min[i], inp.tau_max[i]);
    }
    choice
}
