//! SUP-REQ-012 for the daemon's own per-cycle code (issue 17): the tick wait
//! ([`cdpr_wire::SampleWaiter::wait_until`], timed out and woken by a sample) allocates
//! nothing; the sample receive and the cycle's step + command / status publishes over a real
//! iceoryx2 instance ([`cdpr_guard::daemon::cycle::CycleEmitter::step`] on the
//! `GuardEndpoint`) allocate nothing beyond iceoryx2 0.10's own allocation per loaned sample
//! (measured here on a separate publisher; a known limit of the transport, not of this code). Also the wait's contract: a timed-out wait returns only once its
//! deadline has passed, and a notification ends it early with `new_sample`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod counting_alloc;
mod harness;

use std::time::{Duration, Instant};

use cdpr_drive_sim::{DriveSim, Publish, Scenario};
use cdpr_guard::daemon::cycle::CycleEmitter;
use cdpr_guard::wire::decode_sample;
use cdpr_wire::{DriveEndpoint, EncoderSample, GuardEndpoint};
use counting_alloc::allocs;
use supervisor::{CycleInput, CycleOutput, RecoveryPlanners, Supervisor, SupervisorConfig};

#[test]
fn tick_wait_allocates_nothing_and_the_cycle_only_iceoryx2s_loans() {
    let a = allocs();
    let probe: Vec<u64> = std::hint::black_box(Vec::with_capacity(16));
    assert!(allocs() > a && probe.capacity() >= 16, "the counter counts");

    cdpr_wire::quiet_iceoryx2_logs();
    let sc = Scenario::from_toml_path(harness::config("scenarios/rel_flight.toml")).unwrap();
    let robot = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
    let (_, safe) = supervisor::model::params_from_robot(&robot).unwrap();
    let mut sup = Supervisor::new(
        &robot,
        SupervisorConfig::default(),
        &safe,
        RecoveryPlanners::from_robot(&robot),
    )
    .unwrap();
    let inst = harness::instance("dalloc");
    let guard = GuardEndpoint::new(&inst, "guard", robot.config_hash()).unwrap();
    let drive = DriveEndpoint::new(&inst, "drive", robot.config_hash()).unwrap();
    let waiter = guard.sample_waiter().unwrap();
    let mut sim = DriveSim::new(&robot, &sc, 1).unwrap();
    let mut emit = CycleEmitter::new(&sup, 7);
    let mut out = CycleOutput::default();
    let mut frame = EncoderSample::ZERO;
    let mut rx = EncoderSample::ZERO;
    // warm-up outside the count: first publishes set up connections
    for _ in 0..3 {
        let rep = sim.step_at(None, cdpr_wire::monotonic_ns(), &mut frame);
        assert_eq!(rep.publish, Publish::Send);
        drive.publish_sample(&frame).unwrap();
        waiter
            .wait_until(Instant::now() + Duration::from_millis(5))
            .unwrap();
        while guard.receive_sample(&mut rx).unwrap() {}
        emit.step(
            &mut sup,
            &CycleInput::EMPTY,
            cdpr_wire::monotonic_ns(),
            &mut out,
            &guard,
        );
    }
    let (mut in_wait, mut in_cycle, mut timed_out, mut woken) = (0, 0, 0, 0);
    for k in 0..400u64 {
        // even k: no sample, the wait times out at its deadline; odd k: a sample wakes it
        let sample_now = k % 2 == 1;
        if sample_now {
            let rep = sim.step_at(None, cdpr_wire::monotonic_ns(), &mut frame);
            assert_eq!(rep.publish, Publish::Send);
            drive.publish_sample(&frame).unwrap();
        }
        let deadline = Instant::now()
            + if sample_now {
                Duration::from_secs(10)
            } else {
                Duration::from_micros(300)
            };
        let before = allocs();
        let (new, _) = waiter.wait_until(deadline).unwrap();
        in_wait += allocs() - before;
        if sample_now {
            assert!(new, "cycle {k}: the sample's notification ends the wait");
            assert!(Instant::now() < deadline);
            woken += 1;
        } else {
            assert!(!new, "cycle {k}: no notification pending");
            assert!(Instant::now() >= deadline, "cycle {k}: returned early");
            timed_out += 1;
        }
        let before = allocs();
        let mut got = false;
        while guard.receive_sample(&mut rx).unwrap() {
            got = true;
            let (s, chk) = decode_sample(&rx);
            let input = CycleInput {
                sample: Some((s, chk)),
                ..CycleInput::EMPTY
            };
            emit.step(
                &mut sup,
                &input,
                cdpr_wire::monotonic_ns(),
                &mut out,
                &guard,
            );
        }
        if !got {
            emit.step(
                &mut sup,
                &CycleInput::EMPTY,
                cdpr_wire::monotonic_ns(),
                &mut out,
                &guard,
            );
        }
        in_cycle += allocs() - before;
        assert_eq!(got, sample_now, "cycle {k}");
    }
    // iceoryx2 0.10 allocates inside `Publisher::loan_uninit` (one `Arc` for the loaned
    // chunk's shared state, `ChunkMutSharedState::new`): measured on a publisher of its own,
    // after its first send. The cycle may allocate that per publish (a command and a status
    // per core step) and nothing else.
    let per_loan = {
        let names = cdpr_wire::ServiceNames::new(&format!("{inst}-probe"));
        let node = cdpr_wire::create_node("probe").unwrap();
        let svc = cdpr_wire::open_status_service(&node, &names, robot.config_hash()).unwrap();
        let publ = svc.publisher_builder().create().unwrap();
        let sub = svc.subscriber_builder().create().unwrap();
        let mut per = Vec::with_capacity(4);
        for _ in 0..4 {
            let b = allocs();
            let slot = publ.loan_uninit().unwrap();
            per.push(allocs() - b);
            slot.write_payload(cdpr_wire::SupervisorStatus::ZERO)
                .send()
                .unwrap();
            while sub.receive().unwrap().is_some() {}
        }
        assert!(per.windows(2).all(|w| w[0] == w[1]), "{per:?}");
        per[0]
    };
    let publishes = 2 * 400;
    println!(
        "{timed_out} timed-out and {woken} woken waits: {in_wait} allocations; 400 cycles: \
         {in_cycle} allocations ({publishes} publishes, iceoryx2 allocates {per_loan} per loan)"
    );
    assert_eq!(out.counters.publish_failures, 0);
    assert_eq!(in_wait, 0, "the tick wait allocated");
    assert_eq!(
        in_cycle,
        publishes * per_loan,
        "receive / step / encode allocated beyond iceoryx2's loans"
    );
}
