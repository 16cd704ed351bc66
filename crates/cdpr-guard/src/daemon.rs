//! The daemon adapter: the pure core on iceoryx2 (`cdpr_wire::GuardEndpoint`) at 1 kHz, with
//! the MCAP recorder, dead-drive polling and clean SIGINT/SIGTERM handling.
//!
//! Loop: wait for the sample event until the next tick of an absolute 1 kHz grid
//! ([`tick::TickGrid`]; [`cdpr_wire::SampleWaiter`]: a `select(2)` on the listener's
//! descriptor with a microsecond timeout, which wakes at the deadline instead of up to a
//! scheduler tick after it, and blocks in the kernel instead of polling); step the core once
//! per received sample (in order) and once with no sample at a tick when no step happened
//! since the previous tick (a period without a sample); publish one command (and the status)
//! per core step ([`cycle::CycleEmitter`], one alarm latch for the run, failed publishes
//! counted); copy the cycle into the recorder queue; count every tick serviced more than one
//! period late as a deadline miss; poll the drive's node state every 100 ms (iceoryx2 does
//! not push peer death). A drive declared dead
//! is alive again once a drive node is attached and the core accepts a sample of a session
//! other than the dead drive's (a restarted drive); the core itself stays Disarmed / SafeStop
//! until an explicit re-arm (SUP-REQ-011). SIGINT / SIGTERM end the loop (iceoryx2's signal
//! handler, checked every iteration); a wait cut short by another signal (SIGCONT after a
//! SIGSTOP freeze of the daemon) is not a stop and the loop goes on; any other wait failure
//! ends the loop with an error. The recorder is finished explicitly in every case.
//!
//! Timing: every loop iteration that steps the core records its wake-to-wake interval and its
//! work time (wake-up to the last command published and record queued), and every serviced
//! tick its interval from the previous one and its lateness, into preallocated
//! [`histogram::CycleHistogram`]s ([`CycleTiming`]): no allocation in the cycle.
//!
//! Real-time set-up ([`DaemonOptions::realtime`]) runs on the loop thread after the recorder
//! thread was spawned, so only the loop gets SCHED_FIFO and the CPU pin; what it obtained is
//! written into the MCAP as the [`META_REALTIME`] metadata record.

pub mod cycle;
pub mod histogram;
pub mod tick;

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use cdpr_wire::{EncoderSample, GuardEndpoint, monotonic_ns, new_session_id};

use self::cycle::CycleEmitter;
use self::histogram::CycleHistogram;
use self::tick::TickGrid;
use crate::error::GuardError;
use crate::record::CycleRecord;
use crate::recorder::{RecordSink, RecorderMode, RunMeta};
use crate::wire::decode_sample;
use supervisor::core::Supervisor;
use supervisor::frame::{CycleInput, OperatorRequest};
use supervisor::output::{CycleOutput, Mode};

/// Metadata record name of the real-time report (what SCHED_FIFO / mlockall / pinning gave).
pub const META_REALTIME: &str = "cdpr_guard.realtime";

/// Cycle timing of one daemon run (allocated before the loop, filled without allocation).
#[derive(Debug, Clone, Default)]
pub struct CycleTiming {
    /// Wake-up to wake-up interval between consecutive iterations that stepped the core, ns.
    pub interval: CycleHistogram,
    /// Wake-up to end of the iteration's work (steps, publishes, recorder pushes), ns.
    pub work: CycleHistogram,
    /// Interval between consecutive serviced ticks of the 1 kHz grid (the loop period), ns.
    pub tick_interval: CycleHistogram,
    /// Lateness of each serviced tick (wake-up minus due time), ns.
    pub tick_late: CycleHistogram,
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
    /// Set (by a watcher of the drive's child process) once the drive process exited: the
    /// loop stops at once if no sample was received by then (the run never started;
    /// [`DaemonReport::drive_exited_early`]). After the first sample the stop policy's
    /// `drive_gone_for` applies as for any drive.
    pub drive_exited: Option<Arc<AtomicBool>>,
}

/// What the loop observed.
#[derive(Debug, Clone, Copy, Default)]
pub struct DaemonReport {
    /// Core steps.
    pub steps: u64,
    /// Ticks of the 1 kHz grid serviced one period or more after they were due (a wake-up
    /// `n` periods late counts `n`).
    pub deadline_misses: u64,
    /// Ticks serviced.
    pub ticks: u64,
    /// Command / status frames that failed to publish.
    pub publish_failures: u64,
    /// Recorder drops.
    pub recorder_drops: u64,
    /// Samples received from the drive (valid or not).
    pub samples: u64,
    /// Final mode.
    pub final_mode: Mode,
    /// `true` when a signal ended the loop.
    pub signalled: bool,
    /// `true` when the loop stopped because the drive process exited before its first sample.
    pub drive_exited_early: bool,
}

fn dur_ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

fn ipc_err(e: impl std::fmt::Display) -> GuardError {
    GuardError::Runtime {
        context: "iceoryx2",
        message: e.to_string(),
    }
}

/// Runs the daemon loop until a signal or the stop policy ends it.
///
/// # Errors
/// IPC set-up failures, recorder I/O errors.
pub fn run(sup: &mut Supervisor, opts: &DaemonOptions) -> Result<DaemonReport, GuardError> {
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
) -> Result<DaemonReport, GuardError> {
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
    let waiter = ep.sample_waiter().map_err(ipc_err)?;
    let mut emit = CycleEmitter::new(sup, new_session_id());
    let mut report = DaemonReport::default();
    let mut frame = EncoderSample::ZERO;
    let mut out = CycleOutput::default();
    let start = Instant::now();
    let mut grid = TickGrid::new(start, opts.cycle);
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
    let mut last_woke: Option<Instant> = None;
    let mut last_tick: Option<Instant> = None;
    // the core stepped since the last serviced tick (a sample arrived in this period)
    let mut stepped_since_tick = false;
    let mut fatal: Option<GuardError> = None;
    loop {
        if cdpr_wire::termination_requested(ep.node()) {
            report.signalled = true;
            break;
        }
        // EINTR from a signal that is not a stop request (SIGCONT after a SIGSTOP freeze of
        // the daemon) is not an error: keep cycling; SIGINT / SIGTERM are caught above
        if let Err(e) = waiter.wait_until(grid.next_due())
            && !e.is_interrupt()
        {
            fatal = Some(ipc_err(e));
            break;
        }
        let woke = Instant::now();
        let mut stepped = false;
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
            let now_ns = monotonic_ns();
            let st = emit.step(sup, &input, now_ns, &mut out, &ep);
            if let Some(r) = rec.as_mut() {
                r.push(&CycleRecord {
                    now_ns,
                    input,
                    output: out,
                });
            }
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
            report.samples += 1;
            stepped = true;
            stepped_since_tick = true;
            drive_seen = true;
            last_sample_at = Instant::now();
        }
        let now_i = Instant::now();
        if let Some(tick) = grid.service(now_i) {
            if !stepped_since_tick {
                let input = CycleInput {
                    drive_alive,
                    ..CycleInput::EMPTY
                };
                let now_ns = monotonic_ns();
                emit.step(sup, &input, now_ns, &mut out, &ep);
                if let Some(r) = rec.as_mut() {
                    r.push(&CycleRecord {
                        now_ns,
                        input,
                        output: out,
                    });
                }
                report.steps += 1;
                stepped = true;
            }
            stepped_since_tick = false;
            report.ticks += 1;
            if tick.missed > 0 {
                report.deadline_misses += tick.missed;
                sup.note_deadline_misses(tick.missed);
            }
            timing.tick_late.record(tick.late_ns);
            if let Some(prev) = last_tick {
                timing
                    .tick_interval
                    .record(dur_ns(now_i.duration_since(prev)));
            }
            last_tick = Some(now_i);
        }
        if stepped {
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
            // a drive was seen and no drive node is alive any more: dead (a dead node is
            // listed), or gone without a trace because another process's node creation
            // already cleaned the dead node up (iceoryx2 cleans dead nodes host-wide), or
            // exited cleanly; all three leave the winches without a drive
            if drive_seen && ps.alive == 0 {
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
        if !drive_seen
            && opts
                .drive_exited
                .as_ref()
                .is_some_and(|f| f.load(Ordering::Acquire))
        {
            report.drive_exited_early = true;
            break;
        }
    }
    report.final_mode = sup.mode();
    report.publish_failures = sup.counters().publish_failures;
    if let Some(r) = rec {
        report.recorder_drops = r.drops();
        r.finish()?;
    }
    match fatal {
        Some(e) => Err(e),
        None => Ok(report),
    }
}
