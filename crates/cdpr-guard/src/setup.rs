//! What the `cdpr-guard` commands and the `cdpr-guard-tools` campaigns share: the daemon's
//! tuning ([`daemon_config`]), loading a robot into a [`Supervisor`] built with it ([`load`]),
//! the run metadata written into every flight log ([`meta_for`]), the offline hold-pose tables
//! of rigid-body robots ([`load_with_hold_tables`], [`load_hold_tables`]), and the runtime error
//! of a command ([`err`]). Start-up only (allocates).

use std::path::{Path, PathBuf};

use recovery_linear::SectorTable;
use supervisor::linear::TableSource;
use supervisor::{RecoveryPlanners, Supervisor, SupervisorConfig};
use wec_zonotope::residual_table::{ResidualTable, residual_table_file_name};

use crate::error::GuardError;
use crate::recorder::RunMeta;

/// A [`GuardError::Runtime`] from any displayable cause.
pub fn err(context: &'static str, e: impl std::fmt::Display) -> GuardError {
    GuardError::Runtime {
        context,
        message: e.to_string(),
    }
}

/// Tuning of the real daemon: the stale watchdog allows 100 ms (a shared 2-core host can stall
/// a process for tens of ms); the lockstep tests use the 20-cycle default.
pub fn daemon_config() -> SupervisorConfig {
    SupervisorConfig {
        stale_cycles: 100,
        max_sample_age_ns: 200_000_000,
        ..SupervisorConfig::default()
    }
}

/// Loads the robot description at `robot` and builds the core with [`daemon_config`], its safe
/// points and `RecoveryPlanners::from_robot`.
///
/// # Errors
/// [`GuardError::Config`] for an unreadable or invalid robot file; the core's construction
/// errors as [`GuardError::Supervisor`].
pub fn load(robot: &Path) -> Result<(cdpr_model::Robot, Supervisor), GuardError> {
    load_with_hold_tables(robot, None).map(|(model, sup, _)| (model, sup))
}

/// What [`load_hold_tables`] found in a table folder.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HoldTablesReport {
    /// The folder (`None`: no folder given).
    pub dir: Option<PathBuf>,
    /// Per loaded table: failed cable, number of hold poses, best capacity margin (N).
    pub loaded: Vec<(usize, usize, Option<f64>)>,
    /// Cables without a table file (the core searches a hold pose on-line for them).
    pub missing: Vec<usize>,
    /// Per cable with a linear landing branch (suspended point mass left with n = dof
    /// cables): where its sector table comes from.
    pub sector: Vec<(usize, SectorSource)>,
}

/// Where the sector table of a linear landing branch comes from ([`load_hold_tables`]).
#[derive(Debug, Clone, PartialEq)]
pub enum SectorSource {
    /// Loaded from this file and attached (hash, scenario, safe point and cap checked).
    Loaded(PathBuf),
    /// No file: computed at start-up by the core (the same construction as
    /// `cdpr-guard sector-tables` writes).
    StartUp,
    /// No file and none could be computed: after braking the recovery holds where braking
    /// ends (landing status `NoTable`).
    None,
}

/// File name of the offline sector table of the linear landing after a break of `cable`.
pub fn sector_table_file_name(cable: usize) -> String {
    format!("sector-table-cable{cable}.json")
}

/// The start-up report of the linear landing branches' sector tables without a table folder.
fn sector_sources(planners: &RecoveryPlanners, n_cables: usize) -> Vec<(usize, SectorSource)> {
    (0..n_cables)
        .filter_map(|c| {
            let b = planners.linear(c)?;
            let src = match b.table_source {
                TableSource::None => SectorSource::None,
                _ => SectorSource::StartUp,
            };
            b.is_landing_branch().then_some((c, src))
        })
        .collect()
}

/// Writes the sector tables of every linear landing branch of `model` (as the core builds
/// them at start-up) into `dir` as `sector-table-cable<i>.json` (JSON stamped with the
/// robot's config hash, `recovery_linear::SectorTable`); returns the files written. Offline.
///
/// # Errors
/// [`GuardError::Runtime`] when the folder cannot be created, [`GuardError::SectorTable`]
/// when a file cannot be written.
pub fn write_sector_tables(
    model: &cdpr_model::Robot,
    dir: &Path,
) -> Result<Vec<PathBuf>, GuardError> {
    std::fs::create_dir_all(dir).map_err(|e| err("sector tables folder", e))?;
    let planners = RecoveryPlanners::from_robot(model);
    let mut out = Vec::new();
    for cable in 0..model.n_cables() {
        if let Some(t) = planners.linear(cable).and_then(|b| b.sector_table()) {
            let path = dir.join(sector_table_file_name(cable));
            t.save(&path).map_err(|e| GuardError::SectorTable {
                path: path.display().to_string(),
                source: e,
            })?;
            out.push(path);
        }
    }
    Ok(out)
}

impl HoldTablesReport {
    /// The start-up lines: one per loaded table and a warning for a rigid-body robot with
    /// missing tables (the documented fallback: the core's on-line hold search). Empty for a
    /// point mass without tables.
    pub fn lines(&self, model: &cdpr_model::Robot) -> Vec<String> {
        let mut out = Vec::new();
        let source = self.dir.as_ref().map_or_else(
            || "no --hold-tables folder given".to_string(),
            |d| format!("none in --hold-tables {}", d.display()),
        );
        for (cable, n, best) in &self.loaded {
            out.push(format!(
                "hold table of cable {cable}: {n} poses, best margin {}",
                best.map_or_else(|| "none".to_string(), |m| format!("{m:.2} N"))
            ));
        }
        for (cable, src) in &self.sector {
            out.push(match src {
                SectorSource::Loaded(p) => format!(
                    "linear landing of cable {cable}: sector table {} loaded",
                    p.display()
                ),
                SectorSource::StartUp => format!(
                    "linear landing of cable {cable}: no sector table file ({source}): computed at start-up; write them offline with `cdpr-guard sector-tables`"
                ),
                SectorSource::None => format!(
                    "warning: linear landing of cable {cable}: no sector table ({source}) and none could be computed: after braking the recovery holds where braking ends (landing status no_table)"
                ),
            });
        }
        if model.motion().is_rigid() && !self.missing.is_empty() {
            let names: Vec<String> = self.missing.iter().map(|c| c.to_string()).collect();
            out.push(format!(
                "warning: no hold table for cable(s) {} of rigid-body robot {} ({source}): after a cut of those the core searches a hold pose on-line; build the \
                 tables with `cdpr-guard-tools residual-table`",
                names.join(", "),
                model.name()
            ));
        }
        out
    }
}

/// Loads and verifies the hold-pose tables in `dir` (`residual-table-cable<i>.json`, written
/// by `cdpr-guard-tools residual-table`) for every cable of `model` and hands each to
/// `planners` (`RecoveryPlanners::set_hold_candidates`). A missing file is reported (see
/// [`HoldTablesReport::lines`]); a file that is present but stale or foreign is an error.
///
/// # Errors
/// [`GuardError::HoldTable`] naming the file and why (unreadable, not a table, another format,
/// another cable count, another robot configuration hash, another cable).
pub fn load_hold_tables(
    model: &cdpr_model::Robot,
    dir: &Path,
    planners: &mut RecoveryPlanners,
) -> Result<HoldTablesReport, GuardError> {
    let mut rep = HoldTablesReport {
        dir: Some(dir.to_path_buf()),
        ..HoldTablesReport::default()
    };
    for cable in 0..model.n_cables() {
        let path = dir.join(residual_table_file_name(cable));
        if !path.exists() {
            rep.missing.push(cable);
            continue;
        }
        let table = ResidualTable::load(&path, model, cable)?;
        rep.loaded
            .push((cable, table.entries.len(), table.best().map(|e| e.margin_n)));
        planners.set_hold_candidates(cable, table.hold_candidates());
    }
    // the linear landing's sector tables (suspended point masses left with n = dof cables):
    // a file present is loaded and checked (a stale or foreign one is an error), a missing
    // one leaves the table the core computed at start-up
    rep.sector = sector_sources(planners, model.n_cables());
    for (cable, src) in &mut rep.sector {
        let path = dir.join(sector_table_file_name(*cable));
        if !path.exists() {
            continue;
        }
        let refused = |e| GuardError::SectorTable {
            path: path.display().to_string(),
            source: e,
        };
        let table = SectorTable::load(&path, model, &[*cable]).map_err(refused)?;
        if let Some(b) = planners.linear_mut(*cable) {
            b.attach_table(table).map_err(refused)?;
            *src = SectorSource::Loaded(path);
        }
    }
    Ok(rep)
}

/// [`load`] with the hold-pose tables of `hold_tables` (see [`load_hold_tables`]); without a
/// folder every cable is reported missing. The caller prints [`HoldTablesReport::lines`].
///
/// # Errors
/// Those of [`load`] and [`load_hold_tables`].
pub fn load_with_hold_tables(
    robot: &Path,
    hold_tables: Option<&Path>,
) -> Result<(cdpr_model::Robot, Supervisor, HoldTablesReport), GuardError> {
    let model = cdpr_model::Robot::from_toml_path(robot).map_err(|e| GuardError::Config {
        path: robot.display().to_string(),
        message: e.to_string(),
    })?;
    let mut planners = RecoveryPlanners::from_robot(&model);
    // the tables first: a stale one is named before anything else can fail
    let rep = match hold_tables {
        Some(dir) => load_hold_tables(&model, dir, &mut planners)?,
        None => HoldTablesReport {
            missing: (0..model.n_cables()).collect(),
            sector: sector_sources(&planners, model.n_cables()),
            ..HoldTablesReport::default()
        },
    };
    let (_, safe) = supervisor::model::params_from_robot(&model)?;
    let sup = Supervisor::new(&model, daemon_config(), &safe, planners)?;
    Ok((model, sup, rep))
}

/// Records the hold tables a daemon was built with in its run metadata: `hold_tables` (the
/// folder and, per loaded cable, the number of poses; `none` without a folder) and the folder
/// alone (`hold_tables_dir`). A replay of a
/// rigid-body run must rebuild its core with the same tables (`load_hold_tables`) to repeat
/// the hold-pose choice.
pub fn note_hold_tables(meta: &mut RunMeta, rep: &HoldTablesReport) {
    let text = match &rep.dir {
        None => "none".to_string(),
        Some(dir) => {
            let loaded: Vec<String> = rep
                .loaded
                .iter()
                .map(|(c, n, _)| format!("cable {c}: {n} poses"))
                .collect();
            format!(
                "{} ({}; missing: {:?})",
                dir.display(),
                loaded.join(", "),
                rep.missing
            )
        }
    };
    meta.entries.insert("hold_tables".into(), text);
    if let Some(dir) = &rep.dir {
        // machine-readable, for a replay that rebuilds the core with the same tables
        meta.entries
            .insert("hold_tables_dir".into(), dir.display().to_string());
    }
}

/// The run metadata of a daemon flying `model` (loaded from `robot_path`): robot, config hash,
/// dimensions, collision box, the core's tuning and how to replay the log.
pub fn meta_for(model: &cdpr_model::Robot, robot_path: &Path) -> RunMeta {
    let mut m = RunMeta::default();
    let b = model.collision_box();
    let e = &mut m.entries;
    e.insert("robot".into(), model.name().to_string());
    e.insert("robot_path".into(), robot_path.display().to_string());
    e.insert(
        "config_hash".into(),
        format!("{:016x}", model.config_hash()),
    );
    e.insert("dims".into(), model.motion().point_dim().to_string());
    e.insert(
        "box_min_m".into(),
        format!(
            "[{},{},{}]",
            b.min_in_world.x, b.min_in_world.y, b.min_in_world.z
        ),
    );
    e.insert(
        "box_max_m".into(),
        format!(
            "[{},{},{}]",
            b.max_in_world.x, b.max_in_world.y, b.max_in_world.z
        ),
    );
    e.insert(
        crate::log::META_SUPERVISOR_CONFIG.into(),
        // the tuning this daemon builds its core with, as JSON (replay rebuilds the core from
        // it: `replay::recorded_config`)
        crate::log::config_json(&daemon_config()),
    );
    e.insert(
        "replay".into(),
        "feed /input through Supervisor::new(robot, supervisor_config, safe points, \
         RecoveryPlanners::from_robot) with now_ns (cdpr_guard::replay::replay_log)"
            .into(),
    );
    m
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::*;
    use wec_zonotope::residual_table::{ResidualTableError, ResidualTableSettings};

    fn robot_path(name: &str) -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../configs/robots")
            .join(name)
    }

    fn table_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("cdpr-guard-hold-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn build(robot: &cdpr_model::Robot, cable: usize, dir: &Path) -> ResidualTable {
        let s = ResidualTableSettings {
            step_m: 0.6,
            tilts_rad: vec![],
            tension_margin_n: 20.0,
        };
        let t = ResidualTable::build(robot, cable, &s, &|_, _| {}).unwrap();
        t.save(dir.join(residual_table_file_name(cable))).unwrap();
        t
    }

    /// The core and its planners are large values: a test thread's default 2 MiB stack is
    /// too small for them (the daemon builds them on the main thread).
    fn on_big_stack(f: impl FnOnce() + Send + 'static) {
        std::thread::Builder::new()
            .stack_size(64 << 20)
            .spawn(f)
            .unwrap()
            .join()
            .unwrap();
    }

    #[test]
    fn tables_reach_the_planners_and_missing_ones_are_warned() {
        on_big_stack(tables_reach_the_planners);
    }

    fn tables_reach_the_planners() {
        let path = robot_path("ipanema_8.toml");
        let model = cdpr_model::Robot::from_toml_path(&path).unwrap();
        let dir = table_dir("ok");
        let t0 = build(&model, 0, &dir);
        let t5 = build(&model, 5, &dir);
        assert!(!t0.entries.is_empty() && !t5.entries.is_empty());
        let mut planners = RecoveryPlanners::none();
        let rep = load_hold_tables(&model, &dir, &mut planners).unwrap();
        assert_eq!(rep.missing, vec![1, 2, 3, 4, 6, 7]);
        assert_eq!(rep.loaded.len(), 2);
        assert_eq!(planners.hold_candidates(0), t0.hold_candidates().as_slice());
        assert_eq!(planners.hold_candidates(5), t5.hold_candidates().as_slice());
        assert!(planners.hold_candidates(1).is_empty());
        let lines = rep.lines(&model);
        assert!(
            lines
                .iter()
                .any(|l| l.starts_with("warning:") && l.contains("1, 2, 3, 4, 6, 7")),
            "{lines:?}"
        );
        // without a folder: every cable missing, warned for a rigid body
        let (_, _, none) = load_with_hold_tables(&path, None).unwrap();
        assert_eq!(none.missing, (0..8).collect::<Vec<_>>());
        assert!(none.lines(&model).iter().any(|l| l.starts_with("warning:")));
        // the core is built with the tables
        assert!(load_with_hold_tables(&path, Some(&dir)).is_ok());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn sector_tables_written_offline_are_loaded_and_a_stale_one_fails_the_start_up() {
        on_big_stack(sector_tables);
    }

    fn sector_tables() {
        let path = robot_path("prototype_2dof.toml");
        let model = cdpr_model::Robot::from_toml_path(&path).unwrap();
        // without a folder: the start-up tables, one line per landing branch
        let (_, _, none) = load_with_hold_tables(&path, None).unwrap();
        assert_eq!(
            none.sector,
            (0..3)
                .map(|c| (c, SectorSource::StartUp))
                .collect::<Vec<_>>()
        );
        let lines = none.lines(&model);
        assert_eq!(
            lines
                .iter()
                .filter(|l| l.contains("computed at start-up"))
                .count(),
            3,
            "{lines:?}"
        );
        // written offline, two of three loaded back (the third computed at start-up)
        let dir = table_dir("sector");
        let files = write_sector_tables(&model, &dir).unwrap();
        assert_eq!(files.len(), 3);
        std::fs::remove_file(&files[2]).unwrap();
        let mut planners = RecoveryPlanners::from_robot(&model);
        let start_up = planners.linear(0).unwrap().sector_table().unwrap().clone();
        let rep = load_hold_tables(&model, &dir, &mut planners).unwrap();
        assert_eq!(rep.sector[0], (0, SectorSource::Loaded(files[0].clone())));
        assert_eq!(rep.sector[1], (1, SectorSource::Loaded(files[1].clone())));
        assert_eq!(rep.sector[2], (2, SectorSource::StartUp));
        let loaded = planners.linear(0).unwrap();
        assert_eq!(loaded.table_source, TableSource::Loaded);
        let t = loaded.sector_table().unwrap();
        assert_eq!(t.config_hash, model.config_hash());
        assert_eq!(t.broken_cables, vec![0]);
        assert_eq!(t.sectors.len(), start_up.sectors.len());
        // a table stamped for another configuration fails the start-up, naming the file
        let mut stale = start_up;
        stale.config_hash ^= 1;
        stale.save(&files[0]).unwrap();
        let mut planners = RecoveryPlanners::from_robot(&model);
        match load_hold_tables(&model, &dir, &mut planners) {
            Err(GuardError::SectorTable { path, source }) => {
                assert!(path.ends_with("sector-table-cable0.json"), "{path}");
                assert!(
                    matches!(source, recovery_linear::RecoveryError::StaleTable { .. }),
                    "{source}"
                );
            }
            other => panic!("stale sector table accepted: {other:?}"),
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_stale_table_fails_the_start_up_naming_the_file() {
        on_big_stack(stale_table);
    }

    fn stale_table() {
        let path = robot_path("ipanema_8.toml");
        let model = cdpr_model::Robot::from_toml_path(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let heavier = text.replacen("mass_kg = 8.0", "mass_kg = 9.0", 1);
        assert_ne!(heavier, text);
        let other = cdpr_model::Robot::from_toml_str(&heavier, "heavier").unwrap();
        let dir = table_dir("stale");
        build(&other, 2, &dir);
        let mut planners = RecoveryPlanners::none();
        match load_hold_tables(&model, &dir, &mut planners) {
            Err(GuardError::HoldTable(ResidualTableError::StaleHash { path: p, .. })) => {
                assert_eq!(p, dir.join(residual_table_file_name(2)));
            }
            other => panic!("stale table accepted or wrong error: {other:?}"),
        }
        let msg = load_with_hold_tables(&path, Some(&dir))
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(
            msg.contains("residual-table-cable2.json") && msg.contains("stale"),
            "{msg}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
