//! The per-cycle call `LinearRecovery::step` (all phases) and the exact LP do
//! not allocate after construction: a counting global allocator.
#![allow(unsafe_code)]
#![allow(
    clippy::needless_range_loop,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic
)]

mod common;

use cdpr_model::lp::BoundedSimplex;
use common::{Plant, config};
use recovery_linear::{BoxLp, LinearRecovery, Phase, PlatformState, RecoverySettings};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // only allocations of the measuring thread count (tests run in parallel threads)
    static COUNTING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn count() {
    if COUNTING.with(std::cell::Cell::get) {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: forwards every call unchanged to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Steps a whole recovery with the plant, counting allocations inside `step` only.
fn count_in_steps(name: &str, broken: &[usize], x0: [f64; 3], v0: [f64; 3]) -> (usize, [bool; 3]) {
    let robot = config(name);
    let sp = robot
        .safe_points()
        .iter()
        .find(|p| p.name.contains(&format!("cable{}", broken[0])))
        .unwrap_or(&robot.safe_points()[0])
        .position_in_world;
    let mut planner =
        LinearRecovery::new(&robot, broken, RecoverySettings::new([sp.x, sp.y, sp.z])).unwrap();
    let plant = Plant::new(&robot, broken);
    let dof = robot.dof();
    let (mut x, mut v) = (x0, v0);
    let mut tau = vec![0.0; robot.n_cables()];
    let mut seen = [false; 3];
    let mut allocs = 0;
    for _ in 0..6000 {
        let st = PlatformState::from_slices(&x[..dof], &v[..dof]).unwrap();
        let before = ALLOCS.load(Ordering::Relaxed);
        COUNTING.with(|c| c.set(true));
        let ph = planner.step(&st, &mut tau).unwrap();
        COUNTING.with(|c| c.set(false));
        let a = ALLOCS.load(Ordering::Relaxed) - before;
        allocs += a;
        match ph {
            Phase::ConnectingPath => seen[0] = true,
            Phase::StraightLine => seen[1] = true,
            Phase::Hold => seen[2] = true,
            Phase::Infeasible => {}
        }
        let tq = plant.torques(&x, &v, &tau);
        plant.integrate(&mut x, &mut v, &tq, 1e-3);
    }
    (allocs, seen)
}

#[test]
fn step_does_not_allocate_in_any_phase() {
    let (a, seen) = count_in_steps(
        "planar_square_4_ch4",
        &[1],
        [0.378, 0.125, 0.0],
        [0.694, -0.251, 0.0],
    );
    assert_eq!(a, 0, "planar: {a} allocations in step");
    assert_eq!(seen, [true, true, true], "all three phases exercised");
    let (a, seen) = count_in_steps(
        "spatial_cube_4",
        &[3],
        [1.18, -0.92, -1.16],
        [1.3, -0.2, -1.1],
    );
    assert_eq!(a, 0, "spatial: {a} allocations in step");
    assert_eq!(seen, [true, true, true]);
}

#[test]
fn exact_lp_does_not_allocate() {
    let mut lp = BoxLp::with_vars(7);
    for j in 0..7 {
        lp.lo[j] = 1.0;
        lp.hi[j] = 10.0;
        lp.c[j] = (j as f64 * 0.7).sin();
    }
    lp.push_eq(&[1.0, -1.0, 0.5, 0.2, -0.3, 0.1, 0.9], 3.0);
    lp.push_eq(&[0.2, 0.4, -0.6, 1.0, 0.3, -0.8, 0.1], 1.0);
    lp.has_ineq = true;
    lp.g_ineq = [0.5, 0.5, 0.5, -0.5, -0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    lp.h_ineq = 4.0;
    let mut engine = BoundedSimplex::new();
    let _ = lp.solve_with(&mut engine).unwrap();
    let before = ALLOCS.load(Ordering::Relaxed);
    COUNTING.with(|c| c.set(true));
    let mut acc = 0.0;
    for _ in 0..1000 {
        acc += lp.solve_with(&mut engine).unwrap().objective;
    }
    COUNTING.with(|c| c.set(false));
    assert_eq!(ALLOCS.load(Ordering::Relaxed) - before, 0);
    assert!(acc.is_finite());
}
