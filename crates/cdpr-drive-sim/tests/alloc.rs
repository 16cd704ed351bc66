//! `DriveSim::step` allocates nothing after construction (counting global allocator).
#![allow(unsafe_code, clippy::unwrap_used)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards every call to the system allocator unchanged; only counts allocations.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: same contract as the caller's
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn step_does_not_allocate() {
    use cdpr_drive_sim::{DriveSim, Scenario};
    use cdpr_wire::{EncoderSample, Frame};
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenarios");
    // cut + duplicate + bad values + new session all happen inside the measured window
    for name in [
        "planar_square_linear",
        "fault_duplicate_gap",
        "fault_nan_sample",
    ] {
        let sc = Scenario::from_toml_path(root.join(format!("{name}.toml"))).unwrap();
        let robot = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
        let mut sim = DriveSim::new(&robot, &sc, 1).unwrap();
        let mut s = EncoderSample::ZERO;
        sim.step(None, &mut s);
        let before = ALLOCS.load(Ordering::Relaxed);
        let mut ok = 0u32;
        while sim.t_s() < sc.duration_s - 1e-9 {
            sim.step(None, &mut s);
            ok += u32::from(s.validate().is_ok());
        }
        let after = ALLOCS.load(Ordering::Relaxed);
        assert_eq!(
            after - before,
            0,
            "{name}: {} allocations in {} steps",
            after - before,
            ok
        );
        assert!(ok > 1000);
    }
}
