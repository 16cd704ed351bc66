//! Ground truth the simulator knows and the guard must infer (for tests and the exit JSON).

use cdpr_model::{MAX_CABLES, Robot};
use serde::Serialize;

use crate::plant::PlantState;
use crate::scenario::Scenario;

/// One injected cable cut.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CutEvent {
    /// 0-based cable index (config order).
    pub cable: usize,
    /// Simulated time of the cut, s.
    pub at_s: f64,
    /// Sequence number of the first sample measured after the cut.
    pub first_seq_after: u64,
}

/// Counters and summary statistics of a run; updated every step without allocation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroundTruth {
    /// Scenario name.
    pub scenario: String,
    /// Robot name.
    pub robot: String,
    /// Robot config hash stamped on every sample.
    pub config_hash: u64,
    /// RNG seed.
    pub seed: u64,
    /// Current session id.
    pub session_id: u64,
    /// Steps simulated.
    pub cycles: u64,
    /// Simulated time, s.
    pub t_s: f64,
    /// Cuts injected so far (capacity reserved up front).
    pub cuts: Vec<CutEvent>,
    /// True platform position, m.
    pub position_in_world_m: [f64; 3],
    /// True platform velocity, m/s.
    pub velocity_in_world_m_s: [f64; 3],
    /// True platform orientation, rotation vector platform -> world, rad (planar rigid
    /// bodies: `[0, 0, phi]`; point masses: 0).
    pub orientation_rad: [f64; 3],
    /// True platform angular velocity in world, rad/s (planar: `[0, 0, phi_dot]`; point
    /// masses: 0).
    pub angular_rate_rad_s: [f64; 3],
    /// True tensions now, N.
    pub tension_n: [f64; MAX_CABLES],
    /// Per cable: min tension since the first cut, N (NaN before any cut).
    pub tension_min_after_cut_n: [f64; MAX_CABLES],
    /// Per cable: max tension since the first cut, N (NaN before any cut).
    pub tension_max_after_cut_n: [f64; MAX_CABLES],
    /// Drive state now (`nominal`, `following_guard`, `local_stop`).
    pub drive_state: &'static str,
    /// Time the drive first followed a guard command, s.
    pub following_since_s: Option<f64>,
    /// Time the first valid, fresh command was taken, s.
    pub first_valid_command_at_s: Option<f64>,
    /// Time the last valid, fresh command was taken, s.
    pub last_valid_command_at_s: Option<f64>,
    /// Time the drive-side watchdog tripped, s.
    pub watchdog_tripped_at_s: Option<f64>,
    /// Time the local stop engaged (watchdog or `SafeStop`), s.
    pub local_stop_at_s: Option<f64>,
    /// Samples handed out for publishing (duplicates counted twice).
    pub samples_published: u64,
    /// Samples withheld by drop / stall faults and restart downtime.
    pub samples_withheld: u64,
    /// Samples published out of order (after their successor) by reorder faults.
    pub samples_reordered: u64,
    /// In-place restarts completed (new session each).
    pub restarts: u64,
    /// Valid commands applied or accepted: received (the latest one of a drive cycle), passing
    /// the frame checks (CRC, mode, finite values, config hash, cable count), newer than the
    /// last one taken and answering one of the last `COMMAND_MAX_AGE_SAMPLES` samples. At most
    /// one per drive cycle.
    pub commands_valid: u64,
    /// Commands rejected by validation (CRC, mode, non-finite, hash, cable count).
    pub commands_invalid: u64,
    /// Command frames received that pass their own frame checks (`Frame::validate`: CRC,
    /// kind, version, codes, finite values), every one of them, also those a later frame of the same cycle replaced before the drive took the
    /// latest (counted by the process that receives them: [`crate::DriveSim::count_received`]).
    pub commands_received: u64,
    /// Valid commands answering a sample older than the freshness window.
    pub commands_stale: u64,
    /// Commands not newer than the last accepted one of the same session (ignored: they do
    /// not feed the watchdog).
    pub commands_repeated: u64,
}

impl GroundTruth {
    pub(crate) fn new(
        scenario: &Scenario,
        robot: &Robot,
        seed: u64,
        session_id: u64,
        st: &PlantState,
    ) -> Self {
        Self {
            scenario: scenario.name.clone(),
            robot: robot.name().to_owned(),
            config_hash: robot.config_hash(),
            seed,
            session_id,
            cycles: 0,
            t_s: 0.0,
            cuts: Vec::with_capacity(MAX_CABLES),
            position_in_world_m: st.position_in_world_m,
            velocity_in_world_m_s: st.velocity_in_world_m_s,
            orientation_rad: st.orientation_rad,
            angular_rate_rad_s: st.angular_rate_rad_s,
            tension_n: st.tension_n,
            tension_min_after_cut_n: [f64::NAN; MAX_CABLES],
            tension_max_after_cut_n: [f64::NAN; MAX_CABLES],
            drive_state: "nominal",
            following_since_s: None,
            first_valid_command_at_s: None,
            last_valid_command_at_s: None,
            watchdog_tripped_at_s: None,
            local_stop_at_s: None,
            samples_published: 0,
            samples_withheld: 0,
            samples_reordered: 0,
            restarts: 0,
            commands_valid: 0,
            commands_invalid: 0,
            commands_received: 0,
            commands_stale: 0,
            commands_repeated: 0,
        }
    }
}
