//! `cdpr-guard-tools kill-campaign`: SIGKILL the daemon at random moments while it logs beside a
//! running drive, then check every recovered MCAP (issue 8, MCAP integrity).
//!
//! One drive flies a looping nominal scenario for the whole campaign. Each round starts
//! `cdpr-guard run --arm --mcap <out>/kill_NNN.mcap` as a child, waits until its recorder has
//! written the file header, lets it log for a random time and kills it with SIGKILL. Every
//! other round the kill waits, after the random delay, for the file to grow (a flush being
//! written) and kills at once: mid-flush. Every `--term-every`-th round stops the daemon with
//! SIGTERM instead and requires a finished file (summary + footer). After each round the dead
//! node is cleaned up (as the next daemon would on start) and none of the killed daemon's
//! iceoryx2 objects may remain (attributed exactly: its node id and port ids, read from its node
//! directory before the kill); after the drive stops, none of the drive's node, port or service
//! objects may remain. The machine-wide object counts are reported too, but other iceoryx2
//! users on a shared machine make them informative only.
//!
//! Loss: a status watcher ([`crate::watch::StatusWatch`]) subscribed to the daemon's status
//! frames gives the stamp of the last cycle the daemon published before the kill; the loss is
//! that stamp minus the last cycle recovered from the file (the daemon's output the kill took
//! from the log). The time from the last recovered cycle to the signal (`silence_ms`) is
//! reported too: it adds any stretch in which the loaded host did not run the daemon at all.
//!
//! `--recorder-process`: each round starts a `cdpr-guard record` process on the round's file
//! first and the daemon with `--recorder process`; after the kill the recorder must notice
//! the daemon's death by itself, write every record it received and finish the file, so such
//! a round also requires a finished file (summary + footer, no torn tail) holding exactly the
//! cycles the recorder reports it wrote, and leaves none of the daemon's two nodes' objects.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use cdpr_guard::GuardError;
use cdpr_guard::recorder::verify::{Integrity, check_log};
use serde::Serialize;

use crate::procinfo::{
    NodeObjects, ShmFootprint, cleanup_dead_nodes, leftovers, node_of_pid, nodes_of_pid,
    shm_footprint,
};
use crate::watch::StatusWatch;
use cdpr_guard::setup::err;
use cdpr_guard::{drive, rt};

/// Campaign settings.
#[derive(Debug, Clone)]
pub struct CampaignArgs {
    /// Robot file.
    pub robot: PathBuf,
    /// Scenario whose trajectory is looped (faults stripped).
    pub scenario: PathBuf,
    /// Output folder.
    pub out: PathBuf,
    /// Rounds.
    pub kills: u32,
    /// Every n-th round is a clean SIGTERM stop (0: never).
    pub term_every: u32,
    /// Random logging time range, ms.
    pub min_ms: u64,
    /// Random logging time range, ms.
    pub max_ms: u64,
    /// Allowed loss before the kill, ms.
    pub max_loss_ms: f64,
    /// RNG seed.
    pub seed: u64,
    /// Keep the MCAP files of passing rounds.
    pub keep: bool,
    /// Let the daemons try their real-time set-up (else `CDPR_GUARD_NO_RT=1`).
    pub rt: bool,
    /// Record with a separate `cdpr-guard record` process (`run --recorder process`).
    pub recorder_process: bool,
}

/// One round.
#[derive(Debug, Clone, Serialize)]
pub struct Round {
    /// Round number.
    pub round: u32,
    /// `uniform`, `mid_flush` or `sigterm`.
    pub mode: &'static str,
    /// Time from the recorder's start to the signal, ms.
    pub logged_ms: f64,
    /// File size, bytes.
    pub bytes: u64,
    /// Cycles recovered.
    pub cycles: u64,
    /// Reading stopped at a truncated record.
    pub torn_tail: bool,
    /// Finished file (summary + footer).
    pub finished: bool,
    /// Lost before the kill, ms (`None` for SIGTERM rounds): the last cycle the daemon
    /// published on the wire minus the last cycle recovered from the file (`silence_ms` when
    /// the watcher saw no status frame of this daemon).
    pub loss_ms: Option<f64>,
    /// Signal time minus the last cycle recovered from the file, ms (`None` for SIGTERM).
    pub silence_ms: Option<f64>,
    /// The watcher saw a status frame of this round's daemon.
    pub observed: bool,
    /// The daemon's recorder thread obtained SCHED_FIFO (`rt_recorder_sched_fifo = yes` in
    /// the recovered file's metadata; needs `--rt` and the privilege).
    pub recorder_rt: bool,
    /// Drops counted by the recorder.
    pub counted_drops: u64,
    /// Longest step between consecutive recovered cycles, ms (a stalled daemon).
    pub max_cycle_step_ms: f64,
    /// Contiguous prefix (see `Integrity::is_contiguous_prefix`).
    pub contiguous: bool,
    /// Dead nodes cleaned after the round.
    pub cleaned_nodes: u64,
    /// Ports the daemon's node owned (from its node directory, before the signal).
    pub daemon_ports: usize,
    /// The daemon's iceoryx2 objects left after the cleanup (must be empty).
    pub leftover_objects: Vec<String>,
    /// Machine-wide iceoryx2 objects after the cleanup (informative).
    pub shm_after: ShmFootprint,
    /// Recorder process only: why it ended (`daemon_dead`, `end_of_run`, ...).
    pub recorder_ended: Option<String>,
    /// Recorder process only: cycles it reports written (must equal `cycles`).
    pub recorder_written: Option<u64>,
    /// Recorder process only: frames it lost to a full queue or rejected.
    pub recorder_lost: Option<u64>,
    /// Everything required held.
    pub ok: bool,
    /// Why not.
    pub failure: Option<String>,
}

/// Campaign result.
#[derive(Debug, Clone, Serialize)]
pub struct CampaignReport {
    /// Rounds run.
    pub rounds: u32,
    /// SIGKILL rounds.
    pub kills: u32,
    /// Of which timed to a flush.
    pub mid_flush_kills: u32,
    /// SIGTERM rounds.
    pub clean_stops: u32,
    /// Rounds that failed a check.
    pub failures: u32,
    /// SIGKILL rounds whose file ended in a torn record.
    pub torn_tails: u32,
    /// Loss before the kill, ms: median and maximum over the SIGKILL rounds.
    pub loss_ms_p50: f64,
    /// Maximum loss, ms.
    pub loss_ms_max: f64,
    /// Time from the last recovered cycle to the kill, ms: median over the SIGKILL rounds.
    pub silence_ms_p50: f64,
    /// Maximum of the same, ms.
    pub silence_ms_max: f64,
    /// SIGKILL rounds where the watcher saw no status frame (loss = silence there).
    pub unobserved_kills: u32,
    /// SIGKILL rounds whose recorder (thread or process) ran with SCHED_FIFO.
    pub recorder_rt_kills: u32,
    /// The rounds recorded with a separate recorder process.
    pub recorder_process: bool,
    /// Allowed loss, ms.
    pub max_loss_ms: f64,
    /// Cycles recovered in total.
    pub cycles_recovered: u64,
    /// Drops counted in total.
    pub counted_drops: u64,
    /// The drive's node, port and service objects left after it stopped (must be empty).
    pub drive_leftovers: Vec<String>,
    /// Ports + services of the drive's node (what was checked).
    pub drive_objects: usize,
    /// Machine-wide iceoryx2 objects before the drive started (informative).
    pub shm_baseline: ShmFootprint,
    /// With only the drive running.
    pub shm_drive_only: ShmFootprint,
    /// After the drive stopped and dead nodes were cleaned.
    pub shm_end: ShmFootprint,
    /// Per round.
    pub per_round: Vec<Round>,
}

/// splitmix64: a tiny seeded generator (the campaign needs no statistical quality).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn range(&mut self, lo: u64, hi: u64) -> u64 {
        lo + self.next() % (hi.saturating_sub(lo) + 1)
    }
}

fn file_len(p: &Path) -> u64 {
    std::fs::metadata(p).map_or(0, |m| m.len())
}

/// Waits (polling) until `cond` or `timeout`; returns whether it held.
fn wait_until(timeout: Duration, poll: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < timeout {
        if cond() {
            return true;
        }
        std::thread::sleep(poll);
    }
    cond()
}

/// Cleans up dead nodes until none of `node`'s objects remain (retrying for up to 2 s).
fn settle(node: &NodeObjects, with_services: bool) -> (u64, Vec<String>) {
    let mut cleaned = 0;
    let mut left = Vec::new();
    for _ in 0..20 {
        cleaned += cleanup_dead_nodes();
        left = leftovers(node, with_services);
        if left.is_empty() {
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    (cleaned, left)
}

/// The node of `pid`, waiting up to 5 s for it to appear.
fn wait_node(pid: u32) -> Option<NodeObjects> {
    let mut found = None;
    wait_until(Duration::from_secs(5), Duration::from_millis(5), || {
        found = node_of_pid(pid).filter(|n| !n.ports.is_empty());
        found.is_some()
    });
    found
}

fn judge(r: &mut Round, chk: &Integrity, args: &CampaignArgs) {
    let mut why = Vec::new();
    if !chk.is_contiguous_prefix() {
        why.push(format!(
            "not a contiguous prefix: unexplained {} mismatched {} reversals {} channels {:?}",
            chk.unexplained_missing, chk.mismatched_channels, chk.time_reversals, chk.channels
        ));
    }
    if args.recorder_process {
        // the recorder outlives the daemon: whatever the signal, the file is finished and holds
        // every cycle the recorder wrote
        if !chk.finished || chk.torn_tail || chk.summary_messages != Some(chk.messages) {
            why.push(format!(
                "recorder process left an unfinished file: finished {} torn {} summary {:?} read {}",
                chk.finished, chk.torn_tail, chk.summary_messages, chk.messages
            ));
        }
        if r.recorder_written != Some(chk.cycles) {
            why.push(format!(
                "recorder reports {:?} cycles written, file holds {} (ended {:?})",
                r.recorder_written, chk.cycles, r.recorder_ended
            ));
        }
    }
    if r.mode == "sigterm" {
        if !chk.finished || chk.torn_tail || chk.summary_messages != Some(chk.messages) {
            why.push(format!(
                "clean stop not finished: finished {} torn {} summary {:?} read {}",
                chk.finished, chk.torn_tail, chk.summary_messages, chk.messages
            ));
        }
    } else if r.loss_ms.is_none_or(|l| l > args.max_loss_ms) {
        why.push(format!("loss {:?} ms > {} ms", r.loss_ms, args.max_loss_ms));
    }
    if r.daemon_ports == 0 {
        why.push("daemon node not found".into());
    }
    if !r.leftover_objects.is_empty() {
        why.push(format!(
            "daemon iceoryx2 objects left: {:?}",
            r.leftover_objects
        ));
    }
    r.ok = why.is_empty();
    r.failure = (!why.is_empty()).then(|| why.join("; "));
}

/// What a recorder process printed when it ended (its `RemoteReport`, the fields used here).
#[derive(Debug, Clone, Default, serde::Deserialize)]
struct RecorderOutcome {
    #[serde(default)]
    ended: String,
    cycles_written: Option<u64>,
    lost_frames: Option<u64>,
    rejected_frames: Option<u64>,
}

/// Waits up to 10 s for the recorder process to end by itself (it notices the daemon's death
/// or end), else kills it; parses its report.
fn wait_recorder(mut r: std::process::Child) -> RecorderOutcome {
    let ended = wait_until(Duration::from_secs(10), Duration::from_millis(5), || {
        matches!(r.try_wait(), Ok(Some(_)))
    });
    if !ended {
        rt::kill9(r.id());
    }
    let mut text = String::new();
    if let Some(mut out) = r.stdout.take() {
        let _ = std::io::Read::read_to_string(&mut out, &mut text);
    }
    let _ = r.wait();
    let mut o: RecorderOutcome = serde_json::from_str(text.trim()).unwrap_or_default();
    if !ended {
        o.ended = "killed: did not end within 10 s".into();
    }
    o
}

fn one_round(
    k: u32,
    args: &CampaignArgs,
    instance: &str,
    rng: &mut Rng,
    watch: &StatusWatch,
) -> Result<Round, GuardError> {
    watch.reset();
    let round_start_ns = cdpr_wire::monotonic_ns();
    let exe = drive::guard_binary()?;
    let mcap = args.out.join(format!("kill_{k:03}.mcap"));
    let _ = std::fs::remove_file(&mcap);
    let mode = if args.term_every > 0 && (k + 1).is_multiple_of(args.term_every) {
        "sigterm"
    } else if k % 2 == 1 {
        "mid_flush"
    } else {
        "uniform"
    };
    let recorder = if args.recorder_process {
        let mut rc = Command::new(&exe);
        if !args.rt {
            rc.env(rt::NO_RT_ENV, "1");
        }
        Some(
            rc.arg("record")
                .arg("--robot")
                .arg(&args.robot)
                .arg("--instance")
                .arg(instance)
                .arg("--mcap")
                .arg(&mcap)
                .arg("--wait-s")
                .arg("30")
                .stdout(Stdio::piped())
                .stderr(Stdio::null())
                .spawn()
                .map_err(|e| err("spawn cdpr-guard record", e))?,
        )
    } else {
        None
    };
    let mut cmd = Command::new(exe);
    if !args.rt {
        cmd.env(rt::NO_RT_ENV, "1");
    }
    cmd.arg("run");
    if args.recorder_process {
        cmd.args(["--recorder", "process"]);
    }
    let mut child = cmd
        .arg("--robot")
        .arg(&args.robot)
        .arg("--instance")
        .arg(instance)
        .arg("--arm")
        .arg("--mcap")
        .arg(&mcap)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .map_err(|e| err("spawn cdpr-guard run", e))?;
    // the recorder writes and flushes the header + run metadata when it starts
    let started = wait_until(Duration::from_secs(20), Duration::from_millis(1), || {
        file_len(&mcap) > 0
    });
    if !started {
        rt::kill9(child.id());
        let _ = child.wait();
        if let Some(mut r) = recorder {
            rt::kill9(r.id());
            let _ = r.wait();
        }
        return Err(err("kill-campaign", format!("round {k}: no recorder file")));
    }
    let node = wait_node(child.id()).unwrap_or_default();
    // the daemon's other node (the record publisher's), if any
    let mut nodes = nodes_of_pid(child.id());
    nodes.retain(|n| n.node_id != node.node_id);
    let delay = rng.range(args.min_ms, args.max_ms);
    std::thread::sleep(Duration::from_millis(delay));
    if mode == "mid_flush" {
        let len0 = file_len(&mcap);
        wait_until(
            Duration::from_millis(500),
            Duration::from_micros(100),
            || file_len(&mcap) != len0,
        );
    }
    let signal_ns = cdpr_wire::monotonic_ns();
    if mode == "sigterm" {
        rt::terminate(child.id());
    } else {
        rt::kill9(child.id());
    }
    let _ = child.wait();
    // frames published before the kill are still in shared memory: let the watcher drain them
    std::thread::sleep(Duration::from_millis(30));
    let rec_report = recorder.map(wait_recorder);
    let published = watch
        .latest_published_ns()
        .filter(|&t| t >= round_start_ns && t <= signal_ns);
    let chk = check_log(&mcap)?;
    let (mut cleaned, mut left) = settle(&node, false);
    for n in &nodes {
        let (c, l) = settle(n, false);
        cleaned += c;
        left.extend(l);
    }
    let mut r = Round {
        round: k,
        mode,
        logged_ms: chk
            .recorder_start_ns
            .map_or(0.0, |s| signal_ns.saturating_sub(s) as f64 * 1e-6),
        bytes: chk.bytes,
        cycles: chk.cycles,
        torn_tail: chk.torn_tail,
        finished: chk.finished,
        loss_ms: (mode != "sigterm")
            .then(|| {
                chk.loss_before_ns(published.unwrap_or(signal_ns))
                    .map(|l| l as f64 * 1e-6)
            })
            .flatten(),
        silence_ms: (mode != "sigterm")
            .then(|| chk.loss_before_ns(signal_ns).map(|l| l as f64 * 1e-6))
            .flatten(),
        observed: published.is_some(),
        recorder_rt: chk.meta.get("rt_recorder_sched_fifo").map(String::as_str) == Some("yes"),
        counted_drops: chk.counted_drops,
        max_cycle_step_ms: chk.max_cycle_step_ns as f64 * 1e-6,
        contiguous: chk.is_contiguous_prefix(),
        cleaned_nodes: cleaned,
        daemon_ports: node.ports.len() + nodes.iter().map(|n| n.ports.len()).sum::<usize>(),
        leftover_objects: left,
        shm_after: shm_footprint(),
        recorder_ended: rec_report.as_ref().map(|r| r.ended.clone()),
        recorder_written: rec_report.as_ref().and_then(|r| r.cycles_written),
        recorder_lost: rec_report
            .as_ref()
            .and_then(|r| Some(r.lost_frames? + r.rejected_frames?)),
        ok: false,
        failure: None,
    };
    judge(&mut r, &chk, args);
    if r.ok && !args.keep {
        let _ = std::fs::remove_file(&mcap);
    }
    Ok(r)
}

/// Runs the campaign.
///
/// # Errors
/// Set-up failures (drive, files); check failures are reported in the result, not errors.
pub fn run(args: &CampaignArgs) -> Result<CampaignReport, GuardError> {
    std::fs::create_dir_all(&args.out).map_err(|source| GuardError::Io {
        action: "create",
        path: args.out.display().to_string(),
        source,
    })?;
    let instance = format!("kill{}", std::process::id());
    let budget_s = f64::from(args.kills) * (args.max_ms as f64 * 1e-3 + 3.0) + 60.0;
    let scenario = drive::write_looping_scenario(
        &args.scenario,
        &args.robot,
        budget_s,
        &args.out,
        "campaign_scenario",
    )?;
    cleanup_dead_nodes();
    let baseline = shm_footprint();
    let drive = drive::DriveChild::spawn(
        &args.robot,
        &scenario,
        &instance,
        &args.out.join("truth.json"),
    )?;
    let drive_node = wait_node(drive.id()).unwrap_or_default();
    let hash = cdpr_model::Robot::from_toml_path(&args.robot)
        .map_err(|e| GuardError::Config {
            path: args.robot.display().to_string(),
            message: e.to_string(),
        })?
        .config_hash();
    let watch = StatusWatch::start(&instance, hash)?;
    std::thread::sleep(Duration::from_millis(500));
    if drive.exit_status().is_some() {
        // the drive could not start: fail before the first round, with its error
        let end = drive.finish();
        return Err(err("kill-campaign", end.describe()));
    }
    let drive_only = shm_footprint();
    let mut rng = Rng(args.seed);
    let mut rounds = Vec::new();
    let mut result = Ok(());
    for k in 0..args.kills {
        match one_round(k, args, &instance, &mut rng, &watch) {
            Ok(r) => {
                eprintln!(
                    "round {k:3} {:9} logged {:7.1} ms loss {:>6} ms silence {:>6} ms cycles {:5} max step {:6.1} ms torn {} {}",
                    r.mode,
                    r.logged_ms,
                    r.loss_ms.map_or("-".into(), |l| format!("{l:.1}")),
                    r.silence_ms.map_or("-".into(), |l| format!("{l:.1}")),
                    r.cycles,
                    r.max_cycle_step_ms,
                    r.torn_tail,
                    if r.ok { "ok" } else { "FAIL" }
                );
                if let Some(f) = &r.failure {
                    eprintln!("    {f}");
                }
                rounds.push(r);
            }
            Err(e) => {
                result = Err(e);
                break;
            }
        }
    }
    drop(watch);
    drive.finish();
    let (_, mut drive_leftovers) = settle(&drive_node, true);
    if drive_node.ports.is_empty() {
        drive_leftovers.push("drive node not found".into());
    }
    let shm_end = shm_footprint();
    result?;
    let kills: Vec<&Round> = rounds.iter().filter(|r| r.mode != "sigterm").collect();
    let mut losses: Vec<f64> = kills.iter().filter_map(|r| r.loss_ms).collect();
    losses.sort_by(f64::total_cmp);
    let mut silences: Vec<f64> = kills.iter().filter_map(|r| r.silence_ms).collect();
    silences.sort_by(f64::total_cmp);
    Ok(CampaignReport {
        rounds: rounds.len() as u32,
        kills: kills.len() as u32,
        mid_flush_kills: kills.iter().filter(|r| r.mode == "mid_flush").count() as u32,
        clean_stops: rounds.iter().filter(|r| r.mode == "sigterm").count() as u32,
        failures: rounds.iter().filter(|r| !r.ok).count() as u32
            + u32::from(!drive_leftovers.is_empty()),
        torn_tails: kills.iter().filter(|r| r.torn_tail).count() as u32,
        loss_ms_p50: losses.get(losses.len() / 2).copied().unwrap_or(0.0),
        loss_ms_max: losses.last().copied().unwrap_or(0.0),
        max_loss_ms: args.max_loss_ms,
        silence_ms_p50: silences.get(silences.len() / 2).copied().unwrap_or(0.0),
        silence_ms_max: silences.last().copied().unwrap_or(0.0),
        unobserved_kills: kills.iter().filter(|r| !r.observed).count() as u32,
        recorder_rt_kills: kills.iter().filter(|r| r.recorder_rt).count() as u32,
        recorder_process: args.recorder_process,
        cycles_recovered: rounds.iter().map(|r| r.cycles).sum(),
        counted_drops: rounds.iter().map(|r| r.counted_drops).sum(),
        drive_objects: drive_node.ports.len() + drive_node.services.len(),
        drive_leftovers,
        shm_baseline: baseline,
        shm_drive_only: drive_only,
        shm_end,
        per_round: rounds,
    })
}
