//! Typed decode / validation errors of wire frames.

use crate::header::FrameKind;

/// An array field of a frame (names the field a [`WireError::NonFinite`] refers to): per
/// cable, or a 3-vector of the status frame's pose and twist (the index is then the axis).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Field {
    /// `EncoderSample::angle_rad` or no other.
    AngleRad,
    /// `EncoderSample::rate_rad_s`.
    RateRadS,
    /// `tension_n` of a sample (when measured) or a command.
    TensionN,
    /// `torque_nm` of a sample or a command.
    TorqueNm,
    /// `SupervisorStatus::margin`.
    Margin,
    /// `SupervisorStatus::position_m` (index = axis x, y, z).
    PositionM,
    /// `SupervisorStatus::velocity_m_s` (index = axis).
    VelocityMS,
    /// `SupervisorStatus::orientation_rad` (index = rotation-vector component).
    OrientationRad,
    /// `SupervisorStatus::angular_rate_rad_s` (index = axis).
    AngularRateRadS,
}

/// Why a frame was rejected. Every variant is `Copy` and allocation free, so the real-time
/// cycle can return and count it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum WireError {
    /// The byte buffer handed to a `from_bytes` decoder has the wrong length.
    #[error("{frame:?} frame has {got} bytes, expected {expected}")]
    Length {
        /// Frame type being decoded.
        frame: FrameKind,
        /// Required length in bytes.
        expected: usize,
        /// Length of the buffer given.
        got: usize,
    },
    /// The header's `version` is not [`crate::WIRE_VERSION`].
    #[error("wire version {got}, this build speaks {expected}")]
    Version {
        /// Version this build understands.
        expected: u16,
        /// Version found in the frame.
        got: u16,
    },
    /// The header's `kind` tag does not match the frame type (e.g. a command in a sample slot).
    #[error("frame kind tag {got}, expected {expected:?}")]
    Kind {
        /// Kind expected for this frame type.
        expected: FrameKind,
        /// Raw tag found in the frame.
        got: u16,
    },
    /// CRC32 mismatch: the frame was corrupted (or never sealed).
    #[error("crc mismatch: frame says {stored:#010x}, computed {computed:#010x}")]
    Crc {
        /// CRC stored in the header.
        stored: u32,
        /// CRC computed over the frame.
        computed: u32,
    },
    /// `n_cables` is 0 or above [`crate::MAX_CABLES`].
    #[error("n_cables = {got}, allowed 1..={max}")]
    CableCount {
        /// Value found.
        got: u32,
        /// Maximum capacity.
        max: usize,
    },
    /// `n_cables` differs from the robot's cable count (checked by [`crate::check_robot`]).
    #[error("frame has {got} cables, robot has {expected}")]
    CableMismatch {
        /// Robot cable count.
        expected: u32,
        /// Value found.
        got: u32,
    },
    /// Unknown `TensionCommand::mode` code.
    #[error("unknown command mode code {code}")]
    BadMode {
        /// Raw code.
        code: u32,
    },
    /// Unknown `SupervisorStatus::mode` code.
    #[error("unknown supervisor mode code {code}")]
    BadSupervisorMode {
        /// Raw code.
        code: u32,
    },
    /// Unknown `EncoderSample::drive_state` code.
    #[error("unknown drive state code {code}")]
    BadDriveState {
        /// Raw code.
        code: u32,
    },
    /// Unknown plan-kind code (status `plan_kind` or a per-cable readiness entry).
    #[error("unknown plan kind code {code}")]
    BadPlanKind {
        /// Raw code.
        code: u32,
    },
    /// `detected_cable` is neither -1 nor a valid cable index.
    #[error("detected cable {got} with {n_cables} cables")]
    DetectedCable {
        /// Value found.
        got: i32,
        /// Cable count of the frame.
        n_cables: u32,
    },
    /// A value that must be finite is NaN or infinite.
    #[error("non-finite {field:?} at index {cable} (the cable, or the axis of a pose field)")]
    NonFinite {
        /// Which array.
        field: Field,
        /// Cable index (0-based, config order), or the axis (0..3) of a pose / twist field.
        cable: usize,
    },
    /// The frame's robot config hash differs from ours.
    #[error("config hash {got:#018x}, expected {expected:#018x}")]
    ConfigHash {
        /// Hash of our robot description.
        expected: u64,
        /// Hash found in the frame.
        got: u64,
    },
    /// Unknown `RecordFrame::content` code.
    #[error("unknown record content code {code}")]
    BadRecordContent {
        /// Raw code.
        code: u32,
    },
    /// `RecordFrame::len` exceeds the payload capacity.
    #[error("record payload length {len}, capacity {max}")]
    RecordPayload {
        /// Length found.
        len: u32,
        /// Capacity, bytes.
        max: usize,
    },
    /// `RecordFrame` part numbering is inconsistent with its content.
    #[error("record part {part} of {parts}")]
    RecordPart {
        /// Part found.
        part: u32,
        /// Part count found.
        parts: u32,
    },
}
