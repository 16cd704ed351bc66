//! `DriveSim::step` allocates nothing after construction (counting global allocator, on the
//! test's own thread: the harness's threads may allocate meanwhile), for point masses and
//! rigid bodies (planar and spatial).
#![allow(unsafe_code, clippy::unwrap_used)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Counting is on for this thread only (the test harness's own threads may allocate).
    static COUNT_HERE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn count() {
    if COUNT_HERE.with(std::cell::Cell::get) {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: forwards every call to the system allocator unchanged; only counts allocations.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: same contract as the caller's
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        count();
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
    // every fault kind except exit happens inside the measured window: cut + duplicate +
    // drop + bit flip + wrong hash + bad values + new session from the shipped files, and
    // an inline scenario with two cuts, slip, reorder, a timestamp step and a restart
    let inline = r#"
name = "alloc_faults"
robot = "../robots/planar_square_4.toml"
duration_s = 2.0
[trajectory]
waypoints = [{ t_s = 0.2, position_m = [0.0, 0.0] }, { t_s = 1.8, position_m = [0.2, 0.3] }]
[[faults]]
at_s = 0.3
kind = "slip_cable"
cable = 0
factor = 0.7
[[faults]]
at_s = 0.4
kind = "reorder"
count = 3
[[faults]]
at_s = 0.5
kind = "bad_value"
field = "t_mono_ns"
cable = 0
value = "step:-0.1"
count = 2
[[faults]]
at_s = 0.6
kind = "restart"
duration_s = 0.02
[[faults]]
at_s = 0.8
kind = "cut_cable"
cable = 1
[[faults]]
at_s = 1.0
kind = "cut_cable"
cable = 3
[[faults]]
at_s = 1.2
kind = "stall"
duration_s = 0.01
"#;
    for name in [
        "planar_square_linear",
        "fault_duplicate_gap",
        "fault_nan_sample",
        "ipanema_2_rotate_cut",
        "planar_rigid_5_rotate_cut",
        "inline",
    ] {
        let sc = if name == "inline" {
            Scenario::from_toml_str(inline, name, &root).unwrap()
        } else {
            Scenario::from_toml_path(root.join(format!("{name}.toml"))).unwrap()
        };
        let robot = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
        let mut sim = DriveSim::new(&robot, &sc, 1).unwrap();
        let mut s = EncoderSample::ZERO;
        sim.step(None, &mut s);
        COUNT_HERE.with(|c| c.set(true));
        let before = ALLOCS.load(Ordering::Relaxed);
        let mut ok = 0u32;
        while sim.t_s() < sc.duration_s - 1e-9 {
            let rep = sim.step(None, &mut s);
            ok += u32::from(s.validate().is_ok());
            if rep.late {
                ok += u32::from(sim.late_sample().validate().is_ok());
            }
        }
        let after = ALLOCS.load(Ordering::Relaxed);
        COUNT_HERE.with(|c| c.set(false));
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
