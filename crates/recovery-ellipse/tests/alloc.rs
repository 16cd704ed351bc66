//! The real-time calls do not allocate: landing selection (all strategies), the verified
//! `plan`, `sample(t)`, the feed-forward tensions and the exact verification, on the level
//! rectangle, the planar prototype (level and with a raised anchor) and a general layout
//! (anchors at different heights).
#![allow(unsafe_code)]
#![allow(clippy::unwrap_used, clippy::needless_range_loop, clippy::float_cmp)]
mod common;
use common::*;
use recovery_ellipse::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Only allocations of the measuring thread are counted (the test harness's own threads
    // may allocate concurrently). `const` init: reading it never allocates.
    static ACTIVE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn count() {
    if ACTIVE.with(std::cell::Cell::get) {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
    }
}

// SAFETY: forwards every call unchanged to the system allocator; only counts allocations.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count();
        // SAFETY: same layout contract as the caller's.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: `p` was allocated by `System` with layout `l`.
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        count();
        // SAFETY: forwarded unchanged.
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn hot_calls_do_not_allocate() {
    let spatial = stadium_planner(3);
    let planar = prototype_planner();
    let (pf, vf) = thesis_failure();
    let s = FailureState {
        position_in_world: pf,
        velocity_in_world: vf,
    };
    let sp = FailureState {
        position_in_world: [0.6, 0.8, 0.0],
        velocity_in_world: [0.3, 0.1, 0.0],
    };
    let plan = spatial.plan(&s, Strategy::Heuristic).plan.unwrap();
    // general layout (anchors at different heights, trapezoid footprint, D.13)
    let uneven = uneven_planner(3);
    let (pu, vu) = uneven_failure();
    let su = FailureState {
        position_in_world: pu,
        velocity_in_world: vu,
    };
    let uplan = uneven.plan(&su, Strategy::Heuristic).plan.unwrap();
    assert!(uneven.canonical().plane != [0.0; 3]);
    let pplan = planar.plan(&sp, Strategy::Barycenter).plan.unwrap();
    // planar prototype with A2 raised by 0.10 m (tilted anchor line, D.14)
    let mut tg = prototype();
    tg.anchors_in_world[1][1] += 0.10;
    let tilted = EllipsePlanner::new(tg, PlannerSettings::thesis(true)).unwrap();
    assert!(tilted.canonical().plane[0] != 0.0);
    let tplan = tilted.plan(&sp, Strategy::Barycenter).plan.unwrap();
    let mut out = [0.0; 4];
    let mut acc = 0.0;
    let mut before = 0;
    for k in 0..220 {
        if k == 20 {
            before = ALLOCS.load(Ordering::SeqCst); // after one full warm-up round
            ACTIVE.with(|a| a.set(true));
        }
        let t = f64::from(k) * 0.05;
        let (p, v, a) = plan.sample(t);
        acc += p[0] + v[1] + a[2];
        assert!(plan.feedforward_tensions(t, &mut out));
        assert!(pplan.feedforward_tensions(t, &mut out));
        assert!(tplan.feedforward_tensions(t, &mut out));
        let (p, v, a) = uplan.sample(t);
        acc += p[0] + v[1] + a[2];
        assert!(uplan.feedforward_tensions(t, &mut out));
        acc += out[0];
        if k % 20 == 0 {
            for st in [
                Strategy::Barycenter,
                Strategy::Heuristic,
                Strategy::ThreeVar,
            ] {
                acc += spatial.select_landing(&s, st).t_min_s;
                acc += planar.select_landing(&sp, st).t_min_s;
                acc += tilted.select_landing(&sp, st).t_min_s;
                acc += uneven.select_landing(&su, st).t_min_s;
            }
            acc += f64::from(u8::from(
                spatial.plan(&s, Strategy::Barycenter).status == PlanStatus::Feasible,
            ));
            acc += verify_plan(&plan, &spatial.verify_bounds(), 1e-3).max_tension_n;
            // the rescan path of a failing verification (too short: tensions out of bounds)
            let short = plan.with_duration(0.2 * plan.ellipse().duration_s);
            let rep = verify_plan(&short, &spatial.verify_bounds(), 1e-3);
            acc += f64::from(u8::from(rep.pass)) + rep.t_violation_s;
            acc += verify_plan(&pplan, &planar.verify_bounds(), 1e-3).min_tension_n;
            acc += verify_plan(&tplan, &tilted.verify_bounds(), 1e-3).min_tension_n;
            let tshort = tplan.with_duration(0.2 * tplan.ellipse().duration_s);
            acc += verify_plan(&tshort, &tilted.verify_bounds(), 1e-3).samples as f64;
            acc += f64::from(u8::from(
                tilted.plan(&sp, Strategy::ThreeVar).status == PlanStatus::Feasible,
            ));
            acc += f64::from(u8::from(
                uneven.plan(&su, Strategy::ThreeVar).status == PlanStatus::Feasible,
            ));
            acc += verify_plan(&uplan, &uneven.verify_bounds(), 1e-3).max_tension_n;
            let ushort = uplan.with_duration(0.2 * uplan.ellipse().duration_s);
            acc += verify_plan(&ushort, &uneven.verify_bounds(), 1e-3).samples as f64;
        }
    }
    ACTIVE.with(|a| a.set(false));
    let after = ALLOCS.load(Ordering::SeqCst);
    assert!(acc.is_finite());
    assert_eq!(
        after - before,
        0,
        "hot calls allocated {} times",
        after - before
    );
}
