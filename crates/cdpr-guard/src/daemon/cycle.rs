//! One daemon cycle around the core: step, publish the command and the status (the caller
//! then queues the cycle record). [`CycleEmitter`] holds what must persist over the whole run (the guard session,
//! the frame sequence, the alarm latch, the publish-failure count); [`CyclePorts`] is where
//! the frames go (the iceoryx2 [`GuardEndpoint`]; a test double in tests). Allocation-free.

use cdpr_wire::{GuardEndpoint, IpcError, SupervisorStatus, TensionCommand};

use crate::wire::{AlarmTracker, StatusStamp, encode_command, encode_status};
use supervisor::core::{StepStatus, Supervisor};
use supervisor::frame::CycleInput;
use supervisor::output::CycleOutput;

/// Where one cycle's frames are published.
pub trait CyclePorts {
    /// Publish failure.
    type Error;
    /// Publishes (and notifies) a sealed command frame.
    ///
    /// # Errors
    /// The frame could not be sent.
    fn publish_command(&self, cmd: &TensionCommand) -> Result<(), Self::Error>;
    /// Publishes a sealed status frame.
    ///
    /// # Errors
    /// The frame could not be sent.
    fn publish_status(&self, status: &SupervisorStatus) -> Result<(), Self::Error>;
}

impl CyclePorts for GuardEndpoint {
    type Error = IpcError;
    fn publish_command(&self, cmd: &TensionCommand) -> Result<(), IpcError> {
        GuardEndpoint::publish_command(self, cmd)
    }
    fn publish_status(&self, status: &SupervisorStatus) -> Result<(), IpcError> {
        GuardEndpoint::publish_status(self, status)
    }
}

/// The daemon's per-run cycle state (created once before the loop).
#[derive(Debug, Clone, Copy)]
pub struct CycleEmitter {
    session: u64,
    config_hash: u64,
    n_cables: usize,
    seq: u64,
    alarms: AlarmTracker,
}

impl CycleEmitter {
    /// State for a run of `sup` (its robot's hash and cable count) as guard session `session`.
    pub fn new(sup: &Supervisor, session: u64) -> Self {
        Self {
            session,
            config_hash: sup.robot().config_hash,
            n_cables: sup.robot().n_cables,
            seq: 0,
            alarms: AlarmTracker::default(),
        }
    }

    /// Frames published so far (the sequence number of the last command / status).
    pub fn seq(&self) -> u64 {
        self.seq
    }

    /// Steps the core once with `input` at `now_ns`, publishes the command and the status
    /// (frame sequence `seq() + 1`), and counts each failed publish in the core's
    /// `publish_failures` (also in this cycle's `out.counters`, so the record shows it).
    pub fn step<P: CyclePorts>(
        &mut self,
        sup: &mut Supervisor,
        input: &CycleInput,
        now_ns: u64,
        out: &mut CycleOutput,
        ports: &P,
    ) -> StepStatus {
        let step = sup.step(input, now_ns, out);
        self.seq += 1;
        let cmd = encode_command(
            &out.command,
            self.session,
            self.seq,
            now_ns,
            self.config_hash,
        );
        let mut failed = u64::from(ports.publish_command(&cmd).is_err());
        let stamp = StatusStamp {
            session_id: self.session,
            seq: self.seq,
            t_mono_ns: now_ns,
            config_hash: self.config_hash,
            n_cables: self.n_cables,
        };
        let st = encode_status(
            &out.status,
            &out.estimate,
            &out.counters,
            self.alarms.update(out),
            !input.drive_alive,
            &stamp,
        );
        failed += u64::from(ports.publish_status(&st).is_err());
        if failed > 0 {
            sup.note_publish_failures(failed);
            out.counters.publish_failures = sup.counters().publish_failures;
        }
        step
    }
}
