//! The daemon adapter: the pure core on iceoryx2 (`cdpr_wire::GuardEndpoint`) at 1 kHz, with
//! the MCAP recorder, dead-drive polling and clean SIGINT/SIGTERM handling.
//!
//! Loop: wait for the sample event until the next tick (the listener's blocking timed wait;
//! it can return up to a scheduler tick late while no sample arrives, and the core then ages
//! its stale-sample watchdog by the periods that really passed); step the core once per received
//! sample (in order) and once with no sample when a tick passes without one; publish one
//! command (and the status) per core step; copy the cycle into the recorder queue; poll the
//! drive's node state every 100 ms (iceoryx2 does not push peer death). A drive declared dead
//! is alive again once a drive node is attached and the core accepts a sample of a session
//! other than the dead drive's (a restarted drive); the core itself stays Disarmed / SafeStop
//! until an explicit re-arm (SUP-REQ-011). SIGINT / SIGTERM end the loop (iceoryx2's signal
//! handler, checked every iteration); a wait cut short by another signal (SIGCONT after a
//! SIGSTOP freeze of the daemon) is not a stop and the loop goes on; any other wait failure
//! ends the loop with an error. The recorder is finished explicitly in every case.
//!
//! Timing: every loop iteration that steps the core records its wake-to-wake interval and its
//! work time (wake-up to the last command published and record queued) into preallocated
//! [`histogram::CycleHistogram`]s ([`CycleTiming`]): no allocation in the cycle.
//!
//! Real-time set-up ([`DaemonOptions::realtime`]) runs on the loop thread after the recorder
//! thread was spawned, so only the loop gets SCHED_FIFO and the CPU pin; what it obtained is
//! written into the MCAP as the [`META_REALTIME`] metadata record.

pub mod histogram;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use cdpr_wire::{EncoderSample, GuardEndpoint, monotonic_ns, new_session_id};

use self::histogram::CycleHistogram;
use crate::core::Supervisor;
use crate::error::SupervisorError;
use crate::frame::{CycleInput, OperatorRequest};
use crate::output::{CycleOutput, Mode};
use crate::record::CycleRecord;
use crate::recorder::{RecordSink, RecorderMode, RunMeta};
use crate::wire::{AlarmTracker, decode_sample, encode_command, encode_status_with};

/// Metadata record name of the real-time report (what SCHED_FIFO / mlockall / pinning gave).
pub const META_REALTIME: &str = "cdpr_guard.realtime";

/// Cycle timing of one daemon run (allocated before the loop, filled without allocation).
#[derive(Debug, Clone, Default)]
pub struct CycleTiming {
    /// Wake-up to wake-up interval between consecutive iterations that stepped the core, ns.
    pub interval: CycleHistogram,
    /// Wake-up to end of the iteration's work (steps, publishes, recorder pushes), ns.
    pub work: CycleHistogram,
}

impl CycleTiming {
    /// Allocates the histograms.
    pub fn new() -> Self {
        Self::default()
    }
}

/// When the daemon loop stops by itself (besides a signal).
#[derive(Debug, Clone, Copy, Default)]
pub struct StopPolicy {
    /// Stop after this long in `Hold` (demo: the platform rests).
    pub after_hold: Option<Duration>,
    /// Stop after this long in `SafeStop`.
    pub after_safe_stop: Option<Duration>,
    /// Stop after this much time in total.
    pub max_duration: Option<Duration>,
    /// Stop when the drive was seen and is gone (dead or no samples for this long).
    pub drive_gone_for: Option<Duration>,
}

/// Daemon settings.
#[derive(Debug, Clone)]
pub struct DaemonOptions {
    /// iceoryx2 service instance name (shared with the drive).
    pub instance: String,
    /// Cycle period.
    pub cycle: Duration,
    /// MCAP output file, if recording.
    pub mcap: Option<PathBuf>,
    /// Recorder queue capacity (records).
    pub queue_capacity: usize,
    /// Log rotation: maximum duration of one MCAP segment, s (`None`: one file). Must be
    /// finite and > 0 ([`crate::recorder::RecorderOptions::with_segment_s`]).
    pub mcap_segment_s: Option<f64>,
    /// Arm automatically once the first valid sample gave an estimate.
    pub auto_arm: bool,
    /// Stop policy.
    pub stop: StopPolicy,
    /// Metadata for the log.
    pub meta: RunMeta,
    /// Real-time set-up, called once on the loop thread before the loop (after the recorder
    /// thread started); its report is logged as the [`META_REALTIME`] metadata record.
    pub realtime: Option<fn() -> RunMeta>,
    /// Set-up of the recorder's writer thread, called on that thread when it starts (e.g. a
    /// SCHED_FIFO priority below the loop's); logged as the
    /// [`crate::recorder::META_RECORDER_THREAD`] metadata record.
    pub recorder_realtime: Option<fn() -> RunMeta>,
    /// Which flight recorder the daemon feeds: the writer thread on `mcap` (default) or a
    /// separate `cdpr-guard record` process ([`crate::recorder::sink`]).
    pub recorder: RecorderMode,
}

/// What the loop observed.
#[derive(Debug, Clone, Copy, Default)]
pub struct DaemonReport {
    /// Core steps.
    pub steps: u64,
    /// Loop ticks that started later than one period after their deadline.
    pub deadline_misses: u64,
    /// Recorder drops.
    pub recorder_drops: u64,
    /// Final mode.
    pub final_mode: Mode,
    /// `true` when a signal ended the loop.
    pub signalled: bool,
}

fn dur_ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

fn ipc_err(e: impl std::fmt::Display) -> SupervisorError {
    SupervisorError::Runtime {
        context: "iceoryx2",
        message: e.to_string(),
    }
}

/// Runs the daemon loop until a signal or the stop policy ends it.
///
/// # Errors
/// IPC set-up failures, recorder I/O errors.
pub fn run(sup: &mut Supervisor, opts: &DaemonOptions) -> Result<DaemonReport, SupervisorError> {
    run_timed(sup, opts, &mut CycleTiming::new())
}

/// [`run`], filling `timing` with the loop's interval and work-time histograms.
///
/// # Errors
/// IPC set-up failures, recorder I/O errors.
pub fn run_timed(
    sup: &mut Supervisor,
    opts: &DaemonOptions,
    timing: &mut CycleTiming,
) -> Result<DaemonReport, SupervisorError> {
    cdpr_wire::quiet_iceoryx2_logs();
    let hash = sup.robot().config_hash;
    let ep = GuardEndpoint::new(&opts.instance, "cdpr-guard", hash).map_err(ipc_err)?;
    let mut rec = RecordSink::open(opts, hash)?;
    if let Some(rt) = opts.realtime {
        let got = rt();
        if let Some(r) = rec.as_mut() {
            r.add_metadata(META_REALTIME, &got)?;
        }
    }
    let session = new_session_id();
    let mut report = DaemonReport::default();
    let mut frame = EncoderSample::ZERO;
    let mut out = CycleOutput::default();
    let start = Instant::now();
    let mut next = start + opts.cycle;
    let mut last_poll = start;
    let mut drive_seen = false;
    let mut drive_alive = true;
    // a drive node is attached (last poll); session of the drive that was declared dead, and
    // of the last accepted sample
    let mut drive_node_up = false;
    let mut dead_session: Option<u64> = None;
    let mut last_session: Option<u64> = None;
    let mut last_sample_at = start;
    let mut mode_since = (Mode::Disarmed, start);
    let mut armed_requested = false;
    let mut cmd_seq = 0u64;
    let mut last_woke: Option<Instant> = None;
    let mut fatal: Option<SupervisorError> = None;
    loop {
        let now_i = Instant::now();
        let wait = next.saturating_duration_since(now_i);
        if cdpr_wire::termination_requested(ep.node()) {
            report.signalled = true;
            break;
        }
        // EINTR from a signal that is not a stop request (SIGCONT after a SIGSTOP freeze of
        // the daemon) is not an error: keep cycling; SIGINT / SIGTERM are caught above
        if !wait.is_zero()
            && let Err(e) = ep.wait_sample(wait)
            && !e.is_interrupt()
        {
            fatal = Some(ipc_err(e));
            break;
        }
        let woke = Instant::now();
        let mut stepped = false;
        // per-cycle rejection alarms plus the latched new-session alarm, on the wire
        let mut alarms = AlarmTracker::default();
        let mut step_one = |input: &CycleInput,
                            sup: &mut Supervisor,
                            out: &mut CycleOutput,
                            rec: &mut Option<RecordSink>| {
            let now_ns = monotonic_ns();
            let step = sup.step(input, now_ns, out);
            cmd_seq += 1;
            let cmd = encode_command(&out.command, session, cmd_seq, now_ns, hash);
            let _ = ep.publish_command(&cmd);
            let st = encode_status_with(
                &out.status,
                &out.counters,
                alarms.update(out),
                false,
                !input.drive_alive,
                session,
                cmd_seq,
                now_ns,
                hash,
            );
            let _ = ep.publish_status(&st);
            if let Some(r) = rec.as_mut() {
                r.push(&CycleRecord {
                    now_ns,
                    input: *input,
                    output: *out,
                });
            }
            step
        };
        while let Ok(true) = ep.receive_sample(&mut frame) {
            let (s, chk) = decode_sample(&frame);
            let mut input = CycleInput {
                sample: Some((s, chk)),
                request: OperatorRequest::None,
                drive_alive,
            };
            if opts.auto_arm && !armed_requested && sup.mode() == Mode::Disarmed && report.steps > 0
            {
                input.request = OperatorRequest::Arm;
            }
            let st = step_one(&input, sup, &mut out, &mut rec);
            if !drive_alive && drive_node_up && st.accepted && dead_session != Some(s.session_id) {
                // a new drive node publishes valid samples of a new session: the drive is
                // alive again (the core stays Disarmed / SafeStop until an explicit re-arm)
                drive_alive = true;
            }
            last_session = st.accepted.then_some(s.session_id).or(last_session);
            if input.request == OperatorRequest::Arm && sup.mode() == Mode::Monitor {
                armed_requested = true;
            }
            report.steps += 1;
            stepped = true;
            drive_seen = true;
            last_sample_at = Instant::now();
        }
        let now_i = Instant::now();
        let mut ticked = false;
        if now_i >= next {
            if !stepped {
                let input = CycleInput {
                    drive_alive,
                    ..CycleInput::EMPTY
                };
                step_one(&input, sup, &mut out, &mut rec);
                report.steps += 1;
                ticked = true;
            }
            if now_i > next + opts.cycle {
                report.deadline_misses += 1;
                sup.note_deadline_misses(1);
                next = now_i + opts.cycle;
            } else {
                next += opts.cycle;
            }
        }
        if stepped || ticked {
            let done = Instant::now();
            timing.work.record(dur_ns(done.duration_since(woke)));
            if let Some(prev) = last_woke {
                timing.interval.record(dur_ns(woke.duration_since(prev)));
            }
            last_woke = Some(woke);
        }
        // dead-node polling (allocates; 10 Hz)
        if now_i.duration_since(last_poll) >= Duration::from_millis(100) {
            last_poll = now_i;
            let ps = ep.poll_drive();
            if drive_seen && ps.alive == 0 && ps.dead > 0 {
                if drive_alive {
                    dead_session = last_session;
                }
                drive_alive = false;
            }
            drive_node_up = ps.alive > 0;
        }
        if sup.mode() != mode_since.0 {
            mode_since = (sup.mode(), now_i);
        }
        let in_mode = now_i.duration_since(mode_since.1);
        let p = &opts.stop;
        let stop = matches!(sup.mode(), Mode::Hold(_))
            && p.after_hold.is_some_and(|d| in_mode >= d)
            || sup.mode() == Mode::SafeStop && p.after_safe_stop.is_some_and(|d| in_mode >= d)
            || p.max_duration
                .is_some_and(|d| now_i.duration_since(start) >= d)
            || drive_seen
                && p.drive_gone_for
                    .is_some_and(|d| now_i.duration_since(last_sample_at) >= d);
        if stop {
            break;
        }
    }
    report.final_mode = sup.mode();
    if let Some(r) = rec {
        report.recorder_drops = r.drops();
        r.finish()?;
    }
    match fatal {
        Some(e) => Err(e),
        None => Ok(report),
    }
}
