//! `residual-table`: per failed cable, the offline table of poses where the remaining cables
//! hold the platform statically (`wec_zonotope::residual_table`), one JSON file per cable,
//! `<out>/residual-table-cable<i>.json` (the names `cdpr-guard run --hold-tables <out>` reads),
//! with a progress bar per cable.
//!
//! Defaults (printed on every run): grid step = the longest collision-box edge / 20
//! ([`DEFAULT_STEPS_PER_BOX`]); tilts 10 deg for rigid bodies (none for point masses); tension
//! margin 2 % of the largest tension range of the robot's cables on both bounds (at least the
//! core's default degraded upper bound on every cable: `SupervisorConfig::degraded_margin =
//! 0.02` of each cable's own range, upper bound only).

use std::path::PathBuf;
use std::time::Instant;

use cdpr_guard::GuardError;
use cdpr_guard::setup::err;
use indicatif::{ProgressBar, ProgressStyle};
use wec_zonotope::residual_table::{
    ResidualTable, ResidualTableSettings, residual_table_file_name,
};

/// Default grid: this many steps along the longest collision-box edge.
pub const DEFAULT_STEPS_PER_BOX: f64 = 20.0;

/// Default tilt of rigid bodies, deg.
pub const DEFAULT_TILT_DEG: f64 = 10.0;

/// Default tension margin, fraction of the largest tension range.
pub const DEFAULT_MARGIN_FRACTION: f64 = 0.02;

/// What `residual-table` was asked for.
#[derive(Debug, Clone)]
pub struct ResidualArgs {
    /// Robot description.
    pub robot: PathBuf,
    /// Output folder.
    pub out: PathBuf,
    /// Grid step, m (None: the default relative to the box).
    pub step_m: Option<f64>,
    /// Tension margin on both bounds, N (None: the default fraction).
    pub margin_n: Option<f64>,
    /// Tilts, deg (None: the default for the motion type).
    pub tilt_deg: Option<Vec<f64>>,
    /// Cables to build (None: all).
    pub cables: Option<Vec<usize>>,
    /// No progress bar.
    pub quiet: bool,
}

/// One built table's line of the report.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CableReport {
    /// Failed cable.
    pub cable: usize,
    /// Grid poses evaluated.
    pub poses_evaluated: usize,
    /// Poses where the remaining cables hold the platform.
    pub feasible_poses: usize,
    /// Best force capacity margin, N (None: no feasible pose).
    pub best_margin_n: Option<f64>,
    /// Pose of the best margin.
    pub best_pose: Option<Vec<f64>>,
    /// Facet walk / margin disagreements (rejected).
    pub disagreements: usize,
    /// Build time, s.
    pub build_s: f64,
    /// The file written.
    pub file: String,
}

/// Builds and writes the tables; returns one report line per cable.
pub fn run(args: &ResidualArgs) -> Result<Vec<CableReport>, GuardError> {
    let robot = cdpr_model::Robot::from_toml_path(&args.robot).map_err(|e| GuardError::Config {
        path: args.robot.display().to_string(),
        message: e.to_string(),
    })?;
    let b = robot.collision_box();
    let dim = robot.motion().point_dim();
    let longest = (0..dim)
        .map(|k| b.max_in_world[k] - b.min_in_world[k])
        .fold(0.0, f64::max);
    let step_m = args.step_m.unwrap_or(longest / DEFAULT_STEPS_PER_BOX);
    let margin_n = args.margin_n.unwrap_or_else(|| {
        DEFAULT_MARGIN_FRACTION
            * robot
                .cables()
                .iter()
                .map(|c| c.tension_max_n - c.tension_min_n)
                .fold(0.0, f64::max)
    });
    let tilt_deg = match &args.tilt_deg {
        Some(t) => t.clone(),
        None if robot.motion().is_rigid() => vec![DEFAULT_TILT_DEG],
        None => Vec::new(),
    };
    let settings = ResidualTableSettings {
        step_m,
        tilts_rad: tilt_deg.iter().map(|d| d.to_radians()).collect(),
        tension_margin_n: margin_n,
    };
    let cables: Vec<usize> = args
        .cables
        .clone()
        .unwrap_or_else(|| (0..robot.n_cables()).collect());
    std::fs::create_dir_all(&args.out).map_err(|source| GuardError::Io {
        action: "create",
        path: args.out.display().to_string(),
        source,
    })?;
    println!(
        "residual-table: robot {} ({}, {} cables, config hash {:016x}); step {step_m:.4} m, \
         tilts {tilt_deg:?} deg, tension margin {margin_n:.3} N; {} worker threads",
        robot.name(),
        robot.motion().as_str(),
        robot.n_cables(),
        robot.config_hash(),
        rayon::current_num_threads()
    );
    let mut out = Vec::new();
    for cable in cables {
        let bar = if args.quiet {
            ProgressBar::hidden()
        } else {
            ProgressBar::new(0)
        };
        if let Ok(style) = ProgressStyle::with_template(&format!(
            "cable {cable}: {{bar:40}} {{pos}}/{{len}} poses ({{eta}})"
        )) {
            bar.set_style(style);
        }
        let t0 = Instant::now();
        let table = ResidualTable::build(&robot, cable, &settings, &|done, total| {
            if done == 1 {
                bar.set_length(total as u64);
            }
            bar.inc(1);
        })
        .map_err(|e| err("residual-table", e))?;
        let build_s = t0.elapsed().as_secs_f64();
        bar.finish_and_clear();
        let file = args.out.join(residual_table_file_name(cable));
        table.save(&file).map_err(|e| err("residual-table", e))?;
        let best = table.best();
        let rep = CableReport {
            cable,
            poses_evaluated: table.poses_evaluated,
            feasible_poses: table.entries.len(),
            best_margin_n: best.map(|e| e.margin_n),
            best_pose: best.map(|e| e.pose.clone()),
            disagreements: table.disagreements,
            build_s,
            file: file.display().to_string(),
        };
        println!(
            "cable {cable}: {} of {} poses hold ({} rejected on a walk/margin disagreement), \
             best margin {} at {:?}; {build_s:.2} s -> {}",
            rep.feasible_poses,
            rep.poses_evaluated,
            rep.disagreements,
            rep.best_margin_n
                .map_or_else(|| "none".to_string(), |m| format!("{m:.2} N")),
            rep.best_pose.as_deref().unwrap_or(&[]),
            rep.file
        );
        out.push(rep);
    }
    Ok(out)
}
