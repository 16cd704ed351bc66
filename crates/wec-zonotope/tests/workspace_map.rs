//! The grid workspace map (SEW) against pointwise LP membership.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use nalgebra::DMatrix;
use wec_zonotope::{ClarabelWec, GridAxis, WecSolver, WecStatus, workspace_map};

fn model(p: &[f64]) -> Option<(DMatrix<f64>, Vec<f64>)> {
    // planar point mass, 1.5 kg under gravity -y, anchors on a 2 m square
    let anchors: [[f64; 2]; 4] = [[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]];
    let mut s = DMatrix::zeros(2, 4);
    for (c, a) in anchors.iter().enumerate() {
        let (dx, dy) = (a[0] - p[0], a[1] - p[1]);
        let l = dx.hypot(dy);
        if l < 1e-9 {
            return None;
        }
        s[(0, c)] = dx / l;
        s[(1, c)] = dy / l;
    }
    Some((s, vec![0.0, -1.5 * 9.81]))
}

#[test]
fn static_equilibrium_map_matches_pointwise_lp() {
    let axes = [
        GridAxis {
            min: -0.95,
            max: 0.95,
            steps: 9,
        },
        GridAxis {
            min: -0.95,
            max: 0.95,
            steps: 9,
        },
    ];
    let (lo, hi) = ([5.0; 4], [20.0; 4]);
    let map = workspace_map(&axes, 2, 4, &lo, &hi, None, 0.0, false, model).unwrap();
    assert_eq!(map.points.len(), 81);
    let mut lp = ClarabelWec::new(2, 4).unwrap();
    let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
    let mut inside = 0;
    for pt in &map.points {
        let (s, w) = model(&pt.pose[..2]).unwrap();
        // origin exertable <=> along any d the LP range contains 0
        let r = lp
            .solve_wec(s.as_view(), &lo, &hi, Some(&w), &[1.0, 0.3], &mut a, &mut b)
            .unwrap();
        let lp_in = r.status == WecStatus::Feasible;
        let ambiguous = r.status != WecStatus::Infeasible
            && (r.lambda_min.abs() < 1e-6 || r.lambda_max.abs() < 1e-6);
        if !ambiguous {
            assert_eq!(pt.feasible, lp_in, "pose {:?}", &pt.pose[..2]);
        }
        inside += usize::from(pt.feasible);
    }
    // the map is neither empty nor everything (tension limits cut the square)
    assert!(inside > 5 && inside < 81, "{inside}");
    assert!((map.feasible_fraction() - inside as f64 / 81.0).abs() < 1e-15);
}
