//! What the `cdpr-guard` commands and the `cdpr-guard-tools` campaigns share: the daemon's
//! tuning ([`daemon_config`]), loading a robot into a [`Supervisor`] built with it ([`load`]),
//! the run metadata written into every flight log ([`meta_for`]), and the runtime error of a
//! command ([`err`]). Start-up only (allocates).

use std::path::Path;

use supervisor::{RecoveryPlanners, Supervisor, SupervisorConfig};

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
    let model = cdpr_model::Robot::from_toml_path(robot).map_err(|e| GuardError::Config {
        path: robot.display().to_string(),
        message: e.to_string(),
    })?;
    let (_, safe) = supervisor::model::params_from_robot(&model)?;
    let sup = Supervisor::new(
        &model,
        daemon_config(),
        &safe,
        RecoveryPlanners::from_robot(&model),
    )?;
    Ok((model, sup))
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
