//! The limit comparison shared by the spatial and planar general-layout tests: a planner on
//! level anchors and one on anchors perturbed just enough to take the sheared (general) code
//! path must give the same answers on a failure state.
#![allow(dead_code, clippy::unwrap_used)]
use recovery_ellipse::{EllipsePlanner, FailureState, LandingOutcome, PlanStatus, Strategy};

/// Relative difference, scaled by `1 + max(|a|, |b|)`.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / (1.0 + a.abs().max(b.abs()))
}

/// Asserts that `level` and `perturbed` agree on `s`: `v_f,max` and the omega window to `tol`
/// relative, and for the barycenter and heuristic landings the status, `T` to `tol` and the
/// first `dims` landing coordinates to `land_tol_m`. Calls `also` on every feasible pair
/// `(level, perturbed)` and returns how many were compared.
pub fn assert_same_answers(
    level: &EllipsePlanner,
    perturbed: &EllipsePlanner,
    s: &FailureState,
    tol: f64,
    land_tol_m: f64,
    dims: usize,
    mut also: impl FnMut(&LandingOutcome, &LandingOutcome),
) -> usize {
    let p = s.position_in_world;
    assert!(
        rel(
            level.max_failure_speed_m_s(p),
            perturbed.max_failure_speed_m_s(p)
        ) < tol,
        "v_f,max at {p:?}"
    );
    match (level.omega_range(s), perturbed.omega_range(s)) {
        (Ok(a), Ok(b)) => {
            assert!(rel(a.w2_min, b.w2_min) < tol && rel(a.w2_max, b.w2_max) < tol);
        }
        (a, b) => assert_eq!(a.is_ok(), b.is_ok()),
    }
    let mut compared = 0;
    for st in [Strategy::Barycenter, Strategy::Heuristic] {
        let (a, b) = (level.select_landing(s, st), perturbed.select_landing(s, st));
        assert_eq!(a.status, b.status, "{p:?} {st:?}");
        if a.status == PlanStatus::Feasible {
            compared += 1;
            assert!(rel(a.t_min_s, b.t_min_s) < tol, "{a:?} vs {b:?}");
            for k in 0..dims {
                assert!(
                    (a.landing_in_world[k] - b.landing_in_world[k]).abs() < land_tol_m,
                    "{a:?} vs {b:?}"
                );
            }
            also(&a, &b);
        }
    }
    compared
}
