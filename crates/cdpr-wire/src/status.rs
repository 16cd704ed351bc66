//! [`SupervisorStatus`]: guard -> observers (HMI, logger, the drive), one per guard cycle.

use iceoryx2::prelude::ZeroCopySend;

use crate::MAX_CABLES;
use crate::codec::{Frame, Reader, Writer, check_count, check_finite, check_hash_count};
use crate::error::{Field, WireError};
use crate::header::{FrameHeader, FrameKind};

/// Mode of the guard's state machine (richer than [`crate::CommandMode`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
#[non_exhaustive]
pub enum SupervisorMode {
    /// Not armed: watches, never moves the platform.
    Disarmed = 1,
    /// Armed, nominal flight, detector running.
    Monitor = 2,
    /// Executing a recovery after a detected break.
    Recovery = 3,
    /// Recovery done, holding the platform at rest.
    Hold = 4,
    /// Asked the drive for its local stop.
    SafeStop = 5,
    /// An internal invariant broke; needs a restart.
    Fault = 6,
}

impl SupervisorMode {
    /// Checked decode of the raw `u32` code.
    pub const fn from_code(code: u32) -> Result<Self, WireError> {
        match code {
            1 => Ok(Self::Disarmed),
            2 => Ok(Self::Monitor),
            3 => Ok(Self::Recovery),
            4 => Ok(Self::Hold),
            5 => Ok(Self::SafeStop),
            6 => Ok(Self::Fault),
            _ => Err(WireError::BadSupervisorMode { code }),
        }
    }
}

/// Recovery strategy: executing (status `plan_kind`) or predicted per cable (readiness).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
#[non_exhaustive]
pub enum PlanKind {
    /// No plan / no recovery available.
    None = 1,
    /// Elliptic connecting trajectory (recovery-ellipse).
    Ellipse = 2,
    /// Linear strategy to a safe point (recovery-linear).
    Linear = 3,
    /// Precomputed fallback (best braking / hold).
    Fallback = 4,
    /// Rigid-body platform still redundant after the failure: linear and angular velocity
    /// braked with the remaining cables, then held at a statically feasible pose.
    RigidBrake = 5,
}

impl PlanKind {
    /// Checked decode of the raw code.
    pub const fn from_code(code: u32) -> Result<Self, WireError> {
        match code {
            1 => Ok(Self::None),
            2 => Ok(Self::Ellipse),
            3 => Ok(Self::Linear),
            4 => Ok(Self::Fallback),
            5 => Ok(Self::RigidBrake),
            _ => Err(WireError::BadPlanKind { code }),
        }
    }
}

/// Status alarm bit: flying in a state where at least one cable break has no recovery.
pub const ALARM_NO_RECOVERY: u32 = 1 << 0;
/// Status alarm bit: samples stale (watchdog).
pub const ALARM_STALE_SAMPLES: u32 = 1 << 1;
/// Status alarm bit: invalid samples were rejected this cycle.
pub const ALARM_INVALID_INPUT: u32 = 1 << 2;
/// Status alarm bit: a foreign or new drive session was seen.
pub const ALARM_FOREIGN_SESSION: u32 = 1 << 3;
/// Status alarm bit: the drive's node is dead.
pub const ALARM_DRIVE_DEAD: u32 = 1 << 4;
/// Status alarm bit: the fallback branch is engaged.
pub const ALARM_FALLBACK: u32 = 1 << 5;

/// Guard status (320 bytes, `#[repr(C)]`, no padding).
///
/// | offset | size | field |
/// |---|---|---|
/// | 0 | 48 | `header` (kind 3) |
/// | 48 | 4 | `mode` ([`SupervisorMode`] code) |
/// | 52 | 4 | `detected_cable` (i32, -1 none) |
/// | 56 | 4 | `plan_kind` ([`PlanKind`] code) |
/// | 60 | 4 | `n_cables` |
/// | 64 | 4 | `ready_mask` (bit i: a break of cable i now is recoverable) |
/// | 68 | 4 | `alarm_flags` (`ALARM_*` bits) |
/// | 72 | 12 | `readiness_kind[12]` (u8: 0 not evaluated, else a [`PlanKind`] code) |
/// | 84 | 4 | `reserved` |
/// | 88 | 96 | `margin[12]` (f64) |
/// | 184 | 8 | `invalid_samples` |
/// | 192 | 8 | `gaps` |
/// | 200 | 8 | `duplicates` |
/// | 208 | 8 | `deadline_misses` |
/// | 216 | 8 | `commands_sent` |
/// | 224 | 24 | `position_m[3]` (f64, world) |
/// | 248 | 24 | `velocity_m_s[3]` (f64, world) |
/// | 272 | 24 | `orientation_rad[3]` (f64, rotation vector platform -> world) |
/// | 296 | 24 | `angular_rate_rad_s[3]` (f64, world) |
///
/// Layout version 2 (wire version 2): the pose and twist estimate were appended; version 1
/// ended at `commands_sent` (224 bytes).
#[allow(unsafe_code)] // the derive emits `unsafe impl ZeroCopySend`: sound, all fields are plain numbers
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cdpr_wire::SupervisorStatus.v2")]
pub struct SupervisorStatus {
    /// Common header.
    pub header: FrameHeader,
    /// [`SupervisorMode`] code.
    pub mode: u32,
    /// Cable detected as broken (0-based), -1 for none.
    pub detected_cable: i32,
    /// [`PlanKind`] code of the plan being executed ([`PlanKind::None`] in nominal flight).
    pub plan_kind: u32,
    /// Number of cables, 1..=12.
    pub n_cables: u32,
    /// Readiness: bit i set when a break of cable i right now would be recoverable.
    pub ready_mask: u32,
    /// `ALARM_*` bits.
    pub alarm_flags: u32,
    /// Per cable: 0 = not evaluated, else the [`PlanKind`] code a break would use.
    pub readiness_kind: [u8; MAX_CABLES],
    /// Zero on write.
    pub reserved: u32,
    /// Per-cable readiness margin (strategy specific, e.g. v_f,max - v_f in m/s; > 0 is
    /// feasible), finite.
    pub margin: [f64; MAX_CABLES],
    /// Samples rejected so far (CRC, version, non-finite, out of range, foreign session).
    pub invalid_samples: u64,
    /// Sequence gaps counted so far.
    pub gaps: u64,
    /// Duplicate / old samples ignored so far.
    pub duplicates: u64,
    /// Cycles that overran their deadline so far.
    pub deadline_misses: u64,
    /// Commands published so far.
    pub commands_sent: u64,
    /// Estimated platform position in the world frame, m (finite; zero before the first
    /// estimate).
    pub position_m: [f64; 3],
    /// Estimated platform velocity in the world frame, m/s (finite).
    pub velocity_m_s: [f64; 3],
    /// Estimated orientation of the platform frame in the world frame as a rotation vector
    /// (axis x angle), rad: `[0, 0, theta]` for a planar rigid body, zero for a point mass
    /// (finite).
    pub orientation_rad: [f64; 3],
    /// Estimated angular velocity of the platform in the world frame, rad/s (zero for a point
    /// mass; finite).
    pub angular_rate_rad_s: [f64; 3],
}

impl SupervisorStatus {
    /// All-zero status (invalid until filled and sealed).
    pub const ZERO: Self = Self {
        header: FrameHeader::ZERO,
        mode: 0,
        detected_cable: -1,
        plan_kind: 0,
        n_cables: 0,
        ready_mask: 0,
        alarm_flags: 0,
        readiness_kind: [0; MAX_CABLES],
        reserved: 0,
        margin: [0.0; MAX_CABLES],
        invalid_samples: 0,
        gaps: 0,
        duplicates: 0,
        deadline_misses: 0,
        commands_sent: 0,
        position_m: [0.0; 3],
        velocity_m_s: [0.0; 3],
        orientation_rad: [0.0; 3],
        angular_rate_rad_s: [0.0; 3],
    };

    /// Number of meaningful slots, clamped to [`MAX_CABLES`].
    pub fn cables(&self) -> usize {
        (self.n_cables as usize).min(MAX_CABLES)
    }

    /// Detected cable as an index, `None` for -1.
    pub fn detected_cable(&self) -> Option<usize> {
        usize::try_from(self.detected_cable).ok()
    }
}

impl Frame for SupervisorStatus {
    const KIND: FrameKind = FrameKind::SupervisorStatus;
    const WIRE_SIZE: usize = 320;

    fn header(&self) -> &FrameHeader {
        &self.header
    }
    fn header_mut(&mut self) -> &mut FrameHeader {
        &mut self.header
    }
    fn write_fields(&self, out: &mut [u8]) {
        let mut w = Writer::new(out);
        self.header.write(&mut w);
        w.u32(self.mode);
        w.i32(self.detected_cable);
        w.u32(self.plan_kind);
        w.u32(self.n_cables);
        w.u32(self.ready_mask);
        w.u32(self.alarm_flags);
        for k in self.readiness_kind {
            w.u8(k);
        }
        w.u32(self.reserved);
        w.f64s(&self.margin);
        w.u64(self.invalid_samples);
        w.u64(self.gaps);
        w.u64(self.duplicates);
        w.u64(self.deadline_misses);
        w.u64(self.commands_sent);
        w.f64s(&self.position_m);
        w.f64s(&self.velocity_m_s);
        w.f64s(&self.orientation_rad);
        w.f64s(&self.angular_rate_rad_s);
    }
    fn read_fields(bytes: &[u8]) -> Self {
        let mut r = Reader::new(bytes);
        let header = FrameHeader::read(&mut r);
        let mode = r.u32();
        let detected_cable = r.i32();
        let plan_kind = r.u32();
        let n_cables = r.u32();
        let ready_mask = r.u32();
        let alarm_flags = r.u32();
        let mut readiness_kind = [0u8; MAX_CABLES];
        for k in &mut readiness_kind {
            *k = r.u8();
        }
        Self {
            header,
            mode,
            detected_cable,
            plan_kind,
            n_cables,
            ready_mask,
            alarm_flags,
            readiness_kind,
            reserved: r.u32(),
            margin: r.f64s(),
            invalid_samples: r.u64(),
            gaps: r.u64(),
            duplicates: r.u64(),
            deadline_misses: r.u64(),
            commands_sent: r.u64(),
            position_m: r.f64s(),
            velocity_m_s: r.f64s(),
            orientation_rad: r.f64s(),
            angular_rate_rad_s: r.f64s(),
        }
    }
    /// Mode and plan codes, cable count, detected cable in range, readiness codes, finite
    /// margins and a finite pose and twist.
    fn validate_body(&self) -> Result<(), WireError> {
        SupervisorMode::from_code(self.mode)?;
        PlanKind::from_code(self.plan_kind)?;
        let n = check_count(self.n_cables)?;
        if self.detected_cable < -1 || self.detected_cable >= n as i32 {
            return Err(WireError::DetectedCable {
                got: self.detected_cable,
                n_cables: self.n_cables,
            });
        }
        for &k in &self.readiness_kind[..n] {
            if k != 0 {
                PlanKind::from_code(u32::from(k))?;
            }
        }
        check_finite(&self.margin[..n], Field::Margin)?;
        check_finite(&self.position_m, Field::PositionM)?;
        check_finite(&self.velocity_m_s, Field::VelocityMS)?;
        check_finite(&self.orientation_rad, Field::OrientationRad)?;
        check_finite(&self.angular_rate_rad_s, Field::AngularRateRadS)
    }
    fn check_robot(&self, config_hash: u64, n_cables: usize) -> Result<(), WireError> {
        check_hash_count(&self.header, self.n_cables, config_hash, n_cables)
    }
}
