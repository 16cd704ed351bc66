//! Degenerate inputs: parallel and duplicate columns, coplanar generators (duplicate normals),
//! rank-deficient S, zero-width tension ranges, zero columns, extreme points on a vertex that
//! several hypercube vertices map to. Oracles: brute force over the hypercube vertices (2^m)
//! for the support function, and the Clarabel LP.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

mod common;

use nalgebra::DMatrix;
use wec_zonotope::{
    ClarabelWec, DirectPath, DirectWec, TensionStatus, WecSolver, WecStatus, WrenchZonotope,
    ZonotopeStatus,
};

/// Brute-force support value max_{tau in box} c.(S tau + w_ext) over the 2^m vertices.
fn support(s: &DMatrix<f64>, lo: &[f64], hi: &[f64], w: &[f64], c: &[f64]) -> f64 {
    let (n, m) = s.shape();
    let mut best = f64::NEG_INFINITY;
    for mask in 0..(1u32 << m) {
        let mut v = 0.0;
        for k in 0..n {
            let mut wk = w[k];
            for i in 0..m {
                wk += s[(k, i)] * if mask & (1 << i) != 0 { hi[i] } else { lo[i] };
            }
            v += c[k] * wk;
        }
        best = best.max(v);
    }
    best
}

fn check_against_lp(
    s: &DMatrix<f64>,
    lo: &[f64],
    hi: &[f64],
    w: &[f64],
    d: &[f64],
) -> (wec_zonotope::WecResult, Vec<f64>, Vec<f64>) {
    let (n, m) = s.shape();
    let mut z = WrenchZonotope::new(n, m).unwrap();
    let (mut a, mut b) = (vec![0.0; m], vec![0.0; m]);
    let g = z
        .solve_wec(s.as_view(), lo, hi, Some(w), d, &mut a, &mut b)
        .unwrap();
    let mut lp = ClarabelWec::new(n, m).unwrap();
    let (mut c1, mut c2) = (vec![0.0; m], vec![0.0; m]);
    let l = lp
        .solve_wec(s.as_view(), lo, hi, Some(w), d, &mut c1, &mut c2)
        .unwrap();
    assert_eq!(
        g.status == WecStatus::Infeasible,
        l.status == WecStatus::Infeasible,
        "{g:?} {l:?}"
    );
    // The direct solver (facet walk, exact simplex fallback) on the same degenerate input.
    let mut direct = DirectWec::new(n, m).unwrap();
    let (mut e1, mut e2) = (vec![0.0; m], vec![0.0; m]);
    let dr = direct
        .solve_wec(s.as_view(), lo, hi, Some(w), d, &mut e1, &mut e2)
        .unwrap();
    assert_ne!(direct.last_path(), DirectPath::None);
    assert_eq!(dr.status, g.status, "direct {dr:?} fused {g:?}");
    let case = common::Case {
        s: s.clone(),
        lo: lo.to_vec(),
        hi: hi.to_vec(),
        w_ext: w.to_vec(),
        d: d.to_vec(),
    };
    // fused (with its tensions a, b) and direct (e1, e2) against the LP
    for (r, tmax, tmin) in [(&g, &a, &b), (&dr, &e1, &e2)] {
        if r.status == WecStatus::Infeasible {
            continue;
        }
        let sc = 1.0 + r.lambda_max.abs() + r.lambda_min.abs();
        assert!(
            (r.lambda_max - l.lambda_max).abs() < 1e-6 * sc,
            "{r:?} {l:?}"
        );
        assert!(
            (r.lambda_min - l.lambda_min).abs() < 1e-6 * sc,
            "{r:?} {l:?}"
        );
        assert_eq!(r.tensions, TensionStatus::Found);
        for (t, lam) in [(tmax, r.lambda_max), (tmin, r.lambda_min)] {
            assert!(common::in_bounds(&case, t));
            assert!(common::residual(&case, t, lam) < 1e-9);
        }
    }
    (g, a, b)
}

#[test]
fn every_half_space_is_supporting_for_random_robots() {
    // delta_k equals the brute-force support value for each normal: the offsets of (3.8)
    // generalised to per-cable limits and w_ext are exact.
    let mut r = common::rng(7);
    for (n, m) in [(2, 3), (2, 6), (3, 5), (4, 7), (5, 8), (6, 9)] {
        for k in 0..5 {
            let c = common::case(&mut r, n, m, k);
            let mut z = WrenchZonotope::new(n, m).unwrap();
            assert_eq!(
                z.compute(c.s.as_view(), &c.lo, &c.hi, Some(&c.w_ext))
                    .unwrap(),
                ZonotopeStatus::FullDimensional
            );
            assert_eq!(z.n_face_pairs(), wec_zonotope::binomial(m, n - 1));
            let mut nrm = vec![0.0; n];
            for h in 0..z.n_half_spaces() {
                let delta = z.half_space(h, &mut nrm).unwrap();
                let sup = support(&c.s, &c.lo, &c.hi, &c.w_ext, &nrm);
                assert!(
                    (delta - sup).abs() < 1e-9 * (1.0 + sup.abs()),
                    "n={n} m={m} face {h}: {delta} vs {sup}"
                );
            }
        }
    }
}

#[test]
fn parallel_and_duplicate_columns_are_deduplicated_and_wec_is_exact() {
    // Planar point mass, cables 0 and 1 identical (two cables on one anchor), cable 3 antiparallel
    // to cable 2: several hypercube vertices map to one zonotope vertex.
    let s =
        DMatrix::from_column_slice(2, 5, &[1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, -1.0, -0.6, -0.8]);
    let lo = [5.0, 10.0, 2.0, 3.0, 1.0];
    let hi = [20.0, 30.0, 12.0, 9.0, 40.0];
    let mut z = WrenchZonotope::new(2, 5).unwrap();
    z.compute(s.as_view(), &lo, &hi, None).unwrap();
    // distinct directions: e_x, e_y, (-0.6, -0.8) -> 3 face pairs (not 5)
    assert_eq!(z.n_face_pairs(), 3);
    for d in [
        [1.0, 0.0],
        [0.0, 1.0],
        [1.0, 1.0],
        [-0.6, -0.8],
        [0.3, -2.0],
    ] {
        check_against_lp(&s, &lo, &hi, &[-20.0, 5.0], &d);
    }
}

#[test]
fn coplanar_generators_in_3d_give_unique_normals() {
    // Four columns in the x-y plane plus two off-plane: the x-y face is spanned by C(4,2) = 6
    // subsets; it must appear once.
    let s = DMatrix::from_column_slice(
        3,
        6,
        &[
            1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.7, 0.7, 0.0, -0.5, 0.8, 0.0, 0.1, 0.2, 1.0, -0.3, 0.1,
            -1.0,
        ],
    );
    let lo = [1.0; 6];
    let hi = [10.0, 20.0, 5.0, 8.0, 30.0, 15.0];
    let mut z = WrenchZonotope::new(3, 6).unwrap();
    z.compute(s.as_view(), &lo, &hi, None).unwrap();
    let mut nrm = [0.0; 3];
    let mut z_faces = 0;
    for h in 0..z.n_face_pairs() {
        z.half_space(h, &mut nrm).unwrap();
        if nrm[2].abs() > 1.0 - 1e-12 {
            z_faces += 1;
        }
    }
    assert_eq!(z_faces, 1);
    let mut r = common::rng(3);
    for _ in 0..50 {
        use rand::RngExt;
        let d = [
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
        ];
        let w = [
            r.random_range(-30.0..30.0),
            r.random_range(-30.0..30.0),
            r.random_range(-30.0..0.0),
        ];
        check_against_lp(&s, &lo, &hi, &w, &d);
    }
}

#[test]
fn rank_deficient_structure_matrix_is_degenerate_and_answered_exactly() {
    // Spatial point mass with all cables in the x-y plane: rank 2 in R^3.
    let s = DMatrix::from_column_slice(
        3,
        4,
        &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.6, -0.8, 0.0],
    );
    let (lo, hi) = ([1.0; 4], [10.0; 4]);
    let mut z = WrenchZonotope::new(3, 4).unwrap();
    assert_eq!(
        z.compute(s.as_view(), &lo, &hi, None).unwrap(),
        ZonotopeStatus::Degenerate { rank: 2 }
    );
    // In-plane direction: a proper segment. Off-plane component: line misses unless through plane.
    let (g, _, _) = check_against_lp(&s, &lo, &hi, &[0.0; 3], &[1.0, 0.5, 0.0]);
    assert_eq!(g.zonotope, ZonotopeStatus::Degenerate { rank: 2 });
    // [S d] has rank 2 < 3 here: the facet walk has no starting facet and hands over.
    let mut direct = DirectWec::new(3, 4).unwrap();
    let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
    direct
        .solve_wec(
            s.as_view(),
            &lo,
            &hi,
            None,
            &[1.0, 0.5, 0.0],
            &mut a,
            &mut b,
        )
        .unwrap();
    assert_eq!(direct.last_path(), DirectPath::Simplex);
    assert!(g.lambda_max > g.lambda_min);
    let (g, _, _) = check_against_lp(&s, &lo, &hi, &[0.0, 0.0, -5.0], &[0.0, 0.0, 1.0]);
    // S tau has no z component, so S tau + w_ext = (0, 0, lambda) only at lambda = -5, and the
    // planar part S tau = 0 is feasible (cables 0 and 2 cancel; 1 and 3 balance with 0/2)
    assert!(
        (g.lambda_max + 5.0).abs() < 1e-9 && (g.lambda_min + 5.0).abs() < 1e-9,
        "{g:?}"
    );
    check_against_lp(&s, &lo, &hi, &[0.0, 0.0, -5.0], &[1.0, 0.0, 0.0]);
    // membership of the origin (w_ext = 0): S tau = 0 needs tau2 = tau0 + 0.6 tau3 and
    // tau1 = 0.8 tau3, feasible in [1, 10] (e.g. tau3 = 5, tau1 = 4, tau0 = 2, tau2 = 5)
    let m = z.capacity_margin(None).unwrap();
    assert_eq!(
        m.status,
        wec_zonotope::MarginStatus::Degenerate { feasible: true }
    );
    assert!(z.contains(None).unwrap());
    // (0, 0, 1) is never exertable
    assert!(!z.contains(Some(&[0.0, 0.0, 1.0])).unwrap());
}

#[test]
fn zero_width_ranges_and_zero_columns_are_fixed_contributions() {
    let s = DMatrix::from_column_slice(
        2,
        5,
        &[1.0, 0.2, -0.3, 1.0, -1.0, -0.1, 0.0, 0.0, 0.4, -1.0],
    );
    let lo = [5.0, 10.0, 7.0, 3.0, 1.0];
    let hi = [20.0, 10.0, 7.0, 9.0, 40.0];
    let mut z = WrenchZonotope::new(2, 5).unwrap();
    assert_eq!(
        z.compute(s.as_view(), &lo, &hi, None).unwrap(),
        ZonotopeStatus::FullDimensional
    );
    // only cables 0 and 4 are generators (1, 2 have zero width, 3 is a zero column)
    assert_eq!(z.n_face_pairs(), 2);
    for d in [[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [-0.2, 0.9]] {
        check_against_lp(&s, &lo, &hi, &[3.0, -5.0], &d);
    }
    // all ranges zero: a single point -> degenerate rank 0
    let mut z = WrenchZonotope::new(2, 5).unwrap();
    assert_eq!(
        z.compute(s.as_view(), &lo, &lo, None).unwrap(),
        ZonotopeStatus::Degenerate { rank: 0 }
    );
}

#[test]
fn direction_parallel_to_a_face_through_an_edge() {
    // Square zonotope [0,10]^2 (two orthogonal cables), direction along e_x through y = 0:
    // the line lies on the bottom edge; lambda in [0, 10].
    let s = DMatrix::from_column_slice(2, 2, &[1.0, 0.0, 0.0, 1.0]);
    let (g, a, b) = check_against_lp(&s, &[0.0, 0.0], &[10.0, 10.0], &[0.0, 0.0], &[1.0, 0.0]);
    assert!((g.lambda_max - 10.0).abs() < 1e-12 && g.lambda_min.abs() < 1e-12);
    assert!((a[0] - 10.0).abs() < 1e-12 && a[1].abs() < 1e-12 && b[0].abs() < 1e-12);
}

#[test]
fn invalid_input_is_a_typed_error() {
    use wec_zonotope::{Input, WecError};
    let s = DMatrix::from_column_slice(2, 3, &[1.0, 0.0, 0.0, 1.0, -1.0, -1.0]);
    let mut z = WrenchZonotope::new(2, 3).unwrap();
    assert_eq!(
        WrenchZonotope::new(7, 8).unwrap_err(),
        WecError::UnsupportedSize { dof: 7, cables: 8 }
    );
    assert_eq!(
        WrenchZonotope::new(3, 2).unwrap_err(),
        WecError::UnsupportedSize { dof: 3, cables: 2 }
    );
    assert!(matches!(z.wec(&[1.0, 0.0]), Err(WecError::NotComputed)));
    assert_eq!(
        z.compute(s.as_view(), &[1.0; 2], &[2.0; 3], None)
            .unwrap_err(),
        WecError::SizeMismatch {
            input: Input::TensionMin,
            expected: 3,
            got: 2
        }
    );
    assert!(matches!(
        z.compute(s.as_view(), &[1.0, 5.0, 1.0], &[2.0; 3], None),
        Err(WecError::BoundsInverted { cable: 1, .. })
    ));
    let mut bad = s.clone();
    bad[(1, 2)] = f64::NAN;
    assert_eq!(
        z.compute(bad.as_view(), &[1.0; 3], &[2.0; 3], None)
            .unwrap_err(),
        WecError::NonFinite {
            input: Input::StructureMatrix,
            index: 5
        }
    );
    z.compute(s.as_view(), &[1.0; 3], &[2.0; 3], None).unwrap();
    assert_eq!(z.wec(&[0.0, 0.0]).unwrap_err(), WecError::ZeroDirection);
    assert!(matches!(
        z.wec(&[1.0]),
        Err(WecError::SizeMismatch {
            input: Input::Direction,
            ..
        })
    ));
    let wide = DMatrix::from_column_slice(2, 4, &[1.0, 0.0, 0.0, 1.0, -1.0, -1.0, 0.0, 0.0]);
    assert!(matches!(
        z.compute(wide.as_view(), &[1.0; 3], &[2.0; 3], None),
        Err(WecError::SizeMismatch {
            input: Input::StructureMatrix,
            ..
        })
    ));
}

#[test]
fn strided_views_are_accepted() {
    // S as every other column of a wider matrix (column stride 2 n)
    let big = DMatrix::from_fn(2, 8, |r, c| ((r * 8 + c) as f64 * 0.7).sin());
    let view = big.columns_with_step(0, 4, 1);
    let dense = DMatrix::from_fn(2, 4, |r, c| view[(r, c)]);
    let mut z1 = WrenchZonotope::new(2, 4).unwrap();
    let mut z2 = WrenchZonotope::new(2, 4).unwrap();
    z1.compute(view, &[1.0; 4], &[5.0; 4], None).unwrap();
    z2.compute(dense.as_view(), &[1.0; 4], &[5.0; 4], None)
        .unwrap();
    let (a, b) = (z1.wec(&[0.3, 1.0]).unwrap(), z2.wec(&[0.3, 1.0]).unwrap());
    assert_eq!(
        a.lambda_max.to_bits(),
        b.lambda_max.to_bits(),
        "bit-identical for strided and dense input"
    );
    assert_eq!(a.lambda_min.to_bits(), b.lambda_min.to_bits());
}
