//! The quintic amplitude law U(phi) of thesis (5.7)-(5.8) and the bounds used in (5.17).
//!
//! `phi = 1 - t/T` runs from 1 at the detected failure (t = 0) to 0 at landing (t = T).
//! `U(1) = 1` (full ellipse amplitude, position and velocity continuity) and `U(0) = 0` with
//! `U'(0) = U''(0) = 0` (rest at the landing point). Derivatives here are with respect to phi;
//! with respect to time `dU/dt = -U'/T` and `d2U/dt2 = U''/T^2`.

/// Sup of |U| on [0, 1] (attained at phi = 1). U >= 0 on [0, 1].
pub const U_ABS_MAX: f64 = 1.0;
/// Sup of |U'| on [0, 1]: U' = 30 phi^2 (1 - phi)^2 >= 0, maximal at phi = 1/2: 30/16 = 15/8.
pub const U1_ABS_MAX: f64 = 15.0 / 8.0;
/// Sup of |U''| on [0, 1]: U'' = 60 phi (2 phi - 1)(phi - 1), extremal at
/// phi = (3 -+ sqrt 3)/6 where |U''| = 10 sqrt(3)/3.
pub const U2_ABS_MAX: f64 = 5.773_502_691_896_258;

/// U, U' = dU/dphi and U'' = d2U/dphi2 at `phi` (thesis 5.8: U = 6 phi^5 - 15 phi^4 + 10 phi^3).
#[inline]
pub fn quintic(phi: f64) -> (f64, f64, f64) {
    let p2 = phi * phi;
    let p3 = p2 * phi;
    let u = p3 * (10.0 + phi * (-15.0 + 6.0 * phi));
    let om = 1.0 - phi;
    let u1 = 30.0 * p2 * om * om;
    let u2 = 60.0 * phi * (2.0 * phi - 1.0) * (phi - 1.0);
    (u, u1, u2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boundary_conditions_5_7() {
        let (u0, d0, dd0) = quintic(0.0);
        let (u1, d1, dd1) = quintic(1.0);
        assert_eq!((u0, d0, dd0), (0.0, 0.0, 0.0));
        assert!((u1 - 1.0).abs() < 1e-15 && d1.abs() < 1e-15 && dd1.abs() < 1e-12);
    }

    #[test]
    fn derivatives_match_finite_differences_and_bounds_are_tight() {
        let h = 1e-6;
        let (mut m0, mut m1, mut m2) = (0.0_f64, 0.0_f64, 0.0_f64);
        for i in 0..=100_000 {
            let phi = f64::from(i) / 100_000.0;
            let (u, d, dd) = quintic(phi);
            assert!(u >= -1e-15 && d >= -1e-15);
            if phi > h && phi < 1.0 - h {
                let fd = (quintic(phi + h).0 - quintic(phi - h).0) / (2.0 * h);
                let fdd = (quintic(phi + h).1 - quintic(phi - h).1) / (2.0 * h);
                assert!((fd - d).abs() < 1e-6 && (fdd - dd).abs() < 1e-5);
            }
            m0 = m0.max(u.abs());
            m1 = m1.max(d.abs());
            m2 = m2.max(dd.abs());
        }
        assert!(m0 <= U_ABS_MAX + 1e-12 && m0 > U_ABS_MAX - 1e-9);
        assert!(m1 <= U1_ABS_MAX + 1e-12 && m1 > U1_ABS_MAX - 1e-6);
        assert!(m2 <= U2_ABS_MAX + 1e-12 && m2 > U2_ABS_MAX - 1e-6);
        assert!((U2_ABS_MAX - 10.0 * 3f64.sqrt() / 3.0).abs() < 1e-15);
    }
}
