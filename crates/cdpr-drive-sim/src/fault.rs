//! Fault types of a scenario and their parsing from `[[faults]]` tables (the schema is in
//! the [`crate::scenario`] module docs).

use serde::Deserialize;

use crate::error::{SimError, invalid};
use crate::scenario::{nonneg, pos};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawFault {
    pub(crate) at_s: f64,
    pub(crate) kind: String,
    pub(crate) cable: Option<usize>,
    pub(crate) field: Option<String>,
    pub(crate) value: Option<String>,
    pub(crate) count: Option<u32>,
    pub(crate) duration_s: Option<f64>,
    pub(crate) exit_code: Option<i32>,
    pub(crate) factor: Option<f64>,
    pub(crate) bias_nm: Option<f64>,
}

/// A sample field a [`FaultKind::BadValue`] fault overwrites.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleField {
    /// `angle_rad`.
    Angle,
    /// `rate_rad_s`.
    Rate,
    /// `tension_n`.
    Tension,
    /// `torque_nm`.
    Torque,
    /// The header's `t_mono_ns` (only [`BadValue::Step`], in s).
    TimeNs,
}

/// The value a [`FaultKind::BadValue`] fault writes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BadValue {
    /// NaN.
    Nan,
    /// +infinity.
    Inf,
    /// -infinity.
    NegInf,
    /// 1e308.
    Huge,
    /// The smallest positive subnormal.
    Subnormal,
    /// The true value plus this step (rad, rad/s, N, N m; s for the timestamp).
    Step(f64),
}

/// What a fault does.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum FaultKind {
    /// Cable `cable` breaks (tension 0 from now on).
    CutCable {
        /// 0-based cable index.
        cable: usize,
    },
    /// The electromagnet holding counterweight cable `cable` lets go (the thesis's break of
    /// the prototype's third cable, ch. 7): the cable detaches, tension 0 from now on. The
    /// drive commanded it, so it knows: its controller stops counting the counterweight's
    /// force, and the event is announced with the first sample after it
    /// ([`crate::truth::GroundTruth::cuts`], for `Supervisor::declare_external_fault`).
    /// Only for a `kind = "counterweight"` cable.
    ReleaseCounterweight {
        /// 0-based cable index (a counterweight cable).
        cable: usize,
    },
    /// From now on only `factor` of cable `cable`'s motor torque reaches its drum (a slipping
    /// transmission: partial tension loss, `tau r = factor T` at rest; 1 stops the slip).
    SlipCable {
        /// 0-based cable index.
        cable: usize,
        /// Fraction of the motor torque transmitted, in (0, 1].
        factor: f64,
    },
    /// From now on a constant `bias_nm` adds to cable `cable`'s motor torque at the drum
    /// (a motor torque bias: the drive reports the commanded torque, the drum gets
    /// `T + bias_nm`; 0 removes it).
    TorqueBias {
        /// 0-based cable index.
        cable: usize,
        /// Torque added at the drum, N m (finite).
        bias_nm: f64,
    },
    /// `field[cable]` is overwritten for `count` samples (then sealed: a valid CRC).
    BadValue {
        /// Field.
        field: SampleField,
        /// Cable slot.
        cable: usize,
        /// Written value.
        value: BadValue,
        /// Number of consecutive samples.
        count: u32,
    },
    /// No sample is published for `duration_s` (`round(duration_s / period_s)` cycles; the
    /// plant keeps running and no sequence numbers are used).
    Stall {
        /// Stall length, s.
        duration_s: f64,
    },
    /// `count` samples are not published (their sequence numbers are skipped: a gap).
    Drop {
        /// Number of samples.
        count: u32,
    },
    /// `count` samples are each published twice.
    Duplicate {
        /// Number of samples.
        count: u32,
    },
    /// `count` pairs of consecutive samples are swapped (sample k published after k+1).
    Reorder {
        /// Number of pairs.
        count: u32,
    },
    /// `count` samples get a flipped bit after sealing (CRC error).
    BitFlip {
        /// Number of samples.
        count: u32,
    },
    /// `count` samples carry a wrong robot config hash.
    WrongConfigHash {
        /// Number of samples.
        count: u32,
    },
    /// The drive starts a new session (new session id, sequence restarts at 1).
    NewSession,
    /// In-place drive restart: down for `duration_s` (no samples, brakes on), then a fresh
    /// process (new session, sequence from 1, no command memory, `Nominal`, holding position).
    Restart {
        /// Downtime, s (0 = the new process is up in the same cycle).
        duration_s: f64,
    },
    /// The drive process exits with `exit_code` (in-process: reported to the caller).
    Exit {
        /// Process exit code.
        exit_code: i32,
    },
}

/// A fault at a given simulated time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    /// Simulated time of injection, s.
    pub at_s: f64,
    /// What happens.
    pub kind: FaultKind,
}

pub(crate) fn parse_fault(f: &RawFault, k: usize) -> Result<Fault, SimError> {
    let field = |s: &str| format!("faults[{k}].{s}");
    nonneg(f.at_s, &field("at_s"))?;
    let count = || -> Result<u32, SimError> {
        match f.count {
            Some(0) => Err(invalid(field("count"), "must be >= 1")),
            Some(c) => Ok(c),
            None => Ok(1),
        }
    };
    let cable = || {
        f.cable
            .ok_or_else(|| invalid(field("cable"), "required for this kind"))
    };
    let kind = match f.kind.as_str() {
        "cut_cable" => FaultKind::CutCable { cable: cable()? },
        "release_counterweight" => FaultKind::ReleaseCounterweight { cable: cable()? },
        "bad_value" => {
            let sf = match f.field.as_deref() {
                Some("angle_rad") => SampleField::Angle,
                Some("rate_rad_s") => SampleField::Rate,
                Some("tension_n") => SampleField::Tension,
                Some("torque_nm") => SampleField::Torque,
                Some("t_mono_ns") => SampleField::TimeNs,
                other => {
                    return Err(invalid(
                        field("field"),
                        format!(
                            "angle_rad, rate_rad_s, tension_n, torque_nm or t_mono_ns, got {other:?}"
                        ),
                    ));
                }
            };
            let v = match f.value.as_deref() {
                Some("nan") => BadValue::Nan,
                Some("inf") => BadValue::Inf,
                Some("neg_inf") => BadValue::NegInf,
                Some("huge") => BadValue::Huge,
                Some("subnormal") => BadValue::Subnormal,
                Some(s) if s.starts_with("step:") => match s[5..].trim().parse::<f64>() {
                    Ok(x) if x.is_finite() => BadValue::Step(x),
                    _ => return Err(invalid(field("value"), format!("bad step value {s:?}"))),
                },
                other => {
                    return Err(invalid(
                        field("value"),
                        format!("nan, inf, neg_inf, huge, subnormal or step:X, got {other:?}"),
                    ));
                }
            };
            if sf == SampleField::TimeNs && !matches!(v, BadValue::Step(_)) {
                return Err(invalid(
                    field("value"),
                    "the timestamp t_mono_ns takes step:X (s) only",
                ));
            }
            FaultKind::BadValue {
                field: sf,
                cable: cable()?,
                value: v,
                count: count()?,
            }
        }
        "stall" => {
            let d = f
                .duration_s
                .ok_or_else(|| invalid(field("duration_s"), "required for stall"))?;
            pos(d, &field("duration_s"))?;
            FaultKind::Stall { duration_s: d }
        }
        "slip_cable" => {
            let x = f
                .factor
                .ok_or_else(|| invalid(field("factor"), "required for slip_cable"))?;
            if !(x > 0.0 && x <= 1.0) {
                return Err(invalid(
                    field("factor"),
                    format!("must be in (0, 1], got {x}"),
                ));
            }
            FaultKind::SlipCable {
                cable: cable()?,
                factor: x,
            }
        }
        "torque_bias" => {
            let b = f
                .bias_nm
                .ok_or_else(|| invalid(field("bias_nm"), "required for torque_bias"))?;
            if !b.is_finite() {
                return Err(invalid(
                    field("bias_nm"),
                    format!("must be finite, got {b}"),
                ));
            }
            FaultKind::TorqueBias {
                cable: cable()?,
                bias_nm: b,
            }
        }
        "reorder" => FaultKind::Reorder { count: count()? },
        "restart" => {
            let d = f.duration_s.unwrap_or(0.0);
            nonneg(d, &field("duration_s"))?;
            FaultKind::Restart { duration_s: d }
        }
        "drop" => FaultKind::Drop { count: count()? },
        "duplicate" => FaultKind::Duplicate { count: count()? },
        "bit_flip" => FaultKind::BitFlip { count: count()? },
        "wrong_config_hash" => FaultKind::WrongConfigHash { count: count()? },
        "new_session" => FaultKind::NewSession,
        "exit" => FaultKind::Exit {
            exit_code: f.exit_code.unwrap_or(3),
        },
        other => {
            return Err(invalid(
                field("kind"),
                format!(
                    "unknown fault kind {other:?} (cut_cable, release_counterweight, slip_cable, torque_bias, bad_value, stall, drop, duplicate, reorder, bit_flip, wrong_config_hash, new_session, restart, exit)"
                ),
            ));
        }
    };
    Ok(Fault { at_s: f.at_s, kind })
}
