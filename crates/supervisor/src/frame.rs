//! The core's view of one cycle's input: a decoded encoder sample (or none), the result of the
//! transport-level frame checks, operator requests and the drive's liveness.
//!
//! Everything here is `Copy` and fixed capacity so a whole [`CycleInput`] can be recorded
//! bit-exactly and replayed through the core (deterministic replay, issue 8).

use crate::params::MAX_CABLES;

/// A decoded encoder sample from the drive (wire `EncoderSample`, see `docs/ipc.md`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Random id of the drive process start.
    pub session_id: u64,
    /// Sequence number, +1 per published sample.
    pub seq: u64,
    /// Drive monotonic timestamp, ns.
    pub t_mono_ns: u64,
    /// Robot config hash the drive runs with.
    pub config_hash: u64,
    /// Number of cables in the frame.
    pub n_cables: usize,
    /// Pulley angles beta_i, rad (thesis 2.10: beta = (L0 - L) / r).
    pub angle_rad: [f64; MAX_CABLES],
    /// Pulley rates beta_dot_i, rad/s.
    pub rate_rad_s: [f64; MAX_CABLES],
    /// Measured cable tensions, N (NaN when not measured).
    pub tension_n: [f64; MAX_CABLES],
    /// Applied motor torques, N m.
    pub torque_nm: [f64; MAX_CABLES],
}

impl Sample {
    /// An all-zero sample (placeholder).
    pub const ZERO: Sample = Sample {
        session_id: 0,
        seq: 0,
        t_mono_ns: 0,
        config_hash: 0,
        n_cables: 0,
        angle_rad: [0.0; MAX_CABLES],
        rate_rad_s: [0.0; MAX_CABLES],
        tension_n: [f64::NAN; MAX_CABLES],
        torque_nm: [0.0; MAX_CABLES],
    };
}

/// Outcome of the transport-level checks done while decoding the frame (CRC, version).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameCheck {
    /// CRC and version are good.
    Ok,
    /// The CRC did not match the payload.
    BadCrc,
    /// Unknown wire version.
    BadVersion,
    /// Cable count outside `1..=MAX_CABLES`.
    BadLayout,
}

/// An operator request delivered with a cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OperatorRequest {
    /// Nothing requested.
    #[default]
    None,
    /// Arm: `Disarmed` -> `Monitor` (never starts motion by itself).
    Arm,
    /// Re-arm after a latched `Hold` / `SafeStop`: goes to `Disarmed` holding position.
    Rearm,
    /// Disarm from `Monitor`.
    Disarm,
}

/// Everything the core reads in one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleInput {
    /// The sample received this cycle, if any, with its transport check.
    pub sample: Option<(Sample, FrameCheck)>,
    /// Operator request.
    pub request: OperatorRequest,
    /// `false` once the drive's node was seen dead (polled by the adapter).
    pub drive_alive: bool,
}

impl CycleInput {
    /// A cycle without a sample and without requests, drive alive.
    pub const EMPTY: CycleInput = CycleInput {
        sample: None,
        request: OperatorRequest::None,
        drive_alive: true,
    };

    /// A cycle carrying a good sample.
    pub fn with_sample(sample: Sample) -> Self {
        Self {
            sample: Some((sample, FrameCheck::Ok)),
            ..Self::EMPTY
        }
    }
}
