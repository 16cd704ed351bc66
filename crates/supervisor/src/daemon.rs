//! The daemon adapter: the pure core on iceoryx2 (`cdpr_wire::GuardEndpoint`) at 1 kHz, with
//! the MCAP recorder, dead-drive polling and clean SIGINT/SIGTERM handling.
//!
//! Loop: wait for the sample event until the next tick; step the core once per received
//! sample (in order) and once with no sample when a tick passes without one; publish one
//! command (and the status) per core step; copy the cycle into the recorder queue; poll the
//! drive's node state every 100 ms (iceoryx2 does not push peer death). A signal makes
//! `node.wait` fail, which ends the loop; the recorder is then finished explicitly.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use cdpr_wire::{EncoderSample, GuardEndpoint, monotonic_ns, new_session_id};

use crate::core::Supervisor;
use crate::error::SupervisorError;
use crate::frame::{CycleInput, OperatorRequest};
use crate::output::{CycleOutput, Mode};
use crate::record::CycleRecord;
use crate::recorder::{RecorderHandle, RunMeta};
use crate::wire::{decode_sample, encode_command, encode_status};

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
    /// Arm automatically once the first valid sample gave an estimate.
    pub auto_arm: bool,
    /// Stop policy.
    pub stop: StopPolicy,
    /// Metadata for the log.
    pub meta: RunMeta,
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
    cdpr_wire::quiet_iceoryx2_logs();
    let hash = sup.robot().config_hash;
    let ep = GuardEndpoint::new(&opts.instance, "cdpr-guard", hash).map_err(ipc_err)?;
    let mut rec = match &opts.mcap {
        Some(p) => Some(RecorderHandle::start(p, opts.queue_capacity, &opts.meta)?),
        None => None,
    };
    let session = new_session_id();
    let mut report = DaemonReport::default();
    let mut frame = EncoderSample::ZERO;
    let mut out = CycleOutput::default();
    let start = Instant::now();
    let mut next = start + opts.cycle;
    let mut last_poll = start;
    let mut drive_seen = false;
    let mut drive_alive = true;
    let mut last_sample_at = start;
    let mut mode_since = (Mode::Disarmed, start);
    let mut armed_requested = false;
    let mut cmd_seq = 0u64;
    loop {
        let now_i = Instant::now();
        let wait = next.saturating_duration_since(now_i);
        if ep.node().wait(Duration::ZERO).is_err() {
            report.signalled = true;
            break;
        }
        if !wait.is_zero() {
            // blocks until a sample event or the tick
            if ep.wait_sample(wait).is_err() {
                report.signalled = true;
                break;
            }
        }
        let mut stepped = false;
        let mut step_one = |input: &CycleInput,
                            sup: &mut Supervisor,
                            out: &mut CycleOutput,
                            rec: &mut Option<RecorderHandle>| {
            let now_ns = monotonic_ns();
            sup.step(input, now_ns, out);
            cmd_seq += 1;
            let cmd = encode_command(&out.command, session, cmd_seq, now_ns, hash);
            let _ = ep.publish_command(&cmd);
            let st = encode_status(
                &out.status,
                &out.counters,
                false,
                !drive_alive,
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
            step_one(&input, sup, &mut out, &mut rec);
            if input.request == OperatorRequest::Arm && sup.mode() == Mode::Monitor {
                armed_requested = true;
            }
            report.steps += 1;
            stepped = true;
            drive_seen = true;
            last_sample_at = Instant::now();
        }
        let now_i = Instant::now();
        if now_i >= next {
            if !stepped {
                let input = CycleInput {
                    drive_alive,
                    ..CycleInput::EMPTY
                };
                step_one(&input, sup, &mut out, &mut rec);
                report.steps += 1;
            }
            if now_i > next + opts.cycle {
                report.deadline_misses += 1;
                sup.note_deadline_misses(1);
                next = now_i + opts.cycle;
            } else {
                next += opts.cycle;
            }
        }
        // dead-node polling (allocates; 10 Hz)
        if now_i.duration_since(last_poll) >= Duration::from_millis(100) {
            last_poll = now_i;
            let ps = ep.poll_drive();
            if drive_seen && ps.alive == 0 && ps.dead > 0 {
                drive_alive = false;
            }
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
    Ok(report)
}
