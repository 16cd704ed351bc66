//! Off-line motion law of 4.2.3: a quintic distance law `d(t)` from the end of
//! the connecting path (distance `d0`, radial speed `v0` towards the safe point)
//! to rest at the safe point, whose force towards the safe point `f = -m d''`
//! stays inside the sector's conservative bounds at every sampled instant.
//! Planning allocates nothing but is a search (once, at the end of the
//! connecting path); [`StraightLaw::sample`] is allocation-free.

use crate::sectors::SectorTable;

/// A planned straight-line law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StraightLaw {
    /// Duration (s).
    pub duration_s: f64,
    /// Quintic coefficients of `d(t) = sum c_k t^k` (m).
    pub coeffs: [f64; 6],
    /// Sector used.
    pub sector: usize,
}

/// Outcome of [`plan_straight_law`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LawStatus {
    /// A feasible law was found.
    Feasible(StraightLaw),
    /// No quintic law within 60 s fits the sector bounds (the thesis then lets
    /// the platform pass the safe point; see 4.2.4, "d negative").
    NoFeasibleLaw,
}

impl StraightLaw {
    /// `(d, d', d'')` at time `t` (clamped to `[0, T]`): m, m/s, m/s^2.
    #[must_use]
    pub fn sample(&self, t: f64) -> (f64, f64, f64) {
        let t = t.clamp(0.0, self.duration_s);
        let c = &self.coeffs;
        let d = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))));
        let v = c[1] + t * (2.0 * c[2] + t * (3.0 * c[3] + t * (4.0 * c[4] + t * 5.0 * c[5])));
        let a = 2.0 * c[2] + t * (6.0 * c[3] + t * (12.0 * c[4] + t * 20.0 * c[5]));
        (d, v, a)
    }
}

/// Quintic with d(0)=d0, d'(0)=-v0, d''(0)=a0, d(T)=d'(T)=d''(T)=0.
fn quintic(d0: f64, v0: f64, a0: f64, t: f64) -> [f64; 6] {
    let (c0, c1, c2) = (d0, -v0, a0 / 2.0);
    let (t2, t3, t4, t5) = (t * t, t * t * t, t.powi(4), t.powi(5));
    // solve for c3, c4, c5 from the end conditions
    let e0 = -(c0 + c1 * t + c2 * t2);
    let e1 = -(c1 + 2.0 * c2 * t);
    let e2 = -(2.0 * c2);
    let c3 = (10.0 * e0 - 4.0 * e1 * t + 0.5 * e2 * t2) / t3;
    let c4 = (-15.0 * e0 + 7.0 * e1 * t - e2 * t2) / t4;
    let c5 = (6.0 * e0 - 3.0 * e1 * t + 0.5 * e2 * t2) / t5;
    [c0, c1, c2, c3, c4, c5]
}

/// Plans the law from the connecting-path end at `p_cp` (world, m) with radial
/// speed `v0_m_s` towards the safe point, for platform mass `mass_kg`, inside
/// `table`'s sector of `p_cp`. Searches `d''(0)` over the bounds at `d0` and the
/// duration over a geometric grid; returns the shortest feasible law.
#[must_use]
pub fn plan_straight_law(
    table: &SectorTable,
    p_cp: &[f64],
    v0_m_s: f64,
    mass_kg: f64,
) -> LawStatus {
    let sp = table.safe_point_in_world_m;
    let d0 = (p_cp[0] - sp[0]).hypot(p_cp[1] - sp[1]);
    let sector = table.sector_of(p_cp);
    let Some((f0_lo, f0_hi)) = table.bounds(sector, d0) else {
        return LawStatus::NoFeasibleLaw;
    };
    let mut t = 0.05;
    while t < 60.0 {
        for j in 0..=10 {
            let f0 = f0_lo + (f0_hi - f0_lo) * f64::from(j) / 10.0;
            let coeffs = quintic(d0, v0_m_s, -f0 / mass_kg, t);
            let law = StraightLaw {
                duration_s: t,
                coeffs,
                sector,
            };
            if feasible(table, &law, mass_kg) {
                return LawStatus::Feasible(law);
            }
        }
        t *= 1.05;
    }
    LawStatus::NoFeasibleLaw
}

/// Checks `d >= 0` and `f_min(d) <= -m d'' <= f_max(d)` at 400 samples.
#[must_use]
pub fn feasible(table: &SectorTable, law: &StraightLaw, mass_kg: f64) -> bool {
    for k in 0..=400 {
        let (d, _, a) = law.sample(law.duration_s * f64::from(k) / 400.0);
        if d < -1e-9 {
            return false;
        }
        let f = -mass_kg * a;
        match table.bounds(law.sector, d.max(0.0)) {
            Some((lo, hi)) if f >= lo - 1e-9 && f <= hi + 1e-9 => {}
            _ => return false,
        }
    }
    true
}
