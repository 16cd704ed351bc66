//! The per-cycle call `LinearRecovery::step` with a sector table attached (braking,
//! landing search, landing law, hold at the safe point) does not allocate: a counting
//! global allocator. Plant: `cdpr_model::sim::Simulator` with ideal tension sources.
#![allow(unsafe_code)]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use cdpr_model::Robot;
use cdpr_model::sim::{SimParams, Simulator};
use recovery_linear::{
    ConnectingPathMethod, LandingStatus, LinearRecovery, PlatformState, RecoverySettings,
    ScenarioAnalyzer, SectorTable,
};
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

fn config(name: &str) -> Robot {
    Robot::from_toml_path(format!(
        "{}/../../configs/robots/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// Runs a recovery to rest at the safe point; returns the allocations inside `step`
/// and which landing states were seen at the end of a cycle (planning, flying, at the SP).
fn count_in_steps(name: &str, broken: usize, x0: &[f64], v0: &[f64]) -> (usize, [bool; 3]) {
    let robot = config(name);
    let planar = robot.motion().is_planar();
    let mut an = ScenarioAnalyzer::new(&robot, &[broken], None).unwrap();
    let sp = an
        .safe_point_with_clearance(if planar { 15 } else { 7 }, 0.2)
        .unwrap()
        .position_in_world_m;
    let mut settings = RecoverySettings::new(sp);
    if planar {
        settings.method = ConnectingPathMethod::QuadrantRule { v_max_m_s: 1.5 };
        settings.radial_force_max_n = Some(5.0);
    }
    let table = if planar {
        SectorTable::compute(&robot, &[broken], &settings, 72, 1, 0.01).unwrap()
    } else {
        SectorTable::compute(&robot, &[broken], &settings, 24, 1, 0.025).unwrap()
    };
    let mut planner = LinearRecovery::new(&robot, &[broken], settings).unwrap();
    planner.attach_sector_table(table).unwrap();
    let dof = robot.dof();
    let m = robot.n_cables();
    let mut tau = vec![0.0; m];
    let mut sim = Simulator::new(&robot, x0, v0, &vec![1.0; m], SimParams::default()).unwrap();
    sim.cut_cable(broken).unwrap();
    let (mut x, mut v) = (vec![0.0; dof], vec![0.0; dof]);
    let mut seen = [false; 3];
    let mut allocs = 0;
    for _ in 0..15_000 {
        sim.pose(&mut x).unwrap();
        sim.twist(&mut v).unwrap();
        let st = PlatformState::from_slices(&x, &v).unwrap();
        let before = ALLOCS.load(Ordering::Relaxed);
        COUNTING.with(|c| c.set(true));
        let r = planner.step(&st, &mut tau);
        COUNTING.with(|c| c.set(false));
        allocs += ALLOCS.load(Ordering::Relaxed) - before;
        r.unwrap();
        match planner.report().landing {
            LandingStatus::Planning => seen[0] = true,
            LandingStatus::Flying { .. } => seen[1] = true,
            LandingStatus::AtSafePoint => seen[2] = true,
            _ => {}
        }
        sim.set_ideal_tensions(Some(&tau)).unwrap();
        sim.run_steps(10);
    }
    (allocs, seen)
}

#[test]
fn landing_cycle_is_allocation_free() {
    for (name, broken, x0, v0) in [
        ("prototype_2dof", 2, vec![0.55, 0.55], vec![0.45, -0.25]),
        (
            "spatial_cube_4",
            3,
            vec![1.18, -0.92, -1.16],
            vec![0.3, -0.1, -0.2],
        ),
    ] {
        let (allocs, seen) = count_in_steps(name, broken, &x0, &v0);
        assert_eq!(allocs, 0, "{name}: allocations inside step");
        // (the search usually succeeds on its first target, in the cycle the hold starts:
        // `Planning` is then never reported at the end of a cycle)
        assert!(
            seen[1] && seen[2],
            "{name}: landing flying / at the SP seen: {seen:?}"
        );
    }
}
