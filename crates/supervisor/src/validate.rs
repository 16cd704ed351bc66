//! Stage 1 of the cycle: frame validation (transport check, config hash, session, sequence,
//! finiteness, ranges, staleness). Pure, allocation-free.

use crate::frame::{FrameCheck, Sample};
use crate::params::{MAX_CABLES, SupervisorConfig};

/// Why a sample was not used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rejection {
    /// Transport check failed (CRC, version, layout).
    Frame(FrameCheck),
    /// The frame's robot config hash differs from the daemon's.
    ConfigHash,
    /// Cable count differs from the robot's.
    CableCount,
    /// A field is NaN/Inf (angle, rate or torque of the named cable).
    NonFinite {
        /// Cable index.
        cable: usize,
    },
    /// A field is outside its plausible range.
    OutOfRange {
        /// Cable index.
        cable: usize,
    },
    /// Same or older sequence number than the last accepted one (ignored, not an error).
    DuplicateOrOld,
    /// The drive timestamp is older than allowed relative to the injected clock.
    TooOld,
    /// Timestamp went backwards within a session.
    TimeBackwards,
    /// The angle moved inconsistently with the reported rates since the last accepted sample
    /// (step jump of the named cable).
    AngleJump {
        /// Cable index.
        cable: usize,
    },
}

/// Checks that each angle advanced by about the trapezoidal integral of the rates since the
/// previous accepted sample (`dt_s` apart): catches step jumps in any angle field.
pub(crate) fn check_continuity(
    prev: &Sample,
    s: &Sample,
    n: usize,
    dt_s: f64,
) -> Result<(), Rejection> {
    if !(dt_s > 0.0 && dt_s < 0.2) {
        return Ok(());
    }
    for i in 0..n.min(MAX_CABLES) {
        let predicted = 0.5 * (prev.rate_rad_s[i] + s.rate_rad_s[i]) * dt_s;
        let moved = s.angle_rad[i] - prev.angle_rad[i];
        let tol = 0.05 + 0.5 * (s.rate_rad_s[i] - prev.rate_rad_s[i]).abs() * dt_s;
        if (moved - predicted).abs() > tol {
            return Err(Rejection::AngleJump { cable: i });
        }
    }
    Ok(())
}

/// What the sequence/session tracker concluded about an incoming frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum SeqVerdict {
    /// First frame ever seen.
    First,
    /// Next in order; `gap` frames were skipped (0 when contiguous).
    InOrder {
        /// Number of missing sequence numbers before this one.
        gap: u64,
    },
    /// A different session id than the current one: the drive restarted.
    NewSession,
    /// Duplicate or old frame.
    DuplicateOrOld,
}

/// Tracks session and sequence of accepted frames.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct SeqTracker {
    session: Option<u64>,
    last_seq: u64,
    last_t_ns: u64,
}

impl SeqTracker {
    /// Classifies a frame (does not update state; call [`SeqTracker::accept`] when used).
    pub(crate) fn classify(&self, session_id: u64, seq: u64) -> SeqVerdict {
        match self.session {
            None => SeqVerdict::First,
            Some(s) if s != session_id => SeqVerdict::NewSession,
            Some(_) if seq <= self.last_seq => SeqVerdict::DuplicateOrOld,
            Some(_) => SeqVerdict::InOrder {
                gap: seq - self.last_seq - 1,
            },
        }
    }

    /// Records an accepted frame.
    pub fn accept(&mut self, session_id: u64, seq: u64, t_ns: u64) {
        self.session = Some(session_id);
        self.last_seq = seq;
        self.last_t_ns = t_ns;
    }

    /// Timestamp of the last accepted frame, ns.
    pub(crate) fn last_t_ns(&self) -> u64 {
        self.last_t_ns
    }

    /// Current session, if any frame was accepted.
    pub fn session(&self) -> Option<u64> {
        self.session
    }
}

/// Content checks of a sample against the robot: hash, layout, finiteness, ranges.
///
/// Measured tensions may be NaN ("not measured"); Inf or negative-huge ones are rejected.
pub(crate) fn check_content(
    s: &Sample,
    check: FrameCheck,
    n_cables: usize,
    config_hash: u64,
    cfg: &SupervisorConfig,
) -> Result<(), Rejection> {
    if check != FrameCheck::Ok {
        return Err(Rejection::Frame(check));
    }
    if s.config_hash != config_hash {
        return Err(Rejection::ConfigHash);
    }
    if s.n_cables != n_cables || n_cables > MAX_CABLES {
        return Err(Rejection::CableCount);
    }
    for i in 0..n_cables {
        let (a, r, q, t) = (
            s.angle_rad[i],
            s.rate_rad_s[i],
            s.torque_nm[i],
            s.tension_n[i],
        );
        if !(a.is_finite() && r.is_finite() && q.is_finite()) || t.is_infinite() {
            return Err(Rejection::NonFinite { cable: i });
        }
        // Angles: a cable cannot be longer than ~1e4 turns of any drum; subnormal values are
        // fine numerically, huge ones (1e308) are rejected here.
        if a.abs() > 1.0e5 || r.abs() > cfg.max_rate_rad_s || q.abs() > cfg.max_torque_nm {
            return Err(Rejection::OutOfRange { cable: i });
        }
        if t.is_finite() && !(-1.0e3..=1.0e7).contains(&t) {
            return Err(Rejection::OutOfRange { cable: i });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sequence_classification_matches_reference_model() {
        let mut t = SeqTracker::default();
        assert_eq!(t.classify(7, 1), SeqVerdict::First);
        t.accept(7, 1, 10);
        assert_eq!(t.classify(7, 2), SeqVerdict::InOrder { gap: 0 });
        assert_eq!(t.classify(7, 5), SeqVerdict::InOrder { gap: 3 });
        assert_eq!(t.classify(7, 1), SeqVerdict::DuplicateOrOld);
        assert_eq!(t.classify(7, 0), SeqVerdict::DuplicateOrOld);
        assert_eq!(t.classify(8, 1), SeqVerdict::NewSession);
    }

    #[test]
    fn content_checks_reject_non_finite_and_huge_values() {
        let cfg = SupervisorConfig::default();
        let mut s = Sample::ZERO;
        s.n_cables = 3;
        s.config_hash = 42;
        assert_eq!(check_content(&s, FrameCheck::Ok, 3, 42, &cfg), Ok(()));
        assert_eq!(
            check_content(&s, FrameCheck::Ok, 3, 43, &cfg),
            Err(Rejection::ConfigHash)
        );
        assert_eq!(
            check_content(&s, FrameCheck::BadCrc, 3, 42, &cfg),
            Err(Rejection::Frame(FrameCheck::BadCrc))
        );
        let mut n = s;
        n.rate_rad_s[1] = f64::NAN;
        assert_eq!(
            check_content(&n, FrameCheck::Ok, 3, 42, &cfg),
            Err(Rejection::NonFinite { cable: 1 })
        );
        let mut h = s;
        h.angle_rad[2] = 1.0e308;
        assert_eq!(
            check_content(&h, FrameCheck::Ok, 3, 42, &cfg),
            Err(Rejection::OutOfRange { cable: 2 })
        );
        let mut sub = s;
        sub.angle_rad[0] = f64::MIN_POSITIVE / 4.0;
        assert_eq!(check_content(&sub, FrameCheck::Ok, 3, 42, &cfg), Ok(()));
        let mut inf_t = s;
        inf_t.tension_n[0] = f64::INFINITY;
        assert!(check_content(&inf_t, FrameCheck::Ok, 3, 42, &cfg).is_err());
    }
}
