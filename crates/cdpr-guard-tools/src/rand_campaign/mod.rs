//! `campaign`: the randomized fault campaign of issue 14.
//!
//! Every run draws from its seed ([`run::run_seed`]) a plant that differs from the robot file
//! (`cdpr_drive_sim::Mismatch`, default ranges in `cdpr_drive_sim::mismatch`), a random
//! rest-to-rest flight from home through statically feasible points of the collision box
//! (inset 15 % per side, peak speeds in [0.3, 1] x the speed limit, the last 4 s at rest;
//! each segment redrawn until the nominal inverse dynamics flies it with margin, see
//! `run::FlightCheck`),
//! and a fault of its class at a random time of the flight on a random cable: a cut, a loss of
//! effectiveness (30-80 % of the motor torque reaches the drum: `slip_cable`), a motor torque
//! bias (+-10-30 % of the cable's static torque at home: `torque_bias`), or none. The same
//! draws are flown by three methods in process, faster than real time: with the guard core in
//! lockstep (wire frames between `DriveSim` and `Supervisor`, armed on cycle 10), by the drive
//! alone, and by the oracle (the same guard core told the fault at onset through
//! `Supervisor::declare_external_fault`: it takes the break branch for the faulted cable on
//! the fault's first sample; on fault-free runs it is the guard).
//!
//! Endpoints ([`run::Outcome`]) per fault class and method, with 95 % Wilson intervals
//! (exact Poisson for false alarms per armed hour): platform lost (left the collision box, a
//! healthy cable below its lower bound (`run::LOWER_TOLERANCE_FRACTION`; never on a cable whose
//! `tension_min` is 0) or above its limit for more than 20 ms, or not at rest at the end; a
//! cable below 1 mN for more than 20 ms, the earlier slack definition, is reported apart);
//! the fault declared naming the faulted cable; declaration delay p50 / p99 / max; false
//! alarms per armed hour (declarations before the fault; the exposure is the armed time before
//! the fault or the first declaration); the smallest tension margin; time to rest.
//!
//! The guard declares a broken cable (the break detector) or an actuator fault that is not a
//! cut (`supervisor::actuator`: loss of effectiveness or torque bias, the drive keeps
//! control). "Right cable" counts the first declaration after the fault naming the faulted
//! cable, whoever made it; "right cable and class" also needs its class: a cut declared by the
//! break detector, an effectiveness or bias fault named by the actuator monitor, which then
//! decides that class (its delay is to the class decision). The oracle declares every fault
//! class as a broken cable.

pub mod run;
pub mod stats;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use cdpr_drive_sim::{DriveSettings, EncoderModel, MismatchRanges, Scenario};
use cdpr_guard::GuardError;
use cdpr_guard::setup::err;
use rayon::prelude::*;
use serde::Serialize;

use run::{Method, RunResult, RunSettings};
use stats::{percentile, poisson_exact_95, wilson_95};

/// Stack of each campaign worker thread, bytes.
pub const RUN_STACK_BYTES: usize = 64 << 20;

/// Fault class of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultClass {
    /// Cable cut.
    Cut,
    /// Loss of effectiveness.
    Effectiveness,
    /// Motor torque bias.
    Bias,
    /// No fault.
    None,
}

impl FaultClass {
    /// Parses `cut`, `effectiveness`, `bias`, `none`.
    pub fn parse(s: &str) -> Option<Self> {
        match s.trim() {
            "cut" => Some(Self::Cut),
            "effectiveness" | "loe" => Some(Self::Effectiveness),
            "bias" => Some(Self::Bias),
            "none" => Some(Self::None),
            _ => None,
        }
    }

    /// Name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Cut => "cut",
            Self::Effectiveness => "effectiveness",
            Self::Bias => "bias",
            Self::None => "none",
        }
    }
}

/// Arguments of `campaign`.
#[derive(Debug, Clone)]
pub struct RandCampaignArgs {
    /// Robot description.
    pub robot: PathBuf,
    /// Runs.
    pub runs: u32,
    /// Campaign seed.
    pub seed: u64,
    /// Fault classes, assigned round robin (run k gets `faults[k % len]`).
    pub faults: Vec<FaultClass>,
    /// Worker threads.
    pub jobs: usize,
    /// Output folder.
    pub out: PathBuf,
    /// Run length, s.
    pub duration_s: f64,
    /// Speed limit, m/s (default per robot: [`default_v_max_m_s`]).
    pub v_max_m_s: Option<f64>,
    /// Scenario whose encoder and drive settings are used (default: 0.5 counts angle noise,
    /// 0.005 rad/s rate noise, 2 Hz drive bandwidth, damping ratio 1, 20 ms watchdog).
    pub base_scenario: Option<PathBuf>,
    /// Mismatch ranges as a JSON file (default: `MismatchRanges::default`).
    pub mismatch: Option<PathBuf>,
    /// No plant mismatch at all.
    pub no_mismatch: bool,
    /// Publish measured tensions (default: encoders and motor torques only).
    pub measure_tension: bool,
    /// No progress bar.
    pub quiet: bool,
    /// Draw flights without the inverse-dynamics check (the campaign's flights before it).
    pub no_flight_check: bool,
    /// At most this many MCAP flight logs of runs that fail an endpoint with the guard.
    pub max_mcap: usize,
    /// Record every run (up to `max_mcap`), not only failing ones.
    pub mcap_all: bool,
}

/// Default speed limit of the shipped robots, m/s: `stadium_camera` 9 (issue 14's flights),
/// the planar ones 0.6 / 0.3 (the nominal speeds of the lockstep false-alarm campaign),
/// `spatial_cube_4` 0.6, `ipanema_2` 1.0; other robots: 10 % of the longest box edge per s.
pub fn default_v_max_m_s(robot: &cdpr_model::Robot) -> f64 {
    match robot.name() {
        "stadium_camera" | "stadium_uneven" => 9.0,
        "planar_square_4" | "planar_square_4_ch4" => 0.6,
        "prototype_2dof" | "prototype_2dof_200n" => 0.3,
        "spatial_cube_4" => 0.6,
        "ipanema_2" | "ipanema_8" => 1.0,
        _ => {
            let b = robot.collision_box();
            let e = b.max_in_world - b.min_in_world;
            0.1 * e.max()
        }
    }
}

/// An endpoint count with its 95 % Wilson interval.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Rate {
    /// Count.
    pub k: u64,
    /// Trials.
    pub n: u64,
    /// Fraction.
    pub p: f64,
    /// Wilson lower bound.
    pub lo: f64,
    /// Wilson upper bound.
    pub hi: f64,
}

impl Rate {
    fn new(k: u64, n: u64) -> Self {
        let (lo, hi) = wilson_95(k, n);
        Self {
            k,
            n,
            p: if n > 0 { k as f64 / n as f64 } else { f64::NAN },
            lo,
            hi,
        }
    }

    fn cell(&self) -> String {
        if self.n == 0 {
            return "-".into();
        }
        format!(
            "{}/{} ({:.1} %, {:.1}-{:.1})",
            self.k,
            self.n,
            100.0 * self.p,
            100.0 * self.lo,
            100.0 * self.hi
        )
    }
}

/// Summary of one fault class and method.
#[derive(Debug, Clone, Serialize)]
pub struct ClassSummary {
    /// Class.
    pub class: FaultClass,
    /// Method (`guard`, `no_guard`, `oracle`).
    pub method: &'static str,
    /// Runs.
    pub runs: u64,
    /// Platform lost.
    pub lost: Rate,
    /// Lost by leaving the box / slack / over limit / not at rest.
    pub lost_causes: [u64; 4],
    /// Runs with a healthy cable below 1 mN for more than 20 ms (the slack endpoint's earlier
    /// definition; not counted in `lost`).
    pub slack_1mn: u64,
    /// Declared naming the faulted cable (guard and oracle; fault runs).
    pub right_cable: Rate,
    /// Declared naming another cable after the fault.
    pub wrong_cable: Rate,
    /// Declaration delay of the right-cable runs, ms: p50, p99, max.
    pub delay_ms: [Option<f64>; 3],
    /// Declared with the right cable and class (guard and oracle; fault runs).
    pub right_class: Rate,
    /// Delay to the class of the right-class runs, ms: p50, p99, max.
    pub class_delay_ms: [Option<f64>; 3],
    /// Smallest tension margin over the runs, N, and the median of the per-run minima.
    pub min_margin_n: [Option<f64>; 2],
    /// Time to rest, s: p50, max.
    pub time_to_rest_s: [Option<f64>; 2],
}

/// False alarms of the guard over the whole campaign.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct FalseAlarms {
    /// Declarations before the fault (or on fault-free runs).
    pub count: u64,
    /// Armed exposure, h.
    pub armed_h: f64,
    /// Rate, 1/h.
    pub per_h: f64,
    /// Exact Poisson 95 % interval of the rate, 1/h.
    pub per_h_lo: f64,
    /// Upper bound, 1/h.
    pub per_h_hi: f64,
    /// Armed exposure of the fault-free runs only, h, and their false alarms.
    pub fault_free_h: f64,
    /// False alarms of fault-free runs.
    pub fault_free_count: u64,
}

/// The campaign report (`campaign.json`).
#[derive(Debug, Serialize)]
pub struct Report {
    /// Robot.
    pub robot: String,
    /// Robot config hash.
    pub config_hash: u64,
    /// Campaign seed.
    pub seed: u64,
    /// Runs.
    pub runs: u32,
    /// Run length, s.
    pub duration_s: f64,
    /// Speed limit, m/s.
    pub v_max_m_s: f64,
    /// Worker threads.
    pub jobs: usize,
    /// Mismatch ranges.
    pub mismatch: MismatchRanges,
    /// Measured tensions published.
    pub measure_tension: bool,
    /// Wall time, s.
    pub wall_s: f64,
    /// Simulated time (every flight flown: guard, no guard, and the oracle on fault runs), s.
    pub simulated_s: f64,
    /// Simulated s per wall s (every flight flown).
    pub realtime_ratio: f64,
    /// Per class and method.
    pub summary: Vec<ClassSummary>,
    /// Guard false alarms.
    pub false_alarms: FalseAlarms,
    /// Flight segments redrawn by the inverse-dynamics check, over all runs.
    pub flight_rejections: u64,
    /// Runs whose drawn flight keeps the check's margins over its whole length.
    pub flights_passing_check: u64,
    /// What the oracle method is (see the module docs).
    pub oracle: &'static str,
    /// Runs that failed an endpoint with the guard (indices).
    pub failing_runs: Vec<u32>,
    /// MCAP flight logs written (file names in the output folder; the guard's cycles of the
    /// first `max_mcap` failing runs, replayable with `cdpr_guard::replay::replay_log`).
    pub mcap_files: Vec<String>,
    /// Every run.
    pub per_run: Vec<RunResult>,
}

fn base_settings(
    args: &RandCampaignArgs,
) -> Result<(EncoderModel, DriveSettings, f64), GuardError> {
    match &args.base_scenario {
        Some(p) => {
            let sc = Scenario::from_toml_path(p)
                .map_err(|e| err("campaign", format!("{}: {e}", p.display())))?;
            Ok((sc.encoder, sc.drive, sc.period_s))
        }
        None => Ok((
            EncoderModel {
                angle_noise_counts: 0.5,
                rate_noise_rad_s: 0.005,
                measure_tension: false,
                tension_noise_n: 0.0,
            },
            DriveSettings {
                command_timeout_s: 0.02,
                bandwidth_hz: 2.0,
                damping_ratio: 1.0,
            },
            0.001,
        )),
    }
}

fn summarize(results: &[RunResult], class: FaultClass, method: Method) -> ClassSummary {
    let guard = method != Method::NoGuard;
    let rs: Vec<_> = results
        .iter()
        .filter(|r| r.draw.class == class)
        .map(|r| r.outcome(method))
        .collect();
    let n = rs.len() as u64;
    let count = |f: &dyn Fn(&run::Outcome) -> bool| rs.iter().filter(|o| f(o)).count() as u64;
    let fault = class != FaultClass::None;
    let delays: Vec<f64> = rs.iter().filter_map(|o| o.delay_ms).collect();
    let class_delays: Vec<f64> = rs
        .iter()
        .filter(|o| o.right_class)
        .filter_map(|o| o.class_delay_ms)
        .collect();
    let margins: Vec<f64> = rs
        .iter()
        .map(|o| o.min_margin_n)
        .filter(|x| x.is_finite())
        .collect();
    let rest: Vec<f64> = rs.iter().filter_map(|o| o.time_to_rest_s).collect();
    ClassSummary {
        class,
        method: method.name(),
        runs: n,
        lost: Rate::new(count(&|o| o.lost), n),
        lost_causes: [
            count(&|o| o.left_box),
            count(&|o| o.slack),
            count(&|o| o.over_limit),
            count(&|o| o.not_at_rest),
        ],
        slack_1mn: count(&|o| o.slack_1mn),
        right_cable: Rate::new(
            count(&|o| o.right_cable),
            if guard && fault { n } else { 0 },
        ),
        wrong_cable: Rate::new(
            count(&|o| o.wrong_cable),
            if guard && fault { n } else { 0 },
        ),
        delay_ms: [
            percentile(&delays, 0.5),
            percentile(&delays, 0.99),
            percentile(&delays, 1.0),
        ],
        right_class: Rate::new(
            count(&|o| o.right_class),
            if guard && fault { n } else { 0 },
        ),
        class_delay_ms: [
            percentile(&class_delays, 0.5),
            percentile(&class_delays, 0.99),
            percentile(&class_delays, 1.0),
        ],
        min_margin_n: [
            margins.iter().copied().reduce(f64::min),
            percentile(&margins, 0.5),
        ],
        time_to_rest_s: [percentile(&rest, 0.5), percentile(&rest, 1.0)],
    }
}

/// Runs the campaign.
///
/// # Errors
/// Bad arguments, a robot that does not load, a run that cannot be built, or the output
/// folder cannot be written.
pub fn run_campaign(args: &RandCampaignArgs) -> Result<Report, GuardError> {
    let robot = cdpr_model::Robot::from_toml_path(&args.robot)
        .map_err(|e| err("campaign", format!("{}: {e}", args.robot.display())))?;
    let robot_toml = std::fs::read_to_string(&args.robot).map_err(|source| GuardError::Io {
        action: "read",
        path: args.robot.display().to_string(),
        source,
    })?;
    if args.faults.is_empty() || args.runs == 0 {
        return Err(err(
            "campaign",
            "needs at least one run and one fault class",
        ));
    }
    if !(args.duration_s.is_finite() && args.duration_s >= 6.0) {
        return Err(err(
            "campaign",
            "--duration-s must be >= 6 s (4 s at rest at the end)",
        ));
    }
    let ranges = match (&args.mismatch, args.no_mismatch) {
        (_, true) => MismatchRanges::zero(),
        (Some(p), false) => {
            let text = std::fs::read_to_string(p).map_err(|source| GuardError::Io {
                action: "read",
                path: p.display().to_string(),
                source,
            })?;
            serde_json::from_str(&text)
                .map_err(|e| err("campaign", format!("{}: {e}", p.display())))?
        }
        (None, false) => MismatchRanges::default(),
    };
    ranges
        .validate()
        .map_err(|e| err("campaign", e.to_string()))?;
    let (mut encoder, drive, period_s) = base_settings(args)?;
    encoder.measure_tension |= args.measure_tension;
    let v_max = args.v_max_m_s.unwrap_or_else(|| default_v_max_m_s(&robot));
    let (_, safe_points) =
        supervisor::model::params_from_robot(&robot).map_err(|e| err("campaign", e.to_string()))?;
    let set = RunSettings {
        planners: supervisor::RecoveryPlanners::from_robot(&robot),
        safe_points,
        robot,
        robot_toml,
        duration_s: args.duration_s,
        period_s,
        v_max_m_s: v_max,
        encoder,
        drive,
        ranges,
        rest_speed_m_s: (0.02 * v_max).max(0.005),
        flight_check: !args.no_flight_check,
    };
    std::fs::create_dir_all(&args.out).map_err(|source| GuardError::Io {
        action: "create",
        path: args.out.display().to_string(),
        source,
    })?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.max(1))
        // a supervisor core (fixed-capacity planner and kernel workspaces) and a drive
        // simulator on the stack of each flight: more than the default 2 MiB
        .stack_size(RUN_STACK_BYTES)
        .build()
        .map_err(|e| err("campaign", e.to_string()))?;
    let bar = if args.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(u64::from(args.runs));
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} [{elapsed_precise}] {bar:40} {pos}/{len} runs ({eta} left)",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_prefix(format!("campaign {}", set.robot.name()));
        b
    };
    let t0 = Instant::now();
    let results: Vec<Result<RunResult, String>> = pool.install(|| {
        (0..args.runs)
            .into_par_iter()
            .map(|i| {
                let class = args.faults[i as usize % args.faults.len()];
                let r = run::run_one(&set, args.seed, i, class);
                bar.inc(1);
                r
            })
            .collect()
    });
    bar.finish_and_clear();
    let wall_s = t0.elapsed().as_secs_f64();
    let mut per_run = Vec::with_capacity(results.len());
    for r in results {
        per_run.push(r.map_err(|e| err("campaign", e))?);
    }
    let mut classes: Vec<FaultClass> = args.faults.clone();
    classes.sort();
    classes.dedup();
    let mut summary = Vec::new();
    for &c in &classes {
        for m in [Method::Guard, Method::Oracle, Method::NoGuard] {
            summary.push(summarize(&per_run, c, m));
        }
    }
    let fa_count = per_run.iter().filter(|r| r.guard.false_alarm).count() as u64;
    let armed_h = per_run.iter().map(|r| r.guard.armed_s).sum::<f64>() / 3600.0;
    let (lo, hi) = poisson_exact_95(fa_count);
    let ff: Vec<_> = per_run
        .iter()
        .filter(|r| r.draw.class == FaultClass::None)
        .collect();
    let false_alarms = FalseAlarms {
        count: fa_count,
        armed_h,
        per_h: if armed_h > 0.0 {
            fa_count as f64 / armed_h
        } else {
            f64::NAN
        },
        per_h_lo: if armed_h > 0.0 {
            lo / armed_h
        } else {
            f64::NAN
        },
        per_h_hi: if armed_h > 0.0 {
            hi / armed_h
        } else {
            f64::NAN
        },
        // `+ 0.0`: an empty f64 sum is -0.0
        fault_free_h: ff.iter().map(|r| r.guard.armed_s).sum::<f64>() / 3600.0 + 0.0,
        fault_free_count: ff.iter().filter(|r| r.guard.false_alarm).count() as u64,
    };
    let failing_runs: Vec<u32> = per_run
        .iter()
        .filter(|r| {
            let g = &r.guard;
            g.lost
                || g.false_alarm
                || g.wrong_cable
                || (r.draw.class != FaultClass::None && !g.right_cable)
        })
        .map(|r| r.draw.index)
        .collect();
    let fault_runs = per_run.iter().filter(|r| r.draw.cable.is_some()).count();
    let flights = 2 * per_run.len() + fault_runs;
    let simulated_s = flights as f64 * args.duration_s;
    // the logs worth replaying first: lost platforms, false alarms and wrong or missed cuts,
    // then the rest of the failing runs (effectiveness / bias runs the guard does not name)
    let mut to_record: Vec<(u8, u32)> = per_run
        .iter()
        .filter(|r| args.mcap_all || failing_runs.contains(&r.draw.index))
        .map(|r| {
            let g = &r.guard;
            let severe = g.lost
                || g.false_alarm
                || g.wrong_cable
                || (r.draw.class == FaultClass::Cut && !g.right_cable);
            (u8::from(!severe), r.draw.index)
        })
        .collect();
    to_record.sort_unstable();
    let mut mcap_files = Vec::new();
    for &(_, i) in to_record.iter().take(args.max_mcap) {
        let class = args.faults[i as usize % args.faults.len()];
        let name = format!("run-{i:04}-{}.mcap", class.name());
        pool.install(|| write_mcap(&set, args, i, class, &args.out.join(&name)))?;
        mcap_files.push(name);
    }
    Ok(Report {
        robot: set.robot.name().to_owned(),
        config_hash: set.robot.config_hash(),
        seed: args.seed,
        runs: args.runs,
        duration_s: args.duration_s,
        v_max_m_s: v_max,
        jobs: args.jobs.max(1),
        mismatch: set.ranges,
        measure_tension: set.encoder.measure_tension,
        wall_s,
        simulated_s,
        realtime_ratio: simulated_s / wall_s.max(1e-9),
        summary,
        false_alarms,
        flight_rejections: per_run
            .iter()
            .map(|r| u64::from(r.draw.flight_rejections))
            .sum(),
        flights_passing_check: per_run
            .iter()
            .filter(|r| r.draw.flight_check.passes)
            .count() as u64,
        oracle: "the guard core told the fault at onset (Supervisor::declare_external_fault on the fault's first sample, every class declared a broken cable; fault-free runs: the guard)",
        failing_runs,
        mcap_files,
        per_run,
    })
}

/// Re-flies run `index` with the guard (the draws are a function of the seed) and records
/// every core cycle into an MCAP flight log at `path`, with the daemon's run metadata (robot,
/// config hash, the core's tuning) plus the run's draws.
fn write_mcap(
    set: &RunSettings,
    args: &RandCampaignArgs,
    index: u32,
    class: FaultClass,
    path: &std::path::Path,
) -> Result<(), GuardError> {
    let s = run::run_seed(args.seed, index);
    let (d, pr, sc) = run::draw(set, index, s, class).map_err(|e| err("campaign", e))?;
    let mut meta = cdpr_guard::setup::meta_for(&set.robot, &args.robot);
    meta.entries.insert(
        cdpr_guard::log::META_SUPERVISOR_CONFIG.into(),
        cdpr_guard::log::config_json(&supervisor::SupervisorConfig::default()),
    );
    meta.entries.insert(
        "campaign_run".into(),
        serde_json::to_string(&d).map_err(|source| GuardError::Json {
            context: "campaign run",
            source,
        })?,
    );
    let cycles = (set.duration_s / set.period_s).ceil() as usize + 16;
    let mut rec = cdpr_guard::recorder::RecorderHandle::start(path, cycles, &meta)?;
    let mut sink =
        |now_ns: u64, input: &supervisor::CycleInput, output: &supervisor::CycleOutput| {
            rec.push(&cdpr_guard::record::CycleRecord {
                now_ns,
                input: *input,
                output: *output,
            });
        };
    run::fly(set, &d, &pr, &sc, Method::Guard, Some(&mut sink)).map_err(|e| err("campaign", e))?;
    let dropped = rec.drops();
    rec.finish()?;
    if dropped > 0 {
        return Err(err(
            "campaign",
            format!(
                "{}: {dropped} cycles dropped by the recorder",
                path.display()
            ),
        ));
    }
    Ok(())
}

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.digits$}"))
}

/// The report as a markdown table (one row per class and method) plus the false-alarm and
/// speed lines.
pub fn table(rep: &Report) -> String {
    let mut s = String::new();
    s.push_str(
        "| fault | method | runs | platform lost (95 % CI) | lost: box / slack / over / moving | < 1 mN > 20 ms | right cable named (95 % CI) | wrong cable | delay p50 / p99 / max, ms | right cable and class (95 % CI) | class delay p50 / p99 / max, ms | min margin (all / p50), N | time to rest p50 / max, s |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for c in &rep.summary {
        let lc = c.lost_causes;
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} / {} / {} / {} | {} | {} | {} | {} / {} / {} | {} | {} / {} / {} | {} / {} | {} / {} |\n",
            c.class.name(),
            c.method,
            c.runs,
            c.lost.cell(),
            lc[0],
            lc[1],
            lc[2],
            lc[3],
            c.slack_1mn,
            c.right_cable.cell(),
            if c.wrong_cable.n > 0 { c.wrong_cable.k.to_string() } else { "-".into() },
            opt(c.delay_ms[0], 0),
            opt(c.delay_ms[1], 0),
            opt(c.delay_ms[2], 0),
            c.right_class.cell(),
            opt(c.class_delay_ms[0], 0),
            opt(c.class_delay_ms[1], 0),
            opt(c.class_delay_ms[2], 0),
            opt(c.min_margin_n[0], 2),
            opt(c.min_margin_n[1], 2),
            opt(c.time_to_rest_s[0], 2),
            opt(c.time_to_rest_s[1], 2),
        ));
    }
    let f = &rep.false_alarms;
    s.push_str(&format!(
        "\nGuard false alarms: {} in {:.3} armed h ({:.2} /h, exact Poisson 95 % CI {:.2}-{:.2} /h); fault-free runs alone: {} in {:.3} h. Oracle: {}.\n",
        f.count, f.armed_h, f.per_h, f.per_h_lo, f.per_h_hi, f.fault_free_count, f.fault_free_h, rep.oracle
    ));
    s.push_str(&format!(
        "Flights: {} segments redrawn by the inverse-dynamics check; {} of {} drawn flights keep its margins.\n",
        rep.flight_rejections, rep.flights_passing_check, rep.runs
    ));
    s.push_str(&format!(
        "Speed: {} runs x {} s (guard and no guard, the oracle on fault runs) = {:.0} s simulated in {:.1} s wall on {} threads ({:.1} x real time).\n",
        rep.runs, rep.duration_s, rep.simulated_s, rep.wall_s, rep.jobs, rep.realtime_ratio
    ));
    s
}

/// Per-class count of runs (for the CLI's summary line).
pub fn class_counts(rep: &Report) -> BTreeMap<&'static str, u64> {
    let mut m = BTreeMap::new();
    for r in &rep.per_run {
        *m.entry(r.draw.class.name()).or_insert(0) += 1;
    }
    m
}

/// `(false alarms, cut runs whose cut the guard did not name with the right cable)`.
pub fn strict_failures(rep: &Report) -> (u64, u64) {
    let missed = rep
        .per_run
        .iter()
        .filter(|r| r.draw.class == FaultClass::Cut && !r.guard.right_cable)
        .count() as u64;
    (rep.false_alarms.count, missed)
}
