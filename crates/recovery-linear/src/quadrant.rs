//! The 2-cable quadrant rule of section 6.2 with the proportional braking (6.43).
//!
//! In the rotated frame `d` (towards the safe point) / `o` (tangential), a cable
//! whose unit vector has `u.d > 0` pushes towards the safe point and one with
//! `-sgn(v_o) u.o > 0` brakes the undesired component `v_o`. The cable in the
//! quadrant satisfying both (largest braking projection `tau_max |u.o|` if
//! several) is the selected one, all others are at `tau_min`. The weight is a
//! candidate "cable" of fixed tension: if it wins, every cable is at `tau_min`.
//! With no candidate in that quadrant, the braking candidate with the largest
//! `d` component (least harm to `f_d`) is selected.
//!
//! The proportional law (6.43) scales the **force** `f_o`, not the tension:
//! `f_o,des = f_o,max |v_f| / v_max`, where `f_o(tau_s)` is the total force along
//! `o` with the selected cable at `tau_s`, the others at `tau_min` and the weight,
//! `f_o(tau_s) = sum_{j != s} tau_min,j u_j.o + w.o + tau_s u_s.o`, and
//! `f_o,max = f_o(tau_max,s)`. Hence
//! `tau_s = (k f_o,max - f_o,rest) / (u_s.o)` with `k = |v_f| / v_max` clipped to
//! `[0, 1]` and `f_o,rest = f_o(0)`, then clipped to `[tau_min,s, tau_max,s]`.
//! Deviation from the printed text: 6.2 does not say whether `f_o` is the selected
//! cable's own force or the total; we take the total, the only reading under which
//! the thesis's argument ("it ensures that the exerted force has a braking effect on
//! `v_o`, which would not be ensured if the proportion is done directly on the
//! tension") holds: `k f_o,max` has the sign of `f_o,max`. When even `f_o,max` does
//! not brake (the other cables at `tau_min` and the weight outweigh the selected
//! cable) the law cannot brake at all and `tau_s = tau_max` is commanded; the
//! planner then replaces the rule by the exact LP (see [`crate::LinearRecovery`]).

use crate::MAX_CABLES;
use nalgebra::Vector3;

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    Vector3::from(*a).dot(&Vector3::from(*b))
}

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
        consider(
            QuadrantChoice::Cable(i),
            dot(u, &inp.d),
            -s * dot(u, &inp.o) * inp.tau_max[i],
        );
    }
    let wn = dot(&inp.weight_n, &inp.weight_n).sqrt();
    if wn > 0.0 {
        let wd = dot(&inp.weight_n, &inp.d) / wn;
        consider(QuadrantChoice::Weight, wd, -s * dot(&inp.weight_n, &inp.o));
    }
    let choice = best_pink
        .or(best_brake)
        .map_or(QuadrantChoice::None, |(c, _)| c);
    tau_out[..n].copy_from_slice(&inp.tau_min[..n]);
    if let QuadrantChoice::Cable(i) = choice {
        let k = (inp.speed_at_failure_m_s / inp.v_max_m_s).clamp(0.0, 1.0);
        // (6.43) on the total force along o: f_o(tau_s) = f_rest + tau_s u_s.o
        let uo = dot(&inp.unit_vectors[i], &inp.o);
        let mut f_rest = dot(&inp.weight_n, &inp.o);
        for j in (0..n).filter(|j| *j != i) {
            f_rest += inp.tau_min[j] * dot(&inp.unit_vectors[j], &inp.o);
        }
        let f_max = f_rest + inp.tau_max[i] * uo;
        tau_out[i] = if -s * f_max > 0.0 && uo.abs() > 1e-12 {
            ((k * f_max - f_rest) / uo).clamp(inp.tau_min[i], inp.tau_max[i])
        } else {
            inp.tau_max[i]
        };
    }
    choice
}

#[cfg(test)]
#[allow(clippy::type_complexity, clippy::float_cmp)] // exact copies of the bounds are expected
mod tests {
    use super::*;

    fn unit(x: f64, y: f64) -> [f64; 3] {
        let n = x.hypot(y);
        [x / n, y / n, 0.0]
    }

    /// Prototype geometry (Table 4) at (0.3, 0.7), SP (0.65, 0.85).
    fn setup(
        p: [f64; 2],
        v: [f64; 2],
        weight: f64,
    ) -> (Vec<[f64; 3]>, [f64; 3], [f64; 3], f64, [f64; 3]) {
        let u = vec![
            unit(0.43 - p[0], 1.13 - p[1]),
            unit(0.865 - p[0], 1.13 - p[1]),
        ];
        let d = unit(0.65 - p[0], 0.85 - p[1]);
        let o = [-d[1], d[0], 0.0];
        let v_o = o[0] * v[0] + o[1] * v[1];
        (u, d, o, v_o, [0.0, -weight, 0.0])
    }

    #[test]
    fn pink_quadrant_cable_gets_proportional_tension() {
        let (u, d, o, v_o, w) = setup([0.3, 0.7], [0.45, -0.25], 0.0);
        let mut tau = [0.0; 2];
        let inp = QuadrantInput {
            unit_vectors: &u,
            tau_min: &[1.0, 1.0],
            tau_max: &[20.0, 20.0],
            weight_n: w,
            d,
            o,
            v_o,
            speed_at_failure_m_s: 0.75,
            v_max_m_s: 1.5,
        };
        let choice = quadrant_rule(&inp, &mut tau);
        // both cables brake v_o < 0 and push towards the SP; A1 has the larger braking projection
        assert_eq!(choice, QuadrantChoice::Cable(0));
        // (6.43) on the force: the total f_o is half of the total f_o with A1 at tau_max
        let f_o = |t0: f64, t1: f64| {
            t0 * (u[0][0] * o[0] + u[0][1] * o[1]) + t1 * (u[1][0] * o[0] + u[1][1] * o[1])
        };
        assert!(
            (f_o(tau[0], tau[1]) - 0.5 * f_o(20.0, 1.0)).abs() < 1e-12,
            "(6.43): f_o = f_o,max * 0.75 / 1.5"
        );
        assert!(tau[0] > 1.0 && tau[0] < 20.0);
        assert!((tau[1] - 1.0).abs() < 1e-12);
        // the selected cable brakes: o-component of its force opposes v_o
        assert!(-v_o.signum() * (u[0][0] * o[0] + u[0][1] * o[1]) > 0.0);
    }

    #[test]
    fn weight_selected_sets_all_cables_to_minimum() {
        // test C of 7.1: velocity in the 1st quadrant, platform above the SP: only the weight
        // both brakes v_o and pushes towards the SP (A1 brakes but points away, A2 does not brake)
        let (u, d, o, v_o, w) = setup([0.6, 1.0], [0.35, 0.35], 10.16);
        let mut tau = [0.0; 2];
        let inp = QuadrantInput {
            unit_vectors: &u,
            tau_min: &[1.0, 1.0],
            tau_max: &[20.0, 20.0],
            weight_n: w,
            d,
            o,
            v_o,
            speed_at_failure_m_s: 0.5,
            v_max_m_s: 1.5,
        };
        assert!(
            -v_o.signum() * (w[0] * o[0] + w[1] * o[1]) > 0.0 && w[0] * d[0] + w[1] * d[1] > 0.0
        );
        assert_eq!(quadrant_rule(&inp, &mut tau), QuadrantChoice::Weight);
        assert_eq!(tau, [1.0, 1.0]);
    }
}
