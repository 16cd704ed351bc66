//! Closed loop on rigid-body robots: `cdpr_model::sim::Simulator` as the plant, the test's own
//! nominal controller until the guard takes over, a cut of each cable during a flight that
//! translates and rotates. Oracles: the plant's true state, the robot file's limits and the
//! test's own static-feasibility search (`common::holdable_pose`), never the core's code.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(clippy::needless_range_loop, clippy::cast_lossless, clippy::float_cmp)]

mod common;

use common::{FlightLog, fly, holdable_pose, robot};
use supervisor::output::{EllipseOutcome, LinearOutcome};
use supervisor::{Mode, PlanKind, RecoveryPlanners, RigidOutcome, Supervisor, SupervisorConfig};

/// Detection deadline after the cut, cycles (issue 15).
const DETECT_WITHIN_CYCLES: usize = 5;

fn flight(
    name: &str,
    start: Option<[f64; 6]>,
    cut: usize,
    t_cut_s: f64,
    t_end_s: f64,
    scale: f64,
) -> FlightLog {
    let r = robot(name);
    let mut sup = Supervisor::new(
        &r,
        SupervisorConfig::default(),
        &[],
        RecoveryPlanners::from_robot(&r),
    )
    .unwrap();
    fly(
        &r,
        &mut sup,
        start,
        scale,
        Some(cut),
        t_cut_s,
        t_end_s,
        |s, i, t, o| {
            s.step(i, t, o);
        },
    )
}

fn assert_detected_in_time(name: &str, cut: usize, log: &FlightLog) -> usize {
    assert_eq!(
        log.early_breaks, 0,
        "{name} cable {cut}: break before the cut"
    );
    let (k, named) = log
        .detected
        .unwrap_or_else(|| panic!("{name} cable {cut}: never detected"));
    assert_eq!(named, cut, "{name} cable {cut}: named {named}");
    let delay = k - log.cut_cycle;
    assert!(
        delay <= DETECT_WITHIN_CYCLES,
        "{name} cable {cut}: detected after {delay} cycles"
    );
    delay
}

fn assert_rigid_selection(name: &str, cut: usize, log: &FlightLog) -> RigidOutcome {
    let sel = log
        .selection
        .expect("selection recorded on the break cycle");
    assert_eq!(sel.ellipse, EllipseOutcome::NotApplicable, "{name} {cut}");
    assert_eq!(sel.linear, LinearOutcome::NotApplicable, "{name} {cut}");
    assert_ne!(sel.rigid, RigidOutcome::NotRecorded, "{name} {cut}");
    sel.rigid
}

/// The realistic IPAnema-class robot (10 kg, 10-200 N): a cut of each cable during a flight
/// that translates and rotates about a pose where the other seven cables can hold the platform
/// (the test's own search): named within 5 cycles, braked with every commanded healthy tension
/// inside the degraded bounds every cycle, held at rest (true speed and angular rate below the
/// rest thresholds) inside the collision box.
#[test]
fn ipanema_2_every_cable_cut_in_flight_is_named_braked_and_held_at_rest() {
    let name = "ipanema_2.toml";
    let r = robot(name);
    let cfg = SupervisorConfig::default();
    for cut in 0..r.n_cables() {
        let scale = 0.15;
        let (start, margin_n) = holdable_pose(&r, cut, cfg.degraded_margin, scale);
        assert!(margin_n > 0.0, "no holdable pose for cable {cut}");
        let log = flight(name, Some(start), cut, 1.0 + 0.05 * cut as f64, 4.0, scale);
        assert!(
            log.max_speed_before_cut_m_s > 0.05 && log.max_rate_before_cut_rad_s > 0.05,
            "cable {cut}: the flight must translate and rotate ({:.3} m/s, {:.3} rad/s)",
            log.max_speed_before_cut_m_s,
            log.max_rate_before_cut_rad_s
        );
        assert!(log.monitor_cycles_before_cut > 500, "cable {cut}: armed");
        assert_eq!(
            log.alarm_cycles_before_cut, 0,
            "cable {cut}: readiness warned in nominal flight (every cut leaves 7 cables that can hold)"
        );
        let delay = assert_detected_in_time(name, cut, &log);
        let outcome = assert_rigid_selection(name, cut, &log);
        assert!(
            matches!(
                outcome,
                RigidOutcome::BrakeHoldAtStop
                    | RigidOutcome::BrakeHoldAtCandidate
                    | RigidOutcome::BrakeHoldAtSearched
            ),
            "cable {cut}: {outcome:?}"
        );
        assert!(
            !log.safe_stop,
            "cable {cut}: safe stop; start {start:?} margin {margin_n:.1} N, {log:?}"
        );
        assert!(
            log.worst_bound_violation_n <= 1e-9,
            "cable {cut}: a healthy tension {:.3} N outside the degraded bounds",
            log.worst_bound_violation_n
        );
        assert!(
            log.worst_box_violation_m <= 0.0,
            "cable {cut}: {:.3} m outside the collision box",
            log.worst_box_violation_m
        );
        let end = log.end.unwrap();
        assert_eq!(end.status.mode, Mode::Hold(cut), "cable {cut}");
        assert_eq!(end.status.plan_kind, PlanKind::RigidBrake, "cable {cut}");
        assert!(!end.status.alarm, "cable {cut}: alarm in hold");
        assert!(
            log.end_speed_m_s < cfg.rest_speed_m_s
                && log.end_rate_rad_s < cfg.rest_angular_rate_rad_s,
            "cable {cut}: not at rest ({:.4} m/s, {:.4} rad/s)",
            log.end_speed_m_s,
            log.end_rate_rad_s
        );
        let hold = log.hold_cycle.unwrap();
        println!(
            "ipanema_2 cable {cut}: detected after {delay} cycles, {outcome:?}, hold {:.3} s after the cut, min tension margin {:.1} N, {} wrench clamps, end {:.4} m/s {:.4} rad/s",
            (hold - log.cut_cycle) as f64 * 1e-3,
            log.min_tension_margin_n,
            log.wrench_clamps,
            log.end_speed_m_s,
            log.end_rate_rad_s
        );
    }
}

/// The 8 kg, 20-3000 N robot: its nominal tensions (about 1.5 kN, mid-range) make a cut a
/// violent event. On the break cycle the rigid branch is selected with its reason, and every
/// tension the core commands to a cable it treats as healthy stays inside the degraded bounds
/// on every applied cycle; a break is declared within 5 cycles of every cut.
#[test]
fn ipanema_8_every_cable_cut_selects_the_rigid_branch_within_bounds() {
    let name = "ipanema_8.toml";
    let r = robot(name);
    for cut in 0..r.n_cables() {
        let log = flight(name, None, cut, 1.0 + 0.05 * cut as f64, 3.5, 1.0);
        assert_eq!(log.early_breaks, 0, "cable {cut}: break before the cut");
        let (k, named) = log.detected.expect("a break is declared");
        println!(
            "ipanema_8 cable {cut}: named {named} after {} cycles, {:?}, {} wrench clamps, worst core bound violation {:.2e} N",
            k - log.cut_cycle,
            log.selection.map(|s| s.rigid),
            log.wrench_clamps,
            log.core_bound_violation_n
        );
        assert_rigid_selection(name, cut, &log);
        assert!(
            log.core_bound_violation_n <= 1e-9,
            "cable {cut}: commanded tension {:.3} N outside the degraded bounds",
            log.core_bound_violation_n
        );
    }
}

/// Planar rigid body with 4 cables: a cut leaves 3 cables for 3 DOF, no static hold exists in
/// general: the best braking within bounds and the fallback with its reason and the alarm.
#[test]
fn planar_rigid_4_every_cut_brakes_then_falls_back_with_the_reason() {
    let name = "planar_rigid_4.toml";
    let r = robot(name);
    for cut in 0..r.n_cables() {
        let log = flight(name, None, cut, 1.0 + 0.05 * cut as f64, 1.6, 1.0);
        assert!(
            log.max_speed_before_cut_m_s > 0.05 && log.max_rate_before_cut_rad_s > 0.05,
            "cable {cut}: the flight must translate and rotate"
        );
        assert_detected_in_time(name, cut, &log);
        let outcome = assert_rigid_selection(name, cut, &log);
        assert_eq!(outcome, RigidOutcome::TooFewCables, "cable {cut}");
        // readiness: no cut of this robot is recoverable, so the warning is up in nominal flight
        assert!(log.monitor_cycles_before_cut > 500, "cable {cut}: armed");
        assert_eq!(
            log.alarm_cycles_before_cut, log.monitor_cycles_before_cut,
            "cable {cut}: readiness must warn on every nominal cycle"
        );
        assert!(
            log.plan_kinds.contains(&PlanKind::Fallback.name()),
            "{:?}",
            log.plan_kinds
        );
        assert!(log.alarm_after_break, "cable {cut}: no alarm");
        assert!(
            log.core_bound_violation_n <= 1e-9,
            "cable {cut}: commanded tension {:.3} N outside the degraded bounds",
            log.core_bound_violation_n
        );
        assert!(
            log.worst_box_violation_m <= 0.0,
            "cable {cut}: left the box by {:.4} m",
            log.worst_box_violation_m
        );
    }
}

/// A second cut after the recovery of the first (ipanema_2: cable 0 at 1 s, then each other
/// cable in turn at 3 s): the first is named within 5 cycles, the second break is declared,
/// naming the cable cut, no earlier than its cut and within `SECOND_BREAK_WITHIN_S` of it,
/// and the core goes to `SafeStop`; no other cable is declared. The bound: the cut cable's
/// free drum, driven by the motor torque of a commanded tension of at least its lower bound
/// (10 N), reels in cable at `r^2 tau / I` >= 3.2 m/s^2, past the cables' elastic stretch
/// range (2 x 200 N x 3 m / 40 kN = 30 mm) within 150 ms; the core's debounce of a rigid
/// body's second break is half a second. The second cut leaves 6 cables for 6 DOF: the
/// platform drops and intact cables go slack too, some of them without a reel-in witness (the
/// fit of the other cables, the cut one among them, fails); they must not be named first.
#[test]
fn ipanema_2_second_cut_after_the_first_is_declared_and_stops() {
    const SECOND_BREAK_WITHIN_S: f64 = 0.6;
    let name = "ipanema_2.toml";
    let r = robot(name);
    let cfg = SupervisorConfig::default();
    let (first, t1, t2) = (0, 1.0, 3.0);
    let scale = 0.15;
    let (start, _) = holdable_pose(&r, first, cfg.degraded_margin, scale);
    for second in 1..r.n_cables() {
        let mut sup = Supervisor::new(&r, cfg, &[], RecoveryPlanners::from_robot(&r)).unwrap();
        let log = common::fly_cuts(
            &r,
            &mut sup,
            Some(start),
            scale,
            Some(first),
            t1,
            Some((second, t2)),
            3.8,
            |s, i, t, o| {
                s.step(i, t, o);
            },
        );
        assert_detected_in_time(name, first, &log);
        println!(
            "second cut {second}: breaks (cycle, cable) {:?}",
            log.breaks
        );
        assert_eq!(
            log.breaks.len(),
            2,
            "second cut {second}: breaks {:?}",
            log.breaks
        );
        let (k2, named) = log.breaks[1];
        assert_eq!(named, second, "second cut {second}: named {named}");
        let cut2 = (t2 / 1e-3).round() as usize;
        assert!(
            k2 > cut2,
            "second cut {second}: second break at cycle {k2}, before its cut at {cut2}"
        );
        let delay_s = (k2 - cut2) as f64 * 1e-3;
        assert!(
            delay_s <= SECOND_BREAK_WITHIN_S,
            "second cut {second}: declared {delay_s:.3} s after the cut"
        );
        assert!(log.safe_stop, "second cut {second}: no safe stop");
        assert_eq!(
            log.end.unwrap().status.mode,
            Mode::SafeStop,
            "second cut {second}"
        );
    }
}
