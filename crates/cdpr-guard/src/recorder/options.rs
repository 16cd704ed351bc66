//! Recorder settings ([`RecorderOptions`]): queue capacity, writer-thread set-up, rotation.

use std::time::Duration;

use super::RunMeta;
use crate::error::GuardError;
use supervisor::SupervisorError;

/// Recorder settings: queue capacity, writer-thread set-up, log rotation.
#[derive(Debug, Clone, Copy)]
pub struct RecorderOptions {
    /// Queue capacity, records (at least 1 is used).
    pub capacity: usize,
    /// Run first on the writer thread (see [`super::RecorderHandle::start_with_setup`]).
    pub thread_setup: Option<fn() -> RunMeta>,
    segment: Option<Duration>,
}

impl RecorderOptions {
    /// A queue of `capacity` records, no set-up hook, no rotation (one file).
    pub fn new(capacity: usize) -> Self {
        Self {
            capacity,
            thread_setup: None,
            segment: None,
        }
    }

    /// Sets the writer thread's set-up hook.
    #[must_use]
    pub fn with_thread_setup(mut self, setup: Option<fn() -> RunMeta>) -> Self {
        self.thread_setup = setup;
        self
    }

    /// Rotates the log: a segment covers at most `seconds` of the writer thread's monotonic
    /// time (checked before each cycle is written, so a segment ends between two cycles, at
    /// most one cycle late; a segment holds at least one cycle). Naming and content:
    /// [`super::segments`].
    ///
    /// # Errors
    /// [`GuardError::Supervisor`] with [`SupervisorError::InvalidParameter`]
    /// (`recorder segment_s`) unless `seconds` is finite,
    /// `> 0` and representable as a [`Duration`] of at least 1 ns.
    pub fn with_segment_s(mut self, seconds: f64) -> Result<Self, GuardError> {
        let bad = GuardError::Supervisor(SupervisorError::InvalidParameter {
            field: "recorder segment_s",
            cable: None,
            value: seconds,
        });
        if !(seconds.is_finite() && seconds > 0.0) {
            return Err(bad);
        }
        match Duration::try_from_secs_f64(seconds) {
            Ok(d) if !d.is_zero() => {
                self.segment = Some(d);
                Ok(self)
            }
            _ => Err(bad),
        }
    }

    /// The maximum segment duration, `None` without rotation.
    pub fn segment(&self) -> Option<Duration> {
        self.segment
    }
}
