//! Ground truth the simulator knows and the guard must infer (for tests and the exit JSON).

use cdpr_model::MAX_CABLES;
use serde::Serialize;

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
    /// Time the drive-side watchdog tripped, s.
    pub watchdog_tripped_at_s: Option<f64>,
    /// Time the local stop engaged (watchdog or `SafeStop`), s.
    pub local_stop_at_s: Option<f64>,
    /// Samples handed out for publishing (duplicates counted twice).
    pub samples_published: u64,
    /// Samples withheld by drop / stall faults.
    pub samples_withheld: u64,
    /// Valid commands applied or accepted.
    pub commands_valid: u64,
    /// Commands rejected by validation (CRC, mode, non-finite, hash, cable count).
    pub commands_invalid: u64,
    /// Valid commands answering a sample older than the freshness window.
    pub commands_stale: u64,
}
