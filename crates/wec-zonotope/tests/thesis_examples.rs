//! Thesis chapter 3, example 2 (over-constrained planar point mass, Fig. 3.6): four cables on
//! the corners of a 2 m square centred at the origin, pose P = (0.5, 0.3) m, direction
//! theta = 3/4 pi, tau in [20, 70] N. Printed: w_max = 61.7 N, w_min = -34.5 N,
//! tau_max = [tau_max, tau_max, tau_min, 37 N], tau_min = [tau_min, 56 N, tau_max, tau_min].
//! The printed tension patterns fix the cable order: anchors clockwise from the top-left
//! corner, A1 = (-1, 1), A2 = (1, 1), A3 = (1, -1), A4 = (-1, -1) m.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use nalgebra::DMatrix;
use wec_zonotope::{ClarabelWec, TensionStatus, WecSolver, WecStatus, WrenchZonotope};

fn example2() -> (DMatrix<f64>, [f64; 2]) {
    let anchors: [[f64; 2]; 4] = [[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]];
    let p = [0.5, 0.3];
    let s = DMatrix::from_fn(2, 4, |r, c| {
        let (dx, dy) = (anchors[c][0] - p[0], anchors[c][1] - p[1]);
        [dx, dy][r] / dx.hypot(dy)
    });
    let th = 0.75 * std::f64::consts::PI;
    (s, [th.cos(), th.sin()])
}

#[test]
fn example2_wec_and_tension_configurations_match_the_thesis() {
    let (s, d) = example2();
    let (lo, hi) = ([20.0; 4], [70.0; 4]);
    let mut z = WrenchZonotope::new(2, 4).unwrap();
    z.compute(s.as_view(), &lo, &hi, None).unwrap();
    // The octagon of Fig. 3.6: 4 generators in the plane give 4 face pairs = 8 edges.
    assert_eq!(z.n_half_spaces(), 8);
    let (mut tmax, mut tmin) = ([0.0; 4], [0.0; 4]);
    let r = z.wec_with_tensions(&d, &mut tmax, &mut tmin).unwrap();
    assert_eq!(r.status, WecStatus::Feasible);
    assert_eq!(r.tensions, TensionStatus::Found);
    assert!((r.lambda_max - 61.7).abs() < 0.1, "w_max {}", r.lambda_max);
    assert!((r.lambda_min - -34.5).abs() < 0.1, "w_min {}", r.lambda_min);
    let expect_max = [70.0, 70.0, 20.0, 37.0];
    let expect_min = [20.0, 56.0, 70.0, 20.0];
    for i in 0..4 {
        // the thesis prints the free tensions rounded to 1 N
        assert!((tmax[i] - expect_max[i]).abs() < 0.5, "tau_max {tmax:?}");
        assert!((tmin[i] - expect_min[i]).abs() < 0.5, "tau_min {tmin:?}");
    }
    // S tau = lambda d exactly (no external wrench)
    for (tau, lam) in [(tmax, r.lambda_max), (tmin, r.lambda_min)] {
        for k in 0..2 {
            let w: f64 = (0..4).map(|i| s[(k, i)] * tau[i]).sum();
            assert!((w - lam * d[k]).abs() < 1e-10);
        }
    }
    // the fused WEC (no H-representation stored) gives the same extremes and configurations
    let mut fused = WrenchZonotope::new(2, 4).unwrap();
    let (mut fmax, mut fmin) = ([0.0; 4], [0.0; 4]);
    let f = fused
        .solve_wec(s.as_view(), &lo, &hi, None, &d, &mut fmax, &mut fmin)
        .unwrap();
    assert_eq!(f.status, WecStatus::Feasible);
    assert_eq!(f.tensions, TensionStatus::Found);
    assert!((f.lambda_max - 61.7).abs() < 0.1 && (f.lambda_min - -34.5).abs() < 0.1);
    for i in 0..4 {
        assert!(
            (fmax[i] - expect_max[i]).abs() < 0.5,
            "fused tau_max {fmax:?}"
        );
        assert!(
            (fmin[i] - expect_min[i]).abs() < 0.5,
            "fused tau_min {fmin:?}"
        );
    }
    // and the LP agrees
    let mut lp = ClarabelWec::new(2, 4).unwrap();
    let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
    let l = lp
        .solve_wec(s.as_view(), &lo, &hi, None, &d, &mut a, &mut b)
        .unwrap();
    assert!(
        (l.lambda_max - r.lambda_max).abs() < 1e-6 && (l.lambda_min - r.lambda_min).abs() < 1e-6
    );
}

#[test]
fn example2_with_the_thesis_rotated_frame_gives_the_same_answer() {
    // (3.3): S_d = R^T S, d = e1. Same WEC as direction d in the world frame.
    let (s, d) = example2();
    let rt = DMatrix::from_row_slice(2, 2, &[d[0], d[1], -d[1], d[0]]);
    let sd = &rt * &s;
    let mut z = WrenchZonotope::new(2, 4).unwrap();
    z.compute(sd.as_view(), &[20.0; 4], &[70.0; 4], None)
        .unwrap();
    let r = z.wec(&[1.0, 0.0]).unwrap();
    assert!((r.lambda_max - 61.7).abs() < 0.1 && (r.lambda_min - -34.5).abs() < 0.1);
}

/// Thesis example 1 (suspended, Fig. 3.4-3.5): anchors A(-1, 1, 0), B(0, 1, 0), C(1, -1, 0) m,
/// d = z, tau in [5, 35] N; printed w_max = 16 N, w_min = -12 N, tau_max = [35, 13, 20.5] N,
/// tau_min = [13.5, 5, 7.9] N. The pose and the mass are not printed. With m = n every wrench
/// has one tension vector, and tau_max = 2.6 tau_min forces w_ext along z: 2.6 w_min - w_max =
/// 1.6 w_z gives w_z = -29.5 N, i.e. a 3 kg end effector (the mass of ch. 4). Fitting the
/// pose to the printed tensions (least squares, outside this test) gives
/// P = (-0.4564, 0.6929, -0.8075) m. This test checks that at that pose and with m g = 3 * 9.81 N
/// the geometric method reproduces every printed value to its printed precision, i.e. that the
/// printed numbers are mutually consistent with (3.12)-(3.17); the pose is an inferred input.
#[test]
fn example1_is_consistent_with_a_3_kg_end_effector() {
    let anchors = [[-1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [1.0, -1.0, 0.0]];
    let p = [-0.4564, 0.6929, -0.8075];
    let s = DMatrix::from_fn(3, 3, |r, c| {
        let v: Vec<f64> = (0..3).map(|k| anchors[c][k] - p[k]).collect();
        v[r] / (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
    });
    let w_ext = [0.0, 0.0, -3.0 * 9.81];
    let mut z = WrenchZonotope::new(3, 3).unwrap();
    z.compute(s.as_view(), &[5.0; 3], &[35.0; 3], Some(&w_ext))
        .unwrap();
    // m = n: a parallelepiped, 3 face pairs
    assert_eq!(z.n_face_pairs(), 3);
    let (mut tmax, mut tmin) = ([0.0; 3], [0.0; 3]);
    let r = z
        .wec_with_tensions(&[0.0, 0.0, 1.0], &mut tmax, &mut tmin)
        .unwrap();
    assert_eq!(r.status, WecStatus::Feasible);
    assert!((r.lambda_max - 16.0).abs() < 0.5, "{r:?}");
    assert!((r.lambda_min - -12.0).abs() < 0.5, "{r:?}");
    let (emax, emin) = ([35.0, 13.0, 20.5], [13.5, 5.0, 7.9]);
    for i in 0..3 {
        assert!((tmax[i] - emax[i]).abs() < 0.06, "{tmax:?}");
        assert!((tmin[i] - emin[i]).abs() < 0.06, "{tmin:?}");
    }
}
