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
    let d0 = distance_to(&sp, p_cp);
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

/// Distance (m) from the safe point `sp` to `p` (`[x, y]` or `[x, y, z]`).
fn distance_to(sp: &[f64; 3], p: &[f64]) -> f64 {
    let mut d2 = 0.0;
    for (k, c) in sp.iter().enumerate() {
        if let Some(x) = p.get(k) {
            d2 += (x - c) * (x - c);
        }
    }
    d2.sqrt()
}

/// Samples of the landing law checked against the table (plus the end point).
pub const LANDING_SAMPLES: usize = 64;
/// Longest landing law planned (s).
pub const LANDING_MAX_DURATION_S: f64 = 60.0;
/// Shortest landing law planned (s).
pub const LANDING_MIN_DURATION_S: f64 = 0.2;

/// Why a landing law to a target does not exist.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LandingGap {
    /// The table has no admissible force at some distance of the ray (a ray of the
    /// sector leaves the collision box there, or the WEC along it is empty).
    NoAdmissibleForce,
    /// The table's bounds exclude every rest-to-rest law of 4.2.3 of at most
    /// [`LANDING_MAX_DURATION_S`] (e.g. a bin where the force towards the SP must be
    /// positive, `lambda_min > 0`, where the law decelerates).
    ForceBoundsExcludeLaw,
}

/// The rest-to-rest landing law of 4.2.3 along the ray of `sector` from distance
/// `d0_m` to `d_end_m` (`0 <= d_end_m < d0_m`, m) for mass `mass_kg`: the quintic
/// `d(t) = d_end + (d0 - d_end)(1 - s(t/T))`, `s = 10 x^3 - 15 x^4 + 6 x^5` (zero speed
/// and acceleration at both ends), with the shortest duration `T` whose force towards
/// the SP, `f = -m d'' = m (d0 - d_end) s''(x) / T^2`, lies in the table's bounds shrunk
/// by `margin_fraction` (towards 0: the room left to the feedback) at
/// [`LANDING_SAMPLES`] instants. Since `f` is linear in `q = 1/T^2`, each sample bounds
/// `q` from one or both sides and the feasible `q` is one interval: one pass, no search.
/// Allocation-free.
pub fn plan_landing_law(
    table: &SectorTable,
    sector: usize,
    d0_m: f64,
    d_end_m: f64,
    mass_kg: f64,
    margin_fraction: f64,
) -> Result<StraightLaw, LandingGap> {
    let delta = d0_m - d_end_m;
    if !(delta > 0.0 && mass_kg > 0.0 && d_end_m >= 0.0) {
        return Err(LandingGap::ForceBoundsExcludeLaw);
    }
    let (mut q_lo, mut q_hi) = (
        1.0 / (LANDING_MAX_DURATION_S * LANDING_MAX_DURATION_S),
        1.0 / (LANDING_MIN_DURATION_S * LANDING_MIN_DURATION_S),
    );
    let shrink = |v: f64, other: f64| {
        // move the bound v towards 0 by margin_fraction of |v| where 0 is inside,
        // else by margin_fraction of the span
        if v * other < 0.0 {
            v * (1.0 - margin_fraction)
        } else {
            v + margin_fraction * (other - v)
        }
    };
    for k in 1..=LANDING_SAMPLES {
        let x = k as f64 / LANDING_SAMPLES as f64;
        let s = x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
        let s2 = 60.0 * x + x * x * (-180.0 + 120.0 * x);
        let d = d_end_m + delta * (1.0 - s);
        let Some((lo, hi)) = table.bounds(sector, d.max(0.0)) else {
            return Err(LandingGap::NoAdmissibleForce);
        };
        let (lo, hi) = (shrink(lo, hi), shrink(hi, lo));
        let c = mass_kg * delta * s2;
        if c.abs() < 1e-12 {
            if lo > 0.0 || hi < 0.0 {
                return Err(LandingGap::ForceBoundsExcludeLaw);
            }
        } else if c > 0.0 {
            q_lo = q_lo.max(lo / c);
            q_hi = q_hi.min(hi / c);
        } else {
            q_lo = q_lo.max(hi / c);
            q_hi = q_hi.min(lo / c);
        }
        if q_hi < q_lo {
            return Err(LandingGap::ForceBoundsExcludeLaw);
        }
    }
    let t = 1.0 / q_hi.sqrt();
    let mut coeffs = quintic(delta, 0.0, 0.0, t);
    coeffs[0] += d_end_m;
    Ok(StraightLaw {
        duration_s: t,
        coeffs,
        sector,
    })
}
