//! Proofs by sampling: the conservative bounds (5.17) enclose the exact pseudo-tensions on
//! thousands of random elliptical trajectories; pseudo-tensions equal inverse dynamics; the
//! trajectory meets its boundary conditions; T_min is the bound crossing.
#![allow(clippy::unwrap_used, clippy::needless_range_loop, clippy::float_cmp)]
mod common;
use common::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use recovery_ellipse::ellipse::{bound_coeffs, t_lower, t_upper};
use recovery_ellipse::*;

fn random_in(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// Random failure state and landing point in the canonical frame of `pl`.
fn random_case(
    rng: &mut ChaCha8Rng,
    c: &Canonical,
    z_hi: f64,
) -> ([f64; 3], [f64; 3], [f64; 3], f64) {
    let mut pf = [0.0; 3];
    let mut pc = [0.0; 3];
    let mut vf = [0.0; 3];
    for i in 0..3 {
        if c.planar && i == 1 {
            continue;
        }
        let (lo, hi) = if i == 2 {
            (c.lo[2], z_hi)
        } else {
            (c.lo[i], c.hi[i])
        };
        pf[i] = random_in(rng, lo, hi);
        pc[i] = random_in(rng, lo, hi);
        vf[i] = random_in(rng, -15.0, 15.0) * if c.planar { 0.1 } else { 1.0 };
    }
    let t = random_in(rng, 0.3, 40.0);
    (pf, vf, pc, t)
}

#[test]
fn bounds_enclose_exact_pseudo_tensions_on_random_ellipses() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut checked = 0usize;
    for case in 0..5 {
        let pl = if case < 4 {
            stadium_planner(case)
        } else {
            prototype_planner()
        };
        let c = *pl.canonical();
        for _ in 0..1500 {
            let (pf, vf, pc, t) = random_case(&mut rng, &c, pl.limits().z_hi);
            let e = Ellipse::through(pf, vf, pc, c.g, t).unwrap();
            let bc: [BoundCoeffs; 3] =
                core::array::from_fn(|j| bound_coeffs(&c, j, pc, e.r, e.omega));
            let lower = |j: usize| bc[j].a + bc[j].b / t + bc[j].c / (t * t);
            let upper = |j: usize| bc[j].a_star - bc[j].b / t - bc[j].c / (t * t);
            for k in 0..=400 {
                let tk = t * f64::from(k) / 400.0;
                let (p, _, a) = e.state(tk);
                let kk = c.pseudo_tensions(p, a);
                for j in 0..c.n_active {
                    let scale = 1e-9 * (1.0 + lower(j).abs() + upper(j).abs());
                    assert!(
                        kk[j] >= lower(j) - scale,
                        "k_{j} = {} < e_j = {}",
                        kk[j],
                        lower(j)
                    );
                    assert!(
                        kk[j] <= upper(j) + scale,
                        "k_{j} = {} > e*_j = {}",
                        kk[j],
                        upper(j)
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 5_000_000);
}

#[test]
fn pseudo_tensions_equal_inverse_dynamics() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for case in 0..5 {
        let pl = if case < 4 {
            stadium_planner(case)
        } else {
            prototype_planner()
        };
        let c = *pl.canonical();
        for _ in 0..2000 {
            let (p, _, _, _) = random_case(&mut rng, &c, pl.limits().z_hi);
            let mut a = [
                random_in(&mut rng, -5.0, 5.0),
                random_in(&mut rng, -5.0, 5.0),
                random_in(&mut rng, -5.0, 5.0),
            ];
            if c.planar {
                a[1] = 0.0;
            }
            let tau = tensions_canonical(&c, p, a).unwrap();
            let k = c.pseudo_tensions(p, a);
            for j in 0..c.n_active {
                let tj = c.tension_from_pseudo(j, p, k[j]);
                assert!(
                    (tj - tau[j]).abs() <= 1e-8 * (1.0 + tau[j].abs()),
                    "{tj} vs {}",
                    tau[j]
                );
            }
            // and S tau reproduces m (a - g) in world
            let (pw, aw) = (c.to_world(p), c.vec_to_world(a));
            let mut f = [0.0; 3];
            for j in 0..c.n_active {
                let d: [f64; 3] = core::array::from_fn(|i| c.anchors_world[j][i] - pw[i]);
                let rho = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                for i in 0..3 {
                    f[i] += tau[j] * d[i] / rho;
                }
            }
            let gw = if c.planar {
                [0.0, -c.g, 0.0]
            } else {
                [0.0, 0.0, -c.g]
            };
            for i in 0..3 {
                assert!((f[i] - c.mass * (aw[i] - gw[i])).abs() < 1e-7 * (1.0 + f[i].abs()));
            }
        }
    }
}

#[test]
fn trajectory_meets_continuity_and_rest_conditions() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let c = *stadium_planner(3).canonical();
    for _ in 0..500 {
        let (pf, vf, pc, t) = random_case(&mut rng, &c, -3.6);
        let e = Ellipse::through(pf, vf, pc, c.g, t).unwrap();
        let (p0, v0, _) = e.state(0.0);
        let (p1, v1, a1) = e.state(t);
        for i in 0..3 {
            assert!((p0[i] - pf[i]).abs() < 1e-9 && (v0[i] - vf[i]).abs() < 1e-9);
            assert!((p1[i] - pc[i]).abs() < 1e-9 && v1[i].abs() < 1e-9 && a1[i].abs() < 1e-9);
        }
        // velocity and acceleration are the time derivatives (central differences)
        let h = 1e-5;
        let tk = t * rng.random::<f64>().clamp(0.01, 0.99);
        let (pm, vm, _) = e.state(tk - h);
        let (pp, vp, _) = e.state(tk + h);
        let (_, v, a) = e.state(tk);
        for i in 0..3 {
            assert!(((pp[i] - pm[i]) / (2.0 * h) - v[i]).abs() < 1e-5 * (1.0 + v[i].abs()));
            assert!(((vp[i] - vm[i]) / (2.0 * h) - a[i]).abs() < 1e-4 * (1.0 + a[i].abs()));
        }
    }
}

#[test]
fn t_min_is_where_the_binding_bound_meets_its_limit() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let pl = stadium_planner(3);
    let c = *pl.canonical();
    let kw = pl.limits().kw;
    let mut finite = 0;
    for _ in 0..3000 {
        let (pf, vf, pc, _) = random_case(&mut rng, &c, pl.limits().z_hi);
        let t = t_min(&c, kw, pf, vf, pc);
        if !t.is_finite() {
            continue;
        }
        finite += 1;
        let e = Ellipse::through(pf, vf, pc, c.g, t).unwrap();
        let bc: [BoundCoeffs; 3] = core::array::from_fn(|j| bound_coeffs(&c, j, pc, e.r, e.omega));
        let mut binding = f64::INFINITY;
        for b in &bc {
            let lo = b.a + b.b / t + b.c / (t * t);
            let hi = b.a_star - b.b / t - b.c / (t * t);
            assert!(lo >= kw.k_min - 1e-6 * kw.k_max && hi <= kw.k_max * (1.0 + 1e-9));
            binding = binding
                .min((lo - kw.k_min).abs())
                .min((kw.k_max - hi).abs());
            // the closed-form roots agree with the definition
            assert!(
                t_lower(b, kw.k_min) <= t * (1.0 + 1e-12)
                    && t_upper(b, kw.k_max) <= t * (1.0 + 1e-12)
            );
        }
        assert!(binding < 1e-6 * kw.k_max, "no bound is active at T_min");
        // brute force: sampled pseudo-tensions at T_min are inside the window
        for k in 0..=200 {
            let (p, _, a) = e.state(t * f64::from(k) / 200.0);
            for kj in c.pseudo_tensions(p, a) {
                assert!(kj >= kw.k_min - 1e-6 && kj <= kw.k_max + 1e-6);
            }
        }
    }
    assert!(finite > 300, "only {finite} finite cases");
}
