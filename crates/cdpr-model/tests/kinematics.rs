//! Kinematics properties: IK then FK returns the pose, J against finite
//! differences of the pulley angles, J_dot against finite differences of J,
//! S tau against the wrench summed from first principles.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(clippy::needless_range_loop, clippy::cast_lossless, clippy::float_cmp)]

mod common;
use cdpr_model::fk::{FkStatus, LmSolver, closed_form_fk};
use cdpr_model::kinematics::{Jacobian, Kinematics, length_rates, pulley_angles_from_lengths};
use cdpr_model::rotation::{apply_twist, rotation_of_pose};
use common::{ALL, pose_from_unit, robot, twist_from};
use nalgebra::Vector3;
use proptest::prelude::*;

fn cfg() -> ProptestConfig {
    ProptestConfig {
        cases: 48,
        ..ProptestConfig::default()
    }
}

fn lengths(r: &cdpr_model::Robot, x: &[f64]) -> Vec<f64> {
    let mut ik = Kinematics::new(r);
    ik.update(x).unwrap();
    ik.lengths_m().to_vec()
}

proptest! {
    #![proptest_config(cfg())]

    /// Closed form (m = n cables of point masses): IK then FK returns the position.
    #[test]
    fn closed_form_fk_inverts_ik(u in prop::collection::vec(0.0f64..1.0, 6)) {
        for (name, cables) in [
            ("prototype_2dof", &[0usize, 1][..]),
            ("planar_square_4", &[0, 1][..]),
            ("spatial_cube_4", &[0, 1, 2][..]),
            ("spatial_cube_4", &[1, 2, 3][..]),
            ("stadium_camera", &[0, 1, 2][..]),
        ] {
            let r = robot(name);
            let x = pose_from_unit(&r, &u, 0.05, 0.0);
            let l = lengths(&r, &x);
            let fk = closed_form_fk(&r, cables, &l, None);
            prop_assert_eq!(fk.status, FkStatus::Solved, "{} {:?}", name, x);
            for k in 0..x.len() {
                let scale = 1.0 + x[k].abs();
                prop_assert!((fk.position_in_world[k] - x[k]).abs() < 1e-9 * scale,
                    "{}: {:?} vs {:?}", name, fk.position_in_world, x);
            }
        }
    }

    /// Least squares, every robot incl. the 6x8 rigid body: IK then FK from a
    /// perturbed warm start returns the pose.
    #[test]
    fn lm_fk_inverts_ik(u in prop::collection::vec(0.0f64..1.0, 6),
                        d in prop::collection::vec(-1.0f64..1.0, 6)) {
        for name in ALL {
            let r = robot(name);
            let x = pose_from_unit(&r, &u, 0.1, 0.3);
            let l = lengths(&r, &x);
            // warm start: 2 % of the box size and 0.05 rad away
            let size = (r.collision_box().max_in_world - r.collision_box().min_in_world).norm();
            let dx = twist_from(&r, &d, 0.02 * size / 3.0, 0.05);
            let mut x0 = vec![0.0; r.dof()];
            apply_twist(r.motion(), &x, &dx, &mut x0);
            let mut lm = LmSolver::new(&r);
            let mut xs = vec![0.0; r.dof()];
            let all = ((1u32 << r.n_cables()) - 1) as u16;
            let rep = lm.solve(&l, all, &x0, &mut xs).unwrap();
            prop_assert_eq!(rep.status, FkStatus::Solved, "{}", name);
            prop_assert!(rep.residual_rms_m < 1e-9 * size);
            let ra = rotation_of_pose(r.motion(), &x);
            let rb = rotation_of_pose(r.motion(), &xs);
            prop_assert!((ra - rb).abs().max() < 1e-7, "{} orientation", name);
            for k in 0..r.motion().point_dim() {
                prop_assert!((xs[k] - x[k]).abs() < 1e-7 * size, "{}: {:?} vs {:?}", name, xs, x);
            }
        }
    }

    /// J = d beta / d x: J xi equals the central difference of the pulley
    /// angles (2.2a) along the twist, and dL/dx = -S^T (virtual work).
    #[test]
    fn jacobian_matches_finite_differences(u in prop::collection::vec(0.0f64..1.0, 6),
                                           w in prop::collection::vec(-1.0f64..1.0, 6)) {
        for name in ALL {
            let r = robot(name);
            let x = pose_from_unit(&r, &u, 0.1, 0.5);
            let xi = twist_from(&r, &w, 1.0, 1.0);
            let mut ik = Kinematics::new(&r);
            ik.update(&x).unwrap();
            let mut jac = Jacobian::new(&r);
            jac.update(&ik, &xi).unwrap();
            let m = r.n_cables();
            let l0 = ik.lengths_m().to_vec();
            let h = 1e-6;
            let beta_at = |s: f64| {
                let d: Vec<f64> = xi.iter().map(|v| v * s).collect();
                let mut xp = vec![0.0; r.dof()];
                apply_twist(r.motion(), &x, &d, &mut xp);
                let mut b = vec![0.0; m];
                pulley_angles_from_lengths(&r, &l0, &lengths(&r, &xp), &mut b).unwrap();
                b
            };
            let (bp, bm) = (beta_at(h), beta_at(-h));
            let mut bd = vec![0.0; m];
            jac.pulley_rates(&xi, &mut bd).unwrap();
            let mut ld = vec![0.0; m];
            length_rates(&ik, &xi, &mut ld).unwrap();
            for i in 0..m {
                let fd = (bp[i] - bm[i]) / (2.0 * h);
                prop_assert!((fd - bd[i]).abs() < 1e-6 * (1.0 + fd.abs()), "{} cable {}: {} vs {}", name, i, fd, bd[i]);
                // beta_dot = -L_dot / r (2.2b)
                let rr = r.cables()[i].drum_radius_m;
                prop_assert!((bd[i] + ld[i] / rr).abs() < 1e-9 * (1.0 + bd[i].abs()));
            }
        }
    }

    /// J_dot equals the central difference of J along the motion x(t) with constant twist.
    #[test]
    fn jacobian_dot_matches_finite_differences(u in prop::collection::vec(0.0f64..1.0, 6),
                                               w in prop::collection::vec(-1.0f64..1.0, 6)) {
        for name in ALL {
            let r = robot(name);
            let x = pose_from_unit(&r, &u, 0.1, 0.5);
            let xi = twist_from(&r, &w, 1.0, 1.0);
            let jac_at = |s: f64| {
                let d: Vec<f64> = xi.iter().map(|v| v * s).collect();
                let mut xp = vec![0.0; r.dof()];
                apply_twist(r.motion(), &x, &d, &mut xp);
                let mut ik = Kinematics::new(&r);
                ik.update(&xp).unwrap();
                let mut j = Jacobian::new(&r);
                j.update(&ik, &xi).unwrap();
                j
            };
            let h = 1e-6;
            let (jp, jm, j0) = (jac_at(h), jac_at(-h), jac_at(0.0));
            for i in 0..r.n_cables() {
                for k in 0..r.dof() {
                    let fd = (jp.j(i, k) - jm.j(i, k)) / (2.0 * h);
                    let scale = 1.0 + fd.abs() + j0.j(i, k).abs();
                    prop_assert!((fd - j0.jdot(i, k)).abs() < 1e-5 * scale,
                        "{} ({}, {}): fd {} vs {}", name, i, k, fd, j0.jdot(i, k));
                }
            }
        }
    }

    /// S tau equals the force and moment summed from the cable geometry.
    #[test]
    fn structure_matrix_reproduces_wrench(u in prop::collection::vec(0.0f64..1.0, 6),
                                          t in prop::collection::vec(0.0f64..100.0, 12)) {
        for name in ALL {
            let r = robot(name);
            let x = pose_from_unit(&r, &u, 0.1, 0.5);
            let mut ik = Kinematics::new(&r);
            ik.update(&x).unwrap();
            let m = r.n_cables();
            let rot = rotation_of_pose(r.motion(), &x);
            let p = if r.motion().point_dim() == 2 { Vector3::new(x[0], x[1], 0.0) } else { Vector3::new(x[0], x[1], x[2]) };
            let mut f = Vector3::zeros();
            let mut mo = Vector3::zeros();
            for (i, c) in r.cables().iter().enumerate() {
                let b = p + rot * c.attachment_in_platform;
                let dir = (c.anchor_in_world - b).try_normalize(1e-12).unwrap();
                f += dir * t[i];
                mo += (b - p).cross(&(dir * t[i]));
            }
            let mut w = vec![0.0; r.dof()];
            ik.wrench_from_tensions(&t[..m], &mut w).unwrap();
            let s = ik.structure_matrix();
            let expect: Vec<f64> = match r.dof() {
                2 => vec![f.x, f.y],
                3 if r.motion().is_rigid() => vec![f.x, f.y, mo.z],
                3 => vec![f.x, f.y, f.z],
                _ => vec![f.x, f.y, f.z, mo.x, mo.y, mo.z],
            };
            for k in 0..r.dof() {
                let via_view: f64 = (0..m).map(|i| s[(k, i)] * t[i]).sum();
                prop_assert!((w[k] - expect[k]).abs() < 1e-9 * (1.0 + expect[k].abs()), "{}", name);
                prop_assert!((via_view - expect[k]).abs() < 1e-9 * (1.0 + expect[k].abs()));
            }
        }
    }
}

/// The thesis' planar formulas (6.1)-(6.5), (6.13) for the prototype at SP.
#[test]
fn prototype_matches_thesis_formulas_at_sp() {
    let r = robot("prototype_2dof");
    let (xp, yp) = (0.65, 0.85);
    let mut ik = Kinematics::new(&r);
    ik.update(&[xp, yp]).unwrap();
    let mut jac = Jacobian::new(&r);
    jac.update(&ik, &[0.0, 0.0]).unwrap();
    let rr = 0.03825;
    for (i, (ax, ay)) in [(0.43, 1.13), (0.865, 1.13)].into_iter().enumerate() {
        let l = ((xp - ax) * (xp - ax) + (yp - ay) * (yp - ay)).sqrt();
        assert!((ik.lengths_m()[i] - l).abs() < 1e-12);
        let phi = (ay - yp).atan2(ax - xp);
        let s = ik.structure_matrix();
        assert!((s[(0, i)] - phi.cos()).abs() < 1e-12 && (s[(1, i)] - phi.sin()).abs() < 1e-12);
        assert!((jac.j(i, 0) - (ax - xp) / (rr * l)).abs() < 1e-12);
        assert!((jac.j(i, 1) - (ay - yp) / (rr * l)).abs() < 1e-12);
    }
}

/// Unreachable lengths give a typed outcome, not a panic.
#[test]
fn closed_form_reports_unreachable_lengths() {
    let r = robot("prototype_2dof");
    // anchors 0.435 m apart: lengths 0.1 and 0.1 cannot meet
    let fk = closed_form_fk(&r, &[0, 1], &[0.1, 0.1, 0.5], None);
    assert_eq!(fk.status, FkStatus::Unreachable);
    let fk = closed_form_fk(&r, &[0, 0], &[0.3, 0.3, 0.5], None);
    assert_eq!(fk.status, FkStatus::Unsupported);
    let rb = robot("ipanema_8");
    let fk = closed_form_fk(&rb, &[0, 1, 2, 3, 4, 5], &[1.0; 8], None);
    assert_eq!(fk.status, FkStatus::Unsupported);
}

/// (2.2a) and its inverse round-trip, with the sign of the thesis: winding in
/// (shorter cable) is a positive angle.
#[test]
fn pulley_angles_round_trip_with_thesis_sign() {
    use cdpr_model::kinematics::lengths_from_pulley_angles;
    let r = robot("prototype_2dof");
    let l0 = [0.5, 0.6, 0.7];
    let l = [0.45, 0.65, 0.7];
    let mut beta = [0.0; 3];
    pulley_angles_from_lengths(&r, &l0, &l, &mut beta).unwrap();
    assert!(beta[0] > 0.0 && beta[1] < 0.0 && beta[2] == 0.0);
    assert!((beta[0] - 0.05 / 0.03825).abs() < 1e-12);
    let mut back = [0.0; 3];
    lengths_from_pulley_angles(&r, &l0, &beta, &mut back).unwrap();
    for i in 0..3 {
        assert!((back[i] - l[i]).abs() < 1e-15);
    }
    assert!(pulley_angles_from_lengths(&r, &l0, &l[..2], &mut beta).is_err());
}
