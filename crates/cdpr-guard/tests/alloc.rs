//! SUP-REQ-012: the supervisor cycle allocates nothing after construction, on every branch
//! (nominal, break cycle with ellipse planning, with the linear strategy (planar square: the
//! per-cycle `recovery-linear` step and the readiness LPs; prototype, cut at 1.1 s: the
//! break-cycle admission by prediction, braking and the landing law to the safe point; the
//! point-mass fallback: prototype, cut at 1.8 s, the linear flow refused by its prediction;
//! the prototype as built, `thesis_test_a`: the counterweight's release found by the force
//! balance, then the linear flow), recovery, hold, invalid samples).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cdpr_drive_sim::{DriveSim, Publish, Scenario};
use cdpr_guard::wire::{decode_sample, encode_command};
use cdpr_wire::{EncoderSample, TensionCommand};
use supervisor::{
    CycleInput, CycleOutput, Mode, OperatorRequest, RecoveryPlanners, Supervisor, SupervisorConfig,
};

mod counting_alloc;
use counting_alloc::allocs;

#[test]
fn step_allocates_nothing_on_any_branch() {
    // the counter sees this thread's allocations (so a zero below means something)
    let a = allocs();
    let probe: Vec<u64> = std::hint::black_box(Vec::with_capacity(16));
    assert!(allocs() > a && probe.capacity() >= 16);
    for name in [
        "stadium_camera_ellipse",
        "planar_square_linear",
        "prototype_2dof_break",
        "prototype_2dof_late_break",
        "thesis_test_a",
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
            &robot,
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
        if name == "prototype_2dof_late_break" {
            // the fallback's approach flies past the end of this short scenario
            assert_eq!(
                sup.plan().kind.name(),
                "fallback",
                "{name}: the fallback ran"
            );
            assert!(
                modes.iter().any(|m| matches!(m, Mode::Recovery(_))),
                "{name}: the break branch was exercised"
            );
        } else if name != "fault_nan_sample" {
            assert!(
                modes.iter().any(|m| matches!(m, Mode::Hold(_))),
                "{name}: the break branch was exercised"
            );
        }
    }
}
