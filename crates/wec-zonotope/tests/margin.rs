//! Capacity margin against analytic values and sampling.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

mod common;

use nalgebra::DMatrix;
use rand::RngExt;
use wec_zonotope::{MarginStatus, WrenchZonotope};

#[test]
fn box_zonotope_margin_is_the_distance_to_the_nearest_side() {
    // Two orthogonal cables: the available set is [lo0, hi0] x [lo1, hi1] + w_ext.
    let s = DMatrix::from_column_slice(2, 2, &[1.0, 0.0, 0.0, 1.0]);
    let mut z = WrenchZonotope::new(2, 2).unwrap();
    z.compute(s.as_view(), &[0.0, 0.0], &[10.0, 4.0], Some(&[-6.0, -1.0]))
        .unwrap();
    // origin: x in [-6, 4], y in [-1, 3] -> nearest side y = -1 at distance 1 (face y >= -1)
    let r = z.capacity_margin(None).unwrap();
    assert_eq!(r.status, MarginStatus::Inside);
    assert!((r.margin - 1.0).abs() < 1e-12);
    let mut nrm = [0.0; 2];
    z.half_space(r.face.unwrap(), &mut nrm).unwrap();
    assert!((nrm[1] + 1.0).abs() < 1e-12, "active face normal {nrm:?}");
    // outside point: (6, 0) violates x <= 4 by 2
    let r = z.capacity_margin(Some(&[6.0, 0.0])).unwrap();
    assert_eq!(r.status, MarginStatus::Outside);
    assert!((r.margin + 2.0).abs() < 1e-12);
    assert!(!z.contains(Some(&[6.0, 0.0])).unwrap());
    assert!(z.contains(Some(&[4.0, 3.0])).unwrap());
    // force-only margin measured along x with y held: distance to x sides = min(6, 4) = 4
    let r = z.capacity_margin_subspace(None, &[true, false]).unwrap();
    assert!((r.margin - 4.0).abs() < 1e-12);
}

#[test]
fn margin_ball_is_inside_and_touches_the_boundary() {
    // For random 3-DOF robots: every point at distance < margin from the origin is inside,
    // and the point at distance margin * (1 + 1e-6) along the active normal is outside.
    let mut r = common::rng(11);
    let mut inside_cases = 0;
    for k in 0..200 {
        let c = common::case(&mut r, 3, 6, k);
        let mut z = WrenchZonotope::new(3, 6).unwrap();
        z.compute(c.s.as_view(), &c.lo, &c.hi, Some(&c.w_ext))
            .unwrap();
        let res = z.capacity_margin(None).unwrap();
        if res.status != MarginStatus::Inside {
            assert!(!z.contains(Some(&[0.0; 3])).unwrap() || res.margin > -1e-9);
            continue;
        }
        inside_cases += 1;
        for _ in 0..20 {
            let v: [f64; 3] = [
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
            ];
            let nv = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let p = v.map(|x| x / nv * res.margin * 0.999);
            assert!(z.contains(Some(&p)).unwrap());
        }
        let mut nrm = [0.0; 3];
        z.half_space(res.face.unwrap(), &mut nrm).unwrap();
        let p = nrm.map(|x| x * (res.margin * (1.0 + 1e-6) + 1e-9));
        assert!(!z.contains(Some(&p)).unwrap());
    }
    assert!(inside_cases > 50);
}
