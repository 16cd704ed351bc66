//! `cdpr-guard-tools soak`: the daemon beside `cdpr-drive-sim` (two processes, 1 kHz) flying a
//! looping nominal scenario for a long time, reporting the cycle-time histograms (measured in
//! the daemon loop, preallocated buckets), deadline misses, commands, and RSS / open fds /
//! threads of both processes and the iceoryx2 shared-memory objects at start (after warm-up)
//! and end. Report-only: timings on a shared machine are not pass/fail.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use cdpr_guard::GuardError;
use cdpr_guard::daemon::histogram::Percentiles;
use cdpr_guard::daemon::{self, CycleTiming, DaemonOptions, StopPolicy};
use cdpr_guard::record::Counters;
use cdpr_guard::recorder::segments::run_segments;
use cdpr_guard::recorder::verify::check_log;
use serde::Serialize;

use crate::procinfo::{
    ProcResources, ShmFootprint, leftovers, node_of_pid, resources, shm_footprint,
};
use cdpr_guard::setup::{err, load, meta_for};
use cdpr_guard::{drive, rt};

/// Soak settings.
#[derive(Debug, Clone)]
pub struct SoakArgs {
    /// Robot file.
    pub robot: PathBuf,
    /// Scenario whose trajectory is looped (faults stripped).
    pub scenario: PathBuf,
    /// Output folder (`soak.json`, `soak.mcap`, the generated scenario, the drive's truth).
    pub out: PathBuf,
    /// Duration, minutes.
    pub minutes: f64,
    /// Resource snapshot "start" is taken after this warm-up, s.
    pub warmup_s: f64,
    /// Record the MCAP flight log too (the recorder is part of what is soaked).
    pub record: bool,
    /// Log rotation: maximum MCAP segment duration, s (`None`: one file).
    pub mcap_segment_s: Option<f64>,
}

/// Resources at one moment.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq, Eq)]
pub struct Snapshot {
    /// Seconds since the daemon started.
    pub t_s: u64,
    /// The daemon process.
    pub daemon: ProcResources,
    /// The drive process.
    pub drive: ProcResources,
    /// iceoryx2 objects on the machine (informative: other users blur it).
    pub shm: ShmFootprint,
    /// iceoryx2 objects (shared memory + files) of the daemon's and the drive's nodes, ports
    /// and services, attributed exactly.
    pub own_iceoryx2_objects: u64,
}

fn own_objects(drive_pid: u32) -> u64 {
    [std::process::id(), drive_pid]
        .into_iter()
        .filter_map(node_of_pid)
        .map(|n| leftovers(&n, true).len() as u64)
        .sum()
}

/// Drive-side counters from its ground truth (written when it stops).
#[derive(Debug, Clone, Default, Serialize, serde::Deserialize)]
pub struct DriveCounters {
    /// Samples published.
    pub samples_published: u64,
    /// Valid commands received.
    pub commands_valid: u64,
    /// Invalid commands received.
    pub commands_invalid: u64,
    /// Valid commands answering a too old sample.
    pub commands_stale: u64,
    /// Drive-side watchdog trip time, s.
    pub watchdog_tripped_at_s: Option<f64>,
    /// Drive state at the end.
    pub drive_state: String,
}

/// The soak result (`soak.json`).
#[derive(Debug, Clone, Serialize)]
pub struct SoakReport {
    /// Robot name.
    pub robot: String,
    /// Looped scenario.
    pub scenario: String,
    /// Wall time, s.
    pub duration_s: f64,
    /// Real-time set-up obtained (`rt_*` keys).
    pub realtime: std::collections::BTreeMap<String, String>,
    /// Core steps.
    pub steps: u64,
    /// The core's counters at the end (flattened into the report under their own names:
    /// `cycles`, `commands_sent` (must equal cycles), `missed_samples`, `invalid_samples`,
    /// `late_samples` (older than `max_sample_age_ns` on arrival: the daemon was
    /// descheduled), `gaps`, `duplicates`, `session_changes`, `deadline_misses` (loop ticks
    /// that started more than one period late, reported into the core by the daemon),
    /// `publish_failures`).
    #[serde(flatten)]
    pub counters: Counters,
    /// Rejected samples per logged reason (from the flight log; empty when not recording).
    pub rejections: std::collections::BTreeMap<String, u64>,
    /// Recorder drops.
    pub recorder_drops: u64,
    /// Final supervisor mode.
    pub final_mode: String,
    /// Wake-to-wake interval of the loop, us.
    pub interval_us: Percentiles,
    /// Intervals longer than 2 periods (2 ms).
    pub intervals_over_2ms: u64,
    /// Work time per loop iteration, us.
    pub work_us: Percentiles,
    /// Resources after warm-up.
    pub start: Snapshot,
    /// Resources at the end.
    pub end: Snapshot,
    /// Largest daemon RSS seen, kB.
    pub daemon_rss_max_kb: u64,
    /// Snapshots once a minute (and the first and last).
    pub timeline: Vec<Snapshot>,
    /// Drive-side counters.
    pub drive: DriveCounters,
    /// MCAP size, bytes, all segments (0 when not recording).
    pub mcap_bytes: u64,
    /// MCAP segment files of the run (1 without rotation, 0 when not recording).
    pub mcap_segments: u64,
    /// Largest segment file, bytes (0 when not recording).
    pub mcap_segment_max_bytes: u64,
    /// The flight log is finished and a contiguous prefix.
    pub mcap_ok: Option<bool>,
}

fn monitor(
    drive_pid: u32,
    stop: &AtomicBool,
    warmup: Duration,
    until: Duration,
) -> (Option<Snapshot>, Snapshot, Vec<Snapshot>, u64) {
    let t0 = Instant::now();
    let pid = drive_pid.to_string();
    let mut start = None;
    let mut last = Snapshot::default();
    let mut timeline = Vec::new();
    let mut next_minute = 0u64;
    let mut rss_max = 0;
    // the last snapshot is taken while the loop still runs (before its stop policy tears the
    // endpoint down)
    while !stop.load(Ordering::Relaxed) && t0.elapsed() < until {
        std::thread::sleep(Duration::from_millis(250));
        let s = Snapshot {
            t_s: t0.elapsed().as_secs(),
            daemon: resources("self"),
            drive: resources(&pid),
            shm: shm_footprint(),
            own_iceoryx2_objects: own_objects(drive_pid),
        };
        if s.drive.threads == 0 {
            break; // the drive is gone: the run is ending
        }
        rss_max = rss_max.max(s.daemon.rss_kb);
        if start.is_none() && t0.elapsed() >= warmup {
            start = Some(s);
            timeline.push(s);
        }
        if s.t_s >= next_minute * 60 && start.is_some() {
            if timeline.last() != Some(&s) {
                timeline.push(s);
            }
            next_minute = s.t_s / 60 + 1;
        }
        last = s;
    }
    timeline.push(last);
    (start, last, timeline, rss_max)
}

/// Runs the soak.
///
/// # Errors
/// Set-up failures (robot, drive, files).
pub fn run(args: &SoakArgs) -> Result<SoakReport, GuardError> {
    let (model, mut sup) = load(&args.robot)?;
    let duration = Duration::from_secs_f64(args.minutes * 60.0);
    let scenario = drive::write_looping_scenario(
        &args.scenario,
        &args.robot,
        duration.as_secs_f64() + 30.0,
        &args.out,
        "soak_scenario",
    )?;
    let instance = format!("soak{}", std::process::id());
    let truth = args.out.join("truth.json");
    let mcap = args.out.join("soak.mcap");
    let mut meta = meta_for(&model, &args.robot);
    meta.entries.insert("scenario".into(), "soak".into());
    let opts = DaemonOptions {
        instance: instance.clone(),
        cycle: Duration::from_millis(1),
        mcap: args.record.then(|| mcap.clone()),
        queue_capacity: 8192,
        mcap_segment_s: args.mcap_segment_s,
        auto_arm: true,
        stop: StopPolicy {
            max_duration: Some(duration),
            drive_gone_for: Some(Duration::from_secs(2)),
            ..StopPolicy::default()
        },
        meta,
        realtime: Some(rt::tune_and_report),
        recorder_realtime: Some(rt::recorder_thread),
        recorder: cdpr_guard::recorder::RecorderMode::Thread,
        drive_exited: None,
    };
    let child = drive::DriveChild::spawn(&args.robot, &scenario, &instance, &truth)?;
    let opts = DaemonOptions {
        drive_exited: Some(child.exited()),
        ..opts
    };
    let stop = Arc::new(AtomicBool::new(false));
    let stop2 = Arc::clone(&stop);
    let pid = child.id();
    let warmup = Duration::from_secs_f64(args.warmup_s);
    let until = duration.saturating_sub(Duration::from_secs(1).min(duration / 10));
    let mon = std::thread::Builder::new()
        .name("cdpr-soak-monitor".into())
        .spawn(move || monitor(pid, &stop2, warmup, until))
        .map_err(|e| err("spawn monitor", e))?;
    let mut timing = CycleTiming::new();
    let t0 = Instant::now();
    let rep = daemon::run_timed(&mut sup, &opts, &mut timing);
    let wall = t0.elapsed().as_secs_f64();
    stop.store(true, Ordering::Relaxed);
    let (start, end, timeline, rss_max) =
        mon.join().map_err(|_| err("soak monitor", "panicked"))?;
    let drive_end = child.finish();
    let rep = rep?;
    if rep.samples == 0 {
        return Err(err(
            "soak",
            format!(
                "no sample from the drive ({}); no report",
                drive_end.describe()
            ),
        ));
    }
    let drive_counters: DriveCounters = std::fs::read(&truth)
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or_default();
    let c = sup.counters();
    let rejections = if args.record {
        cdpr_guard::summary::summarize_log(&mcap)?.rejections
    } else {
        std::collections::BTreeMap::new()
    };
    let (mcap_segments, mcap_segment_max_bytes) = if args.record {
        let segs = run_segments(&mcap)?;
        let max = segs
            .iter()
            .filter_map(|p| std::fs::metadata(p).ok())
            .map(|m| m.len())
            .max()
            .unwrap_or(0);
        (segs.len() as u64, max)
    } else {
        (0, 0)
    };
    let (mcap_bytes, mcap_ok, realtime) = if args.record {
        let chk = check_log(&mcap)?;
        let rt_keys = chk
            .meta
            .iter()
            .filter(|(k, _)| k.starts_with("rt"))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        (
            chk.bytes,
            Some(chk.finished && chk.is_contiguous_prefix()),
            rt_keys,
        )
    } else {
        (0, None, std::collections::BTreeMap::new())
    };
    Ok(SoakReport {
        robot: model.name().to_string(),
        scenario: args.scenario.display().to_string(),
        duration_s: wall,
        realtime,
        steps: rep.steps,
        counters: c,
        rejections,
        recorder_drops: rep.recorder_drops,
        final_mode: rep.final_mode.name().to_string(),
        interval_us: timing.interval.percentiles(),
        intervals_over_2ms: timing.interval.count_above(2_000_000),
        work_us: timing.work.percentiles(),
        start: start.unwrap_or(end),
        end,
        daemon_rss_max_kb: rss_max,
        timeline,
        drive: drive_counters,
        mcap_bytes,
        mcap_segments,
        mcap_segment_max_bytes,
        mcap_ok,
    })
}

/// The human-readable table.
pub fn table(r: &SoakReport) -> String {
    let p = |x: &Percentiles| {
        format!(
            "{:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>10.1}",
            x.p50_us, x.p90_us, x.p99_us, x.p999_us, x.p9999_us, x.max_us
        )
    };
    let mut s = String::new();
    s += &format!(
        "soak: {} for {:.1} s, {} cycles, {} commands, final mode {}\n",
        r.robot, r.duration_s, r.counters.cycles, r.counters.commands_sent, r.final_mode
    );
    s += &format!(
        "{}\n",
        r.realtime
            .get("rt")
            .map_or("real-time: unknown", String::as_str)
    );
    s += "                 p50 us    p90 us    p99 us  p99.9 us p99.99 us     max us\n";
    s += &format!("interval    {}\n", p(&r.interval_us));
    s += &format!("work        {}\n", p(&r.work_us));
    s += &format!(
        "deadline misses {}, intervals > 2 ms {}, missed samples {}, gaps {}, recorder drops {}\n",
        r.counters.deadline_misses,
        r.intervals_over_2ms,
        r.counters.missed_samples,
        r.counters.gaps,
        r.recorder_drops
    );
    s += &format!(
        "samples: {} invalid, {} late (older than max_sample_age on arrival), rejections {:?}\n",
        r.counters.invalid_samples, r.counters.late_samples, r.rejections
    );
    s += &format!(
        "drive: {} samples, {} valid / {} invalid / {} stale commands, watchdog {:?}\n",
        r.drive.samples_published,
        r.drive.commands_valid,
        r.drive.commands_invalid,
        r.drive.commands_stale,
        r.drive.watchdog_tripped_at_s
    );
    s += "                    start        end\n";
    let row = |name: &str, a: u64, b: u64| format!("{name:<16}{a:>9}  {b:>9}\n");
    s += &row("daemon RSS kB", r.start.daemon.rss_kb, r.end.daemon.rss_kb);
    s += &row("daemon fds", r.start.daemon.open_fds, r.end.daemon.open_fds);
    s += &row(
        "daemon threads",
        r.start.daemon.threads,
        r.end.daemon.threads,
    );
    s += &row("drive RSS kB", r.start.drive.rss_kb, r.end.drive.rss_kb);
    s += &row("drive fds", r.start.drive.open_fds, r.end.drive.open_fds);
    s += &row(
        "/dev/shm iox2",
        r.start.shm.dev_shm_iox2,
        r.end.shm.dev_shm_iox2,
    );
    s += &row(
        "iceoryx2 files",
        r.start.shm.iceoryx2_files,
        r.end.shm.iceoryx2_files,
    );
    s += &format!(
        "mcap: {} bytes in {} segments (largest {} bytes), finished contiguous {:?}\n",
        r.mcap_bytes, r.mcap_segments, r.mcap_segment_max_bytes, r.mcap_ok
    );
    s
}
