//! The per-cycle calls do not allocate after construction: a counting global
//! allocator (per thread) wraps the system allocator, each hot call runs in a
//! loop after a warm-up, and the count must not move.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(clippy::needless_range_loop, clippy::cast_lossless, clippy::float_cmp)]
#![allow(unsafe_code)]

mod common;
use cdpr_model::dynamics::{Dynamics, all_cables};
use cdpr_model::fk::{LeaveOneOutSolver, LmSolver, closed_form_fk};
use cdpr_model::kinematics::{Jacobian, Kinematics};
use cdpr_model::sim::{SimParams, Simulator};
use cdpr_model::tension::distribute_tensions;
use cdpr_model::winch::{motor_torques_into, tensions_into, winches};
use common::robot;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: every method forwards to the system allocator unchanged; the only
// extra work is incrementing a const-initialised thread-local counter, which
// does not allocate and cannot re-enter the allocator.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCS.with(Cell::get)
}

/// Run `f` 3 times as warm-up, then 200 times counting allocations.
fn assert_no_alloc(what: &str, mut f: impl FnMut(usize)) {
    for k in 0..3 {
        f(k);
    }
    let before = allocations();
    for k in 0..200 {
        f(k);
    }
    assert_eq!(allocations() - before, 0, "{what} allocated");
}

#[test]
fn counting_allocator_counts() {
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 16]);
    drop(v);
    assert!(allocations() > before);
}

#[test]
fn ik_structure_matrix_and_jacobian_do_not_allocate() {
    for name in common::ALL {
        let r = robot(name);
        let mut ik = Kinematics::new(&r);
        let mut jac = Jacobian::new(&r);
        let x0 = r.home_pose().to_vec();
        let mut x = x0.clone();
        let xi = vec![0.1; r.dof()];
        let mut acc = 0.0;
        assert_no_alloc("IK + S", |k| {
            x[0] = x0[0] + 1e-4 * k as f64;
            ik.update(&x).unwrap();
            let s = ik.structure_matrix();
            acc += s[(0, 0)] + ik.lengths_m()[0];
        });
        assert_no_alloc("J, J_dot", |_| {
            jac.update(&ik, &xi).unwrap();
            acc += jac.jacobian()[(0, 0)] + jac.jacobian_dot()[(0, 0)];
        });
        std::hint::black_box(acc);
    }
}

#[test]
fn fk_does_not_allocate() {
    let r = robot("spatial_cube_4");
    let mut ik = Kinematics::new(&r);
    ik.update(&[0.7, -1.1, -1.2]).unwrap();
    let l = ik.lengths_m().to_vec();
    let mut acc = 0.0;
    assert_no_alloc("closed-form FK", |_| {
        acc += closed_form_fk(&r, &[0, 1, 2], &l, None).position_in_world.x;
    });
    let r = robot("ipanema_8");
    let mut ik = Kinematics::new(&r);
    let x = [0.1, -0.1, 1.4, 0.05, -0.02, 0.1];
    ik.update(&x).unwrap();
    let l = ik.lengths_m().to_vec();
    let mut lm = LmSolver::new(&r);
    let mut out = [0.0; 6];
    let x0 = r.home_pose().to_vec();
    assert_no_alloc("LM FK", |_| {
        lm.solve(&l, 0xff, &x0, &mut out).unwrap();
    });
    let mut loo = LeaveOneOutSolver::new(&r);
    assert_no_alloc("leave-one-out FK", |_| {
        acc += loo.evaluate(&l, &x).unwrap().residual_m[0];
    });
    // the fixed-size point-mass path (planar and spatial), LM and leave-one-out
    for (name, x) in [
        ("planar_square_4", &[0.3, -0.2][..]),
        ("spatial_cube_4", &[0.7, -1.1, -1.2][..]),
    ] {
        let r = robot(name);
        let mut ik = Kinematics::new(&r);
        ik.update(x).unwrap();
        let l = ik.lengths_m().to_vec();
        let x0: Vec<f64> = x.iter().map(|v| v + 0.01).collect();
        let mut lm = LmSolver::new(&r);
        let mut out = vec![0.0; x.len()];
        assert_no_alloc("LM FK, point mass", |_| {
            lm.solve(&l, 0xf, &x0, &mut out).unwrap();
        });
        let mut loo = LeaveOneOutSolver::new(&r);
        assert_no_alloc("leave-one-out FK, point mass", |_| {
            acc += loo.evaluate(&l, &x0).unwrap().residual_m[0];
        });
    }
    std::hint::black_box(acc);
}

#[test]
fn dynamics_tension_estimate_and_distribution_do_not_allocate() {
    for name in ["prototype_2dof", "ipanema_8"] {
        let r = robot(name);
        let n = r.dof();
        let m = r.n_cables();
        let mut dy = Dynamics::new(&r);
        let x = r.home_pose().to_vec();
        let xi = vec![0.1; n];
        let xdd = vec![0.2; n];
        let mut tau = vec![0.0; m];
        let mut tq = vec![0.0; m];
        let fixed = vec![0.0; m];
        assert_no_alloc("tension estimate (6.42)", |_| {
            dy.estimate_tensions(&x, &xi, &xdd, &mut tau).unwrap();
        });
        assert_no_alloc("inverse dynamics", |_| {
            dy.inverse_dynamics(&x, &xi, &xdd, all_cables(m), &fixed, &mut tau, &mut tq)
                .unwrap();
        });
        let mut acc = vec![0.0; n];
        assert_no_alloc("platform acceleration (6.24)", |_| {
            dy.platform_acceleration(&xi, &tau, &mut acc).unwrap();
        });
        let ws = winches(&r);
        let (bd, bdd) = (vec![0.1; m], vec![0.2; m]);
        let mut est = vec![0.0; m];
        assert_no_alloc("winch equation (2.10), both directions", |_| {
            motor_torques_into(&ws[..m], &tau, &bd, &bdd, &mut tq).unwrap();
            tensions_into(&ws[..m], &tq, &bd, &bdd, &mut est).unwrap();
        });
        let mut ik = Kinematics::new(&r);
        ik.update(&x).unwrap();
        let mut w = vec![0.0; n];
        w[r.motion().point_dim() - 1] = 9.81 * r.mass_kg();
        assert_no_alloc("tension distribution", |_| {
            distribute_tensions(&r, &ik, &w, &mut tau).unwrap();
        });
    }
}

#[test]
fn simulator_step_does_not_allocate() {
    for name in ["prototype_2dof", "planar_rigid_4", "ipanema_8"] {
        let r = robot(name);
        let x = r.home_pose().to_vec();
        let mut sim = Simulator::new(
            &r,
            &x,
            &vec![0.0; r.dof()],
            &vec![30.0; r.n_cables()],
            SimParams::default(),
        )
        .unwrap();
        let tq = sim.torques_nm().to_vec();
        let mut pose = vec![0.0; r.dof()];
        assert_no_alloc("sim step", |k| {
            sim.set_torques(&tq).unwrap();
            sim.step();
            sim.pose(&mut pose).unwrap();
            if k == 100 {
                sim.cut_cable(0).unwrap();
            }
        });
    }
}

#[test]
fn lp_engine_and_matrix_distribution_do_not_allocate() {
    use cdpr_model::lp::{
        BoundedSimplex, LpMatrix, LpMethod, LpProblem, LpStatus, Objective, RangeRow,
    };
    use cdpr_model::tension::{DistributionMethod, DistributionStatus, TensionDistributor};
    // LP: 6 rows, 13 variables, a range row; optimal, feasibility-only and infeasible solves
    let (p, q) = (6, 13);
    let a: Vec<f64> = (0..p * q)
        .map(|k| ((k * 7919) % 101) as f64 / 50.0 - 1.0)
        .collect();
    let x0: Vec<f64> = (0..q).map(|j| 10.0 + j as f64).collect();
    let b: Vec<f64> = (0..p)
        .map(|i| (0..q).map(|j| a[j * p + i] * x0[j]).sum())
        .collect();
    let (lo, hi) = (vec![5.0; q], vec![40.0; q]);
    let c: Vec<f64> = (0..q).map(|j| (j as f64 - 6.0) / 6.0).collect();
    let g = vec![1.0; q];
    let mut lp = BoundedSimplex::new();
    let mut x = vec![0.0; q];
    let b_far: Vec<f64> = b.iter().map(|v| v + 1e4).collect();
    let mut seen = [false; 2];
    assert_no_alloc("lp solve", |k| {
        let objective = match k % 3 {
            0 => Objective::Maximize(&c),
            1 => Objective::Minimize(&c),
            _ => Objective::Feasibility,
        };
        let problem = LpProblem {
            a: LpMatrix::column_major(&a, p, q).unwrap(),
            b: if k % 5 == 4 { &b_far } else { &b },
            lo: &lo,
            hi: &hi,
            objective,
            range: (k % 2 == 0).then_some(RangeRow {
                g: &g,
                lo: 200.0,
                hi: f64::INFINITY,
            }),
        };
        let s = lp.solve(&problem, &mut x).unwrap();
        seen[usize::from(s.status == LpStatus::Infeasible)] = true;
    });
    assert!(seen[0] && seen[1], "both outcomes exercised");
    // the one-row closed form (with a range row the relaxed optimum meets or not) and the
    // warm start (one workspace, the data drifting between solves)
    let mut warm = BoundedSimplex::new();
    warm.set_warm_start(true);
    let mut paths = [false; 3];
    let mut bw = b.clone();
    assert_no_alloc("lp one-row and warm solves", |k| {
        let one_row = k % 2 == 0;
        let rows = if one_row { 1 } else { p };
        for (i, v) in bw.iter_mut().enumerate() {
            *v = b[i] * (1.0 + 1e-3 * (k % 7) as f64);
        }
        let problem = LpProblem {
            a: LpMatrix::column_major(&a[..rows * q], rows, q).unwrap(),
            b: &bw[..rows],
            lo: &lo,
            hi: &hi,
            objective: Objective::Maximize(&c),
            range: (k % 4 == 2).then_some(RangeRow {
                g: &g,
                lo: 200.0 + 100.0 * (k % 3) as f64,
                hi: f64::INFINITY,
            }),
        };
        let s = warm.solve(&problem, &mut x).unwrap();
        let slot = match s.method {
            LpMethod::OneRow => 0,
            LpMethod::Cold => 1,
            _ => 2,
        };
        paths[slot] = true;
    });
    assert!(paths.iter().all(|p| *p), "every path exercised: {paths:?}");
    // the range row alone (no equality row): the closed form over the variables and the slack
    let mut one_row = 0;
    assert_no_alloc("lp range row alone", |k| {
        let problem = LpProblem {
            a: LpMatrix::column_major(&a[..0], 0, q).unwrap(),
            b: &[],
            lo: &lo,
            hi: &hi,
            objective: Objective::Maximize(&c),
            range: Some(RangeRow {
                g: &g,
                lo: 200.0 + 100.0 * (k % 3) as f64,
                hi: f64::INFINITY,
            }),
        };
        let s = lp.solve(&problem, &mut x).unwrap();
        one_row += usize::from(s.method == LpMethod::OneRow);
    });
    assert!(one_row > 0, "the range-row closed form ran");
    // matrix-level distribution: closed form, improved closed form, exact fallback, infeasible
    let r = robot("ipanema_8");
    let (n, m) = (r.dof(), r.n_cables());
    let mut ik = Kinematics::new(&r);
    ik.update(r.home_pose()).unwrap();
    let lo: Vec<f64> = r.cables().iter().map(|c| c.tension_min_n).collect();
    let hi: Vec<f64> = r.cables().iter().map(|c| c.tension_max_n).collect();
    let mut dist = TensionDistributor::new(n, m).unwrap();
    let mut tau = vec![0.0; m];
    let mut methods = [false; 4];
    assert_no_alloc("matrix-level distribution", |k| {
        // scaled gravity wrench, from easy to impossible, and a 3-cable mask
        let mut w = [0.0; 6];
        w[2] = r.mass_kg() * 9.81 * [1.0, 30.0, 1e4][k % 3];
        let active = if k % 4 == 3 { 0b111 } else { all_cables(m) };
        let res = dist
            .distribute_slice(ik.structure_slice(), &lo, &hi, &w[..n], active, &mut tau)
            .unwrap();
        let slot = match (res.status, res.method) {
            (DistributionStatus::Infeasible, _) => 3,
            (_, DistributionMethod::ClosedForm) => 0,
            (_, DistributionMethod::ImprovedClosedForm) => 1,
            _ => 2,
        };
        methods[slot] = true;
    });
    assert!(
        methods[0] && methods[3],
        "closed form and infeasible exercised: {methods:?}"
    );
}
