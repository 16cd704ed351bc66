//! SUP-REQ-012: the supervisor cycle allocates nothing after construction, on every branch
//! (nominal, break cycle with ellipse planning, with the linear strategy (planar square: the
//! per-cycle `recovery-linear` step and the readiness LPs) or the fallback (prototype),
//! recovery, hold, invalid samples).
#![allow(unsafe_code, clippy::unwrap_used, clippy::expect_used)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use cdpr_drive_sim::{DriveSim, Publish, Scenario};
use cdpr_wire::{EncoderSample, TensionCommand};
use supervisor::wire::{decode_sample, encode_command};
use supervisor::{
    CycleInput, CycleOutput, Mode, OperatorRequest, RecoveryPlanners, Supervisor, SupervisorConfig,
};

struct Counting;
thread_local! {
    // Per thread: only the thread running the cycle is counted (libtest's own threads may
    // allocate at any time, which made a process-wide counter flaky).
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

#[test]
fn step_allocates_nothing_on_any_branch() {
    for name in [
        "stadium_camera_ellipse",
        "planar_square_linear",
        "prototype_2dof_break",
        "fault_nan_sample",
    ] {
        let p = format!(
            "{}/../../configs/scenarios/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let sc = Scenario::from_toml_path(p).unwrap();
        let robot = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
        let (params, safe) = supervisor::model::params_from_robot(&robot).unwrap();
        let mut sim = DriveSim::new(&robot, &sc, sc.seed).unwrap();
        let mut sup = Supervisor::new(
            params,
            SupervisorConfig::default(),
            &safe,
            RecoveryPlanners::from_robot(&robot),
        )
        .unwrap();
        let mut out = CycleOutput::default();
        let mut frame = EncoderSample::ZERO;
        let mut cmd: Option<TensionCommand> = None;
        let mut in_step = 0u64;
        let mut modes = Vec::with_capacity(16);
        for k in 0..(sc.duration_s * 1000.0) as u64 {
            let rep = sim.step(cmd.as_ref(), &mut frame);
            let (s, chk) = decode_sample(&frame);
            let mut input = if rep.publish == Publish::Skip {
                CycleInput::EMPTY
            } else {
                CycleInput::with_sample(s)
            };
            if let Some((_, c)) = input.sample.as_mut() {
                *c = chk;
            }
            if k == 10 {
                input.request = OperatorRequest::Arm;
            }
            let before = allocs();
            sup.step(&input, (rep.t_s * 1e9) as u64 + 200_000, &mut out);
            in_step += allocs() - before;
            if modes.last() != Some(&out.status.mode) && modes.len() < 16 {
                modes.push(out.status.mode);
            }
            cmd = Some(encode_command(
                &out.command,
                1,
                k + 1,
                0,
                params.config_hash,
            ));
        }
        println!(
            "{name}: modes {modes:?}, plan {:?}, allocations inside step: {in_step}",
            sup.plan().kind
        );
        if let Some(kind) = &sc.expected_recovery {
            assert_eq!(
                sup.plan().kind.name(),
                kind,
                "{name}: the branch under test ran"
            );
        }
        assert_eq!(in_step, 0, "{name}: the cycle allocated");
        if name != "fault_nan_sample" {
            assert!(
                modes.iter().any(|m| matches!(m, Mode::Hold(_))),
                "{name}: the break branch was exercised"
            );
        }
    }
}
