//! The core's cycle allocates nothing for rigid-body robots, on every branch: nominal flight
//! with readiness (`Monitor`), the rigid braking and hold (`Recovery` / `Hold`,
//! `PlanKind::RigidBrake`, hold-pose candidates set), the scaled-back and least-squares wrench
//! (`Counters::wrench_clamps`), the fallback of a robot left with dof cables (`TooFewCables`)
//! and the safe stop (the drive's node reported dead during a braking). A per-thread counting allocator counts the allocations made inside
//! `Supervisor::step` only (the plant and the test's controller run outside the count).
#![allow(unsafe_code)]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(clippy::needless_range_loop, clippy::cast_lossless, clippy::float_cmp)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use common::{FlightLog, fly, holdable_pose, robot};
use supervisor::{RecoveryPlanners, Supervisor, SupervisorConfig};

struct Counting;
thread_local! {
    static THREAD_ALLOCS: Cell<u64> = const { Cell::new(0) };
}

fn count_alloc() {
    let _ = THREAD_ALLOCS.try_with(|c| c.set(c.get() + 1));
}

fn allocs() -> u64 {
    THREAD_ALLOCS.with(Cell::get)
}

// SAFETY: forwards every call to the system allocator unchanged; only counts allocations.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count_alloc();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        count_alloc();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// One flight; returns its log and the allocations made inside the core's steps.
fn counted_flight(
    name: &str,
    candidates: bool,
    start: Option<[f64; 6]>,
    scale: f64,
    cut: usize,
    t_end_s: f64,
    drive_dead_after_s: Option<f64>,
) -> (FlightLog, u64, u64) {
    let r = robot(name);
    let cfg = SupervisorConfig::default();
    let mut planners = RecoveryPlanners::from_robot(&r);
    if candidates {
        for c in 0..r.n_cables() {
            let (x, margin) = holdable_pose(&r, c, cfg.degraded_margin, 0.0);
            planners.set_hold_candidates(c, vec![(x, margin)]);
        }
    }
    let mut sup = Supervisor::new(&r, cfg, &[], planners).unwrap();
    let mut inside = 0u64;
    let mut steps = 0u64;
    let log = fly(
        &r,
        &mut sup,
        start,
        scale,
        Some(cut),
        1.0,
        t_end_s,
        |s, i, t, o| {
            let mut input = *i;
            if drive_dead_after_s.is_some_and(|d| t as f64 * 1e-9 > d) {
                // the adapter saw the drive's node die: the safe stop
                input.drive_alive = false;
            }
            let before = allocs();
            s.step(&input, t, o);
            inside += allocs() - before;
            steps += 1;
        },
    );
    (log, inside, steps)
}

/// Robot file, hold candidates set, start pose, flight scale, cut cable, flight end (s), time
/// after which the drive's node is reported dead (s).
type Case = (
    &'static str,
    bool,
    Option<[f64; 6]>,
    f64,
    usize,
    f64,
    Option<f64>,
);

#[test]
fn rigid_body_cycles_allocate_nothing_on_every_branch() {
    // the counter sees an allocation of this thread (the oracle works)
    let before = allocs();
    let probe: Vec<u64> = Vec::with_capacity(16);
    assert!(allocs() > before && probe.capacity() >= 16);
    let cfg = SupervisorConfig::default();
    let r2 = robot("ipanema_2.toml");
    let (start, _) = holdable_pose(&r2, 0, cfg.degraded_margin, 0.15);
    let cases: [Case; 4] = [
        // nominal flight, braking, hold
        ("ipanema_2.toml", false, Some(start), 0.15, 0, 3.0, None),
        // violent cut of the 20-3000 N robot: clamps, least squares, candidates
        ("ipanema_8.toml", true, None, 1.0, 0, 2.0, None),
        // 3 cables left for 3 DOF: the fallback
        ("planar_rigid_4.toml", false, None, 1.0, 0, 1.6, None),
        // the drive's node dies during the braking: the safe stop
        (
            "ipanema_2.toml",
            false,
            Some(start),
            0.15,
            0,
            1.6,
            Some(1.3),
        ),
    ];
    let mut modes: Vec<&str> = Vec::new();
    let mut kinds: Vec<&str> = Vec::new();
    let mut clamps = 0;
    for (name, candidates, start, scale, cut, t_end, dead) in cases {
        let (log, inside, steps) = counted_flight(name, candidates, start, scale, cut, t_end, dead);
        println!(
            "{name}: {steps} steps, {inside} allocations, modes {:?}, plans {:?}, {} clamps, selection {:?}",
            log.modes,
            log.plan_kinds,
            log.wrench_clamps,
            log.selection.map(|s| s.rigid)
        );
        assert!(steps > 1000, "{name}: the flight ran");
        assert_eq!(inside, 0, "{name}: the core allocated in its cycle");
        modes.extend(log.modes.iter());
        kinds.extend(log.plan_kinds.iter());
        clamps += log.wrench_clamps;
    }
    for m in ["Monitor", "Recovery", "Hold", "SafeStop"] {
        assert!(modes.contains(&m), "mode {m} not covered: {modes:?}");
    }
    for k in ["rigid_brake", "fallback"] {
        assert!(kinds.contains(&k), "plan {k} not covered: {kinds:?}");
    }
    assert!(clamps > 0, "the scaled-back wrench was not covered");
}
