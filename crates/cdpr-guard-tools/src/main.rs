//! `cdpr-guard-tools`: test and operations tools around the `cdpr-guard` daemon.
//!
//! - `kill-campaign`: SIGKILLs the daemon (`cdpr-guard run`, found next to this binary) at
//!   random moments while it logs and checks every recovered flight log (issue 8);
//! - `soak`: the daemon beside the drive for minutes, with cycle-time histograms and resource
//!   growth;
//! - `residual-table`: per failed cable, the offline table of poses where the remaining cables
//!   hold the platform statically (`cdpr-guard run --hold-tables`);
//! - `campaign`: the randomized fault campaign (mismatched plants, random flights, cuts /
//!   loss of effectiveness / torque bias / none; the guard core in lockstep vs the drive
//!   alone; endpoints with 95 % intervals), see [`rand_campaign`].
#![forbid(unsafe_code)]

mod campaign;
mod procinfo;
mod rand_campaign;
mod residual;
mod soak;
mod watch;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use cdpr_guard::GuardError;
use cdpr_guard::drive;
use cdpr_guard::setup::err;
use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    version,
    about = "cdpr-guard-tools: kill campaign, soak, residual tables and the randomized fault campaign of cdpr-guard"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Debug, Subcommand)]
enum Cmd {
    /// SIGKILL the daemon at random moments while it logs beside a drive; check every
    /// recovered MCAP (contiguous prefix, loss before the kill, shared memory back to baseline).
    KillCampaign {
        /// Robot description; default: the scenario's `robot` (if given, it must be that robot).
        #[arg(long)]
        robot: Option<PathBuf>,
        /// Scenario whose trajectory is flown in a loop (faults are stripped).
        #[arg(long)]
        scenario: PathBuf,
        /// Output folder (report `campaign.json`, failing rounds' files).
        #[arg(long, default_value = "out/kill-campaign")]
        out: PathBuf,
        /// Rounds.
        #[arg(long, default_value_t = 200)]
        kills: u32,
        /// Every n-th round is a clean SIGTERM stop instead (0: never).
        #[arg(long, default_value_t = 10)]
        term_every: u32,
        /// Shortest logging time before the signal, ms.
        #[arg(long, default_value_t = 50)]
        min_ms: u64,
        /// Longest logging time before the signal, ms.
        #[arg(long, default_value_t = 2000)]
        max_ms: u64,
        /// Allowed loss before a kill, ms.
        #[arg(long, default_value_t = 100.0)]
        max_loss_ms: f64,
        /// RNG seed of the kill times.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Keep the MCAP files of passing rounds.
        #[arg(long)]
        keep: bool,
        /// Let the daemons try SCHED_FIFO / mlockall / pinning (default: CDPR_GUARD_NO_RT=1).
        #[arg(long)]
        rt: bool,
        /// Record each round with a `cdpr-guard record` process (`run --recorder process`)
        /// instead of the daemon's writer thread.
        #[arg(long)]
        recorder_process: bool,
    },
    /// Run the daemon beside the drive (two processes, 1 kHz) on a looping nominal flight and
    /// report cycle times, deadline misses and resource growth (JSON + table).
    Soak {
        /// Robot description; default: the scenario's `robot` (if given, it must be that robot).
        #[arg(long)]
        robot: Option<PathBuf>,
        /// Scenario whose trajectory is flown in a loop (faults are stripped).
        #[arg(long)]
        scenario: PathBuf,
        /// Duration, minutes.
        #[arg(long, default_value_t = 10.0)]
        minutes: f64,
        /// Warm-up before the "start" resource snapshot, s.
        #[arg(long, default_value_t = 5.0)]
        warmup_s: f64,
        /// Output folder (`soak.json`, `soak.mcap`).
        #[arg(long, default_value = "out/soak")]
        out: PathBuf,
        /// Do not record the MCAP flight log.
        #[arg(long)]
        no_record: bool,
        /// Log rotation: a new MCAP segment every this many seconds (> 0); without it: no
        /// rotation, one `soak.mcap`.
        #[arg(long, value_name = "SECONDS")]
        mcap_segment_s: Option<f64>,
    },
    /// Per failed cable, the poses (collision-box grid x home and tilted orientations) where
    /// the remaining cables hold the platform statically, with their force capacity margin;
    /// one stamped JSON file per cable, `<out>/residual-table-cable<i>.json`.
    ResidualTable {
        /// Robot description.
        #[arg(long)]
        robot: PathBuf,
        /// Output folder (give it to `cdpr-guard run --hold-tables`).
        #[arg(long)]
        out: PathBuf,
        /// Grid step on every translational axis, m; default: the longest collision-box edge
        /// / 20.
        #[arg(long)]
        step_m: Option<f64>,
        /// Tension margin kept from both bounds of every remaining cable, N; default: 2 % of
        /// the largest tension range (at least the core's default degraded margin on every
        /// cable).
        #[arg(long)]
        margin: Option<f64>,
        /// Tilts, deg, comma separated (each gives +-tilt about world x and y, or +-phi for
        /// planar rigid bodies); default 10 for rigid bodies, none for point masses.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        tilt_deg: Option<Vec<f64>>,
        /// Only the home orientation (no tilts).
        #[arg(long, conflicts_with = "tilt_deg")]
        no_tilts: bool,
        /// Only these cables, comma separated (default: every cable).
        #[arg(long, value_delimiter = ',')]
        cable: Option<Vec<usize>>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Randomized fault campaign: per run a mismatched plant, a random flight and a fault
    /// (cut, loss of effectiveness, torque bias or none) at a random time, flown in process
    /// with the guard core in lockstep and by the drive alone; writes `campaign.json` and
    /// `campaign.md` (endpoints with 95 % intervals).
    Campaign {
        /// Robot description.
        #[arg(long)]
        robot: PathBuf,
        /// Runs.
        #[arg(long, default_value_t = 208)]
        runs: u32,
        /// Campaign seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Fault classes, comma separated, assigned round robin: cut, effectiveness, bias, none.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "cut,effectiveness,bias,none"
        )]
        faults: Vec<String>,
        /// Worker threads.
        #[arg(long, default_value_t = 2)]
        jobs: usize,
        /// Output folder.
        #[arg(long, default_value = "out/campaign")]
        out: PathBuf,
        /// Run length, s (>= 6; the last 4 s have no motion).
        #[arg(long, default_value_t = 16.0)]
        duration_s: f64,
        /// Peak flight speed limit, m/s (default per robot, see the module docs).
        #[arg(long)]
        v_max_m_s: Option<f64>,
        /// Scenario whose encoder and drive settings the runs use.
        #[arg(long)]
        base_scenario: Option<PathBuf>,
        /// Mismatch ranges, JSON (fields of `cdpr_drive_sim::MismatchRanges`; missing ones
        /// keep their defaults).
        #[arg(long)]
        mismatch: Option<PathBuf>,
        /// No plant mismatch (the plant is the robot file).
        #[arg(long, conflicts_with = "mismatch")]
        no_mismatch: bool,
        /// Publish measured tensions too (default: encoders and motor torques only).
        #[arg(long)]
        measure_tension: bool,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// At most this many MCAP flight logs of runs failing an endpoint with the guard.
        #[arg(long, default_value_t = 10)]
        max_mcap: usize,
        /// Record every run (up to `--max-mcap`), not only the failing ones.
        #[arg(long)]
        mcap_all: bool,
        /// Exit with an error (status 2) when the guard raised a false alarm or a cut was not
        /// named with the right cable (a CI gate).
        #[arg(long)]
        strict: bool,
        /// Draw flights without the inverse-dynamics tension check (the flights of the
        /// campaign before the check; for comparisons).
        #[arg(long)]
        no_flight_check: bool,
    },
}

fn rand_campaign_cmd(
    args: &rand_campaign::RandCampaignArgs,
    strict: bool,
) -> Result<(), GuardError> {
    let rep = rand_campaign::run_campaign(args)?;
    let js = to_json(&rep, "campaign report")?;
    write_file(&args.out.join("campaign.json"), &js)?;
    let md = rand_campaign::table(&rep);
    write_file(&args.out.join("campaign.md"), &md)?;
    println!(
        "campaign {}: {} runs {:?}, seed {}",
        rep.robot,
        rep.runs,
        rand_campaign::class_counts(&rep),
        rep.seed
    );
    println!("{md}");
    if strict {
        let (fa, missed) = rand_campaign::strict_failures(&rep);
        if fa > 0 || missed > 0 {
            return Err(err(
                "campaign",
                format!(
                    "--strict: {fa} false alarms, {missed} cuts not named with the right cable"
                ),
            ));
        }
    }
    Ok(())
}

fn to_json<T: serde::Serialize>(v: &T, context: &'static str) -> Result<String, GuardError> {
    serde_json::to_string_pretty(v).map_err(|source| GuardError::Json { context, source })
}

fn write_file(path: &Path, body: &str) -> Result<(), GuardError> {
    std::fs::write(path, body.as_bytes()).map_err(|source| GuardError::Io {
        action: "write",
        path: path.display().to_string(),
        source,
    })
}

fn kill_campaign(args: &campaign::CampaignArgs) -> Result<(), GuardError> {
    let rep = campaign::run(args)?;
    let js = to_json(&rep, "campaign report")?;
    write_file(&args.out.join("campaign.json"), &js)?;
    println!(
        "kill-campaign: {} rounds ({} SIGKILL, {} timed to a flush, {} SIGTERM): {} failures; \
         torn tails {}; loss (last published - last logged cycle) p50 {:.1} ms, max {:.1} ms \
         (limit {} ms; {} kills unobserved; recorder SCHED_FIFO in {} kills); silence (kill - last logged cycle) p50 {:.1} ms, \
         max {:.1} ms; \
         {} cycles recovered, {} counted drops; daemon objects left after any kill: {}; \
         drive objects ({}) left after it stopped: {}; machine-wide iceoryx2 objects \
         baseline {:?}, drive only {:?}, end {:?}",
        rep.rounds,
        rep.kills,
        rep.mid_flush_kills,
        rep.clean_stops,
        rep.failures,
        rep.torn_tails,
        rep.loss_ms_p50,
        rep.loss_ms_max,
        rep.max_loss_ms,
        rep.unobserved_kills,
        rep.recorder_rt_kills,
        rep.silence_ms_p50,
        rep.silence_ms_max,
        rep.cycles_recovered,
        rep.counted_drops,
        rep.per_round
            .iter()
            .map(|r| r.leftover_objects.len())
            .sum::<usize>(),
        rep.drive_objects,
        rep.drive_leftovers.len(),
        rep.shm_baseline,
        rep.shm_drive_only,
        rep.shm_end
    );
    if rep.failures > 0 {
        return Err(err("kill-campaign", format!("{} failures", rep.failures)));
    }
    Ok(())
}

fn run_soak(args: &soak::SoakArgs) -> Result<(), GuardError> {
    let rep = soak::run(args)?;
    let js = to_json(&rep, "soak report")?;
    write_file(&args.out.join("soak.json"), &js)?;
    println!("{}", soak::table(&rep));
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let r = match cli.cmd {
        Cmd::KillCampaign {
            robot,
            scenario,
            out,
            kills,
            term_every,
            min_ms,
            max_ms,
            max_loss_ms,
            seed,
            keep,
            rt,
            recorder_process,
        } => drive::resolve_robot(robot.as_deref(), &scenario).and_then(|robot| {
            kill_campaign(&campaign::CampaignArgs {
                robot,
                scenario,
                out,
                kills,
                term_every,
                min_ms,
                max_ms: max_ms.max(min_ms),
                max_loss_ms,
                seed,
                keep,
                rt,
                recorder_process,
            })
        }),
        Cmd::Soak {
            robot,
            scenario,
            minutes,
            warmup_s,
            out,
            no_record,
            mcap_segment_s,
        } => drive::resolve_robot(robot.as_deref(), &scenario).and_then(|robot| {
            run_soak(&soak::SoakArgs {
                robot,
                scenario,
                out,
                minutes,
                warmup_s,
                record: !no_record,
                mcap_segment_s,
            })
        }),
        Cmd::ResidualTable {
            robot,
            out,
            step_m,
            margin,
            tilt_deg,
            no_tilts,
            cable,
            quiet,
        } => residual::run(&residual::ResidualArgs {
            robot,
            out,
            step_m,
            margin_n: margin,
            tilt_deg: if no_tilts { Some(Vec::new()) } else { tilt_deg },
            cables: cable,
            quiet,
        })
        .map(|_| ()),
        Cmd::Campaign {
            robot,
            runs,
            seed,
            faults,
            jobs,
            out,
            duration_s,
            v_max_m_s,
            base_scenario,
            mismatch,
            no_mismatch,
            measure_tension,
            quiet,
            max_mcap,
            mcap_all,
            strict,
            no_flight_check,
        } => faults
            .iter()
            .map(|f| {
                rand_campaign::FaultClass::parse(f).ok_or_else(|| {
                    err(
                        "campaign",
                        format!("unknown fault class {f:?} (cut, effectiveness, bias, none)"),
                    )
                })
            })
            .collect::<Result<Vec<_>, _>>()
            .and_then(|faults| {
                rand_campaign_cmd(
                    &rand_campaign::RandCampaignArgs {
                        robot,
                        runs,
                        seed,
                        faults,
                        jobs,
                        out,
                        duration_s,
                        v_max_m_s,
                        base_scenario,
                        mismatch,
                        no_mismatch,
                        measure_tension,
                        quiet,
                        no_flight_check,
                        max_mcap,
                        mcap_all,
                    },
                    strict,
                )
            }),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("cdpr-guard-tools: {e}");
            ExitCode::from(2)
        }
    }
}
