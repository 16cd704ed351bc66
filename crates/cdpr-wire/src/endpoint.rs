//! Thin per-process endpoints: [`DriveEndpoint`] (drive side) and [`GuardEndpoint`]
//! (daemon side), each owning its node and ports.
//!
//! Per-cycle calls (`publish_*`, `receive_*`, `try_wait_*`) copy one frame into / out of
//! shared memory and do not block; they do not allocate, except that iceoryx2 0.10's
//! `Publisher::loan_uninit` allocates one small `Arc` per loaned sample (the chunk's shared
//! state), so each `publish_*` makes one heap allocation inside iceoryx2 (`wait_*` block up to their timeout;
//! [`SampleWaiter::wait_until`] blocks until an absolute deadline without overshooting it).
//! [`PeerState`] polling reads node files and may allocate: call it at a low rate
//! (e.g. every 100 ms), not every cycle. iceoryx2 does not push peer death: it must be polled.

use core::time::Duration;
use std::time::Instant;

use iceoryx2_bb_posix::file_descriptor_set::{
    FileDescriptorSet, FileDescriptorSetAddError, FileDescriptorSetWaitError, FileEvent,
};

use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use crate::service::{
    CommandService, EVENT_NEW_FRAME, EVENT_NOTIFIER_DEAD, EventService, IpcError, Role,
    SampleService, ServiceNames, StatusService, create_node, open_command_event,
    open_command_service, open_sample_event, open_sample_service, open_status_service,
};
use crate::{EncoderSample, SupervisorStatus, TensionCommand};

/// Other processes attached to a service, as seen by one poll.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PeerState {
    /// Peer nodes alive.
    pub alive: u32,
    /// Peer nodes whose process died (seen at once after a kill).
    pub dead: u32,
    /// Dead nodes whose resources this poll released (`try_cleanup_dead_nodes`); the
    /// notifier-dead event fires only after this.
    pub cleaned: u64,
}

fn poll_peers<F: PortFactory<Service = ipc::Service>>(
    node: &Node<ipc::Service>,
    factory: &F,
) -> PeerState {
    let own = *node.id();
    let mut st = PeerState::default();
    // `nodes` reports the nodes attached to this service; errors reading one entry are
    // treated as "not alive"
    let _ = factory.nodes(|state| {
        match state {
            NodeState::Alive(v) if *v.id() != own => st.alive += 1,
            NodeState::Dead(_) => st.dead += 1,
            _ => {}
        }
        CallbackProgression::Continue
    });
    if st.dead > 0 {
        st.cleaned = node.try_cleanup_dead_nodes().cleanups;
    }
    st
}

fn drain_events(listener: &Listener<ipc::Service>, role: Role) -> Result<(bool, bool), IpcError> {
    let (mut new, mut dead) = (false, false);
    listener
        .try_wait(|a| {
            let id = a.id.as_value();
            new |= id == EVENT_NEW_FRAME;
            dead |= id == EVENT_NOTIFIER_DEAD;
        })
        .map_err(|source| IpcError::Wait { role, source })?;
    Ok((new, dead))
}

/// The node and the five services of one instance, opened identically by both endpoints
/// (same names, same QoS, same robot-hash attribute).
struct Services {
    node: Node<ipc::Service>,
    samples: SampleService,
    commands: CommandService,
    status: StatusService,
    sample_event: EventService,
    command_event: EventService,
}

impl Services {
    /// Creates the node `node_name` and opens every service of `instance` for `robot_hash`
    /// (allocates; start-up only).
    fn open(instance: &str, node_name: &str, robot_hash: u64) -> Result<Self, IpcError> {
        let names = ServiceNames::new(instance);
        let node = create_node(node_name)?;
        Ok(Self {
            samples: open_sample_service(&node, &names, robot_hash)?,
            commands: open_command_service(&node, &names, robot_hash)?,
            status: open_status_service(&node, &names, robot_hash)?,
            sample_event: open_sample_event(&node, &names, robot_hash)?,
            command_event: open_command_event(&node, &names, robot_hash)?,
            node,
        })
    }
}

/// Drive side: publishes samples (+ notify), receives commands and status.
#[derive(Debug)]
pub struct DriveEndpoint {
    sample_pub: Publisher<ipc::Service, EncoderSample, ()>,
    sample_notifier: Notifier<ipc::Service>,
    command_sub: Subscriber<ipc::Service, TensionCommand, ()>,
    command_listener: Listener<ipc::Service>,
    status_sub: Subscriber<ipc::Service, SupervisorStatus, ()>,
    samples: SampleService,
    commands: CommandService,
    _status: StatusService,
    _sample_event: EventService,
    _command_event: EventService,
    node: Node<ipc::Service>,
}

impl DriveEndpoint {
    /// Creates the node `node_name` and opens all services of `instance` for the robot with
    /// `robot_hash` (allocates; call once at start-up).
    pub fn new(instance: &str, node_name: &str, robot_hash: u64) -> Result<Self, IpcError> {
        let Services {
            node,
            samples,
            commands,
            status,
            sample_event,
            command_event,
        } = Services::open(instance, node_name, robot_hash)?;
        let sample_pub =
            samples
                .publisher_builder()
                .create()
                .map_err(|source| IpcError::Publisher {
                    role: Role::Samples,
                    source,
                })?;
        let sample_notifier = sample_event
            .notifier_builder()
            .default_event_id(EventId::new(EVENT_NEW_FRAME))
            .create()
            .map_err(|source| IpcError::Notifier {
                role: Role::SampleEvent,
                source,
            })?;
        let command_sub =
            commands
                .subscriber_builder()
                .create()
                .map_err(|source| IpcError::Subscriber {
                    role: Role::Commands,
                    source,
                })?;
        let command_listener = command_event
            .listener_builder()
            .create()
            .map_err(|source| IpcError::Listener {
                role: Role::CommandEvent,
                source,
            })?;
        let status_sub =
            status
                .subscriber_builder()
                .create()
                .map_err(|source| IpcError::Subscriber {
                    role: Role::Status,
                    source,
                })?;
        Ok(Self {
            sample_pub,
            sample_notifier,
            command_sub,
            command_listener,
            status_sub,
            samples,
            commands,
            _status: status,
            _sample_event: sample_event,
            _command_event: command_event,
            node,
        })
    }

    /// The drive's node (for `node.wait(cycle)` loops).
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// Copies `sample` (already sealed) into shared memory, sends it, notifies listeners.
    pub fn publish_sample(&self, sample: &EncoderSample) -> Result<(), IpcError> {
        let slot = self
            .sample_pub
            .loan_uninit()
            .map_err(|source| IpcError::Loan {
                role: Role::Samples,
                source,
            })?;
        slot.write_payload(*sample)
            .send()
            .map_err(|source| IpcError::Send {
                role: Role::Samples,
                source,
            })?;
        self.sample_notifier
            .notify()
            .map_err(|source| IpcError::Notify {
                role: Role::SampleEvent,
                source,
            })?;
        Ok(())
    }

    /// Copies the next queued command (unvalidated) into `out`; `Ok(false)` if none.
    pub fn receive_command(&self, out: &mut TensionCommand) -> Result<bool, IpcError> {
        match self
            .command_sub
            .receive()
            .map_err(|source| IpcError::Receive {
                role: Role::Commands,
                source,
            })? {
            Some(s) => {
                *out = *s;
                Ok(true)
            }
            None => Ok(false),
        }
    }

    /// Copies the next queued status (unvalidated) into `out`; `Ok(false)` if none.
    pub fn receive_status(&self, out: &mut SupervisorStatus) -> Result<bool, IpcError> {
        match self
            .status_sub
            .receive()
            .map_err(|source| IpcError::Receive {
                role: Role::Status,
                source,
            })? {
            Some(s) => {
                *out = *s;
                Ok(true)
            }
            None => Ok(false),
        }
    }

    /// Blocks up to `timeout` for a command notification; returns whether one arrived.
    pub fn wait_command(&self, timeout: Duration) -> Result<bool, IpcError> {
        let mut new = false;
        self.command_listener
            .timed_wait(|a| new |= a.id.as_value() == EVENT_NEW_FRAME, timeout)
            .map_err(|source| IpcError::Wait {
                role: Role::CommandEvent,
                source,
            })?;
        Ok(new)
    }

    /// The command-event listener (attach it to a `WaitSet`).
    pub fn command_listener(&self) -> &Listener<ipc::Service> {
        &self.command_listener
    }

    /// Polls the guard side: nodes attached to the command service (the guard and any
    /// observer). Cleans up dead nodes when it finds some. May allocate: low rate only.
    pub fn poll_guard(&self) -> PeerState {
        poll_peers(&self.node, &self.commands)
    }

    /// Number of subscribers currently connected to our sample publisher's service, other
    /// nodes than ours (same as [`Self::poll_guard`] but on the sample service).
    pub fn poll_sample_peers(&self) -> PeerState {
        poll_peers(&self.node, &self.samples)
    }
}

/// Guard (daemon) side: receives samples, publishes commands (the only publisher) and status.
#[derive(Debug)]
pub struct GuardEndpoint {
    sample_sub: Subscriber<ipc::Service, EncoderSample, ()>,
    sample_listener: Listener<ipc::Service>,
    command_pub: Publisher<ipc::Service, TensionCommand, ()>,
    command_notifier: Notifier<ipc::Service>,
    status_pub: Publisher<ipc::Service, SupervisorStatus, ()>,
    samples: SampleService,
    _commands: CommandService,
    _status: StatusService,
    _sample_event: EventService,
    _command_event: EventService,
    node: Node<ipc::Service>,
}

impl GuardEndpoint {
    /// Creates the node and opens all services of `instance`; fails with
    /// [`IpcError::Publisher`] if another guard already publishes commands.
    pub fn new(instance: &str, node_name: &str, robot_hash: u64) -> Result<Self, IpcError> {
        let Services {
            node,
            samples,
            commands,
            status,
            sample_event,
            command_event,
        } = Services::open(instance, node_name, robot_hash)?;
        let sample_sub =
            samples
                .subscriber_builder()
                .create()
                .map_err(|source| IpcError::Subscriber {
                    role: Role::Samples,
                    source,
                })?;
        let sample_listener =
            sample_event
                .listener_builder()
                .create()
                .map_err(|source| IpcError::Listener {
                    role: Role::SampleEvent,
                    source,
                })?;
        let command_pub =
            commands
                .publisher_builder()
                .create()
                .map_err(|source| IpcError::Publisher {
                    role: Role::Commands,
                    source,
                })?;
        let command_notifier = command_event
            .notifier_builder()
            .default_event_id(EventId::new(EVENT_NEW_FRAME))
            .create()
            .map_err(|source| IpcError::Notifier {
                role: Role::CommandEvent,
                source,
            })?;
        let status_pub =
            status
                .publisher_builder()
                .create()
                .map_err(|source| IpcError::Publisher {
                    role: Role::Status,
                    source,
                })?;
        Ok(Self {
            sample_sub,
            sample_listener,
            command_pub,
            command_notifier,
            status_pub,
            samples,
            _commands: commands,
            _status: status,
            _sample_event: sample_event,
            _command_event: command_event,
            node,
        })
    }

    /// The guard's node (for `node.wait(cycle)` loops).
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// Copies the next queued sample (unvalidated: run [`crate::Frame::validate`]) into `out`;
    /// `Ok(false)` if none is queued.
    pub fn receive_sample(&self, out: &mut EncoderSample) -> Result<bool, IpcError> {
        match self
            .sample_sub
            .receive()
            .map_err(|source| IpcError::Receive {
                role: Role::Samples,
                source,
            })? {
            Some(s) => {
                *out = *s;
                Ok(true)
            }
            None => Ok(false),
        }
    }

    /// Copies `cmd` (already sealed) into shared memory, sends it, notifies the drive.
    pub fn publish_command(&self, cmd: &TensionCommand) -> Result<(), IpcError> {
        let slot = self
            .command_pub
            .loan_uninit()
            .map_err(|source| IpcError::Loan {
                role: Role::Commands,
                source,
            })?;
        slot.write_payload(*cmd)
            .send()
            .map_err(|source| IpcError::Send {
                role: Role::Commands,
                source,
            })?;
        self.command_notifier
            .notify()
            .map_err(|source| IpcError::Notify {
                role: Role::CommandEvent,
                source,
            })?;
        Ok(())
    }

    /// Copies `status` (already sealed) into shared memory and sends it.
    pub fn publish_status(&self, status: &SupervisorStatus) -> Result<(), IpcError> {
        let slot = self
            .status_pub
            .loan_uninit()
            .map_err(|source| IpcError::Loan {
                role: Role::Status,
                source,
            })?;
        slot.write_payload(*status)
            .send()
            .map_err(|source| IpcError::Send {
                role: Role::Status,
                source,
            })?;
        Ok(())
    }

    /// Blocks up to `timeout` for a sample notification. Returns `(new_sample, drive_dead)`:
    /// `drive_dead` is set once a dead drive's notifier was cleaned up.
    pub fn wait_sample(&self, timeout: Duration) -> Result<(bool, bool), IpcError> {
        let (mut new, mut dead) = (false, false);
        self.sample_listener
            .timed_wait(
                |a| {
                    let id = a.id.as_value();
                    new |= id == EVENT_NEW_FRAME;
                    dead |= id == EVENT_NOTIFIER_DEAD;
                },
                timeout,
            )
            .map_err(|source| IpcError::Wait {
                role: Role::SampleEvent,
                source,
            })?;
        Ok((new, dead))
    }

    /// Non-blocking variant of [`Self::wait_sample`] (drains pending notifications).
    pub fn try_wait_sample(&self) -> Result<(bool, bool), IpcError> {
        drain_events(&self.sample_listener, Role::SampleEvent)
    }

    /// A precise waiter on the sample event for the daemon's tick (allocates its descriptor
    /// set once; start-up only). See [`SampleWaiter`].
    ///
    /// # Errors
    /// [`SampleWaitError::Setup`] when the listener's descriptor cannot be watched.
    pub fn sample_waiter(&self) -> Result<SampleWaiter<'_>, SampleWaitError> {
        let set = FileDescriptorSet::new();
        let guard = set
            .add(&self.sample_listener)
            .map_err(SampleWaitError::Setup)?;
        // The guard only removes the descriptor from the set on drop; forgetting it keeps the
        // descriptor in the set for the set's whole life. The set lives in a `SampleWaiter`
        // that borrows this endpoint, so the listener (and its descriptor) outlives it.
        std::mem::forget(guard);
        Ok(SampleWaiter { set, ep: self })
    }

    /// The sample-event listener (attach it to a `WaitSet`).
    pub fn sample_listener(&self) -> &Listener<ipc::Service> {
        &self.sample_listener
    }

    /// Polls the drive side: peer nodes attached to the sample service. A killed drive shows
    /// as `dead` at once; this call then cleans it up (which also fires the notifier-dead
    /// event). May allocate: call at a low rate, not every cycle.
    pub fn poll_drive(&self) -> PeerState {
        poll_peers(&self.node, &self.samples)
    }
}

/// Failure of a [`SampleWaiter`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SampleWaitError {
    /// The listener's descriptor could not be added to the waiter's set.
    #[error("watching the sample event failed: {0:?}")]
    Setup(FileDescriptorSetAddError),
    /// `select(2)` failed (`Interrupt`: a signal arrived).
    #[error("select on the sample event failed: {0:?}")]
    Select(FileDescriptorSetWaitError),
    /// Draining the notifications failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

impl SampleWaitError {
    /// `true` for a wait cut short by a signal (see [`IpcError::is_interrupt`]).
    pub fn is_interrupt(&self) -> bool {
        match self {
            Self::Select(e) => *e == FileDescriptorSetWaitError::Interrupt,
            Self::Ipc(e) => e.is_interrupt(),
            Self::Setup(_) => false,
        }
    }
}

/// Waits for the guard's sample event or an absolute deadline, whichever comes first, without
/// overshooting the deadline by more than the kernel's wake-up latency.
///
/// Why not the listener's own timed wait: it is a socket receive timeout (`SO_RCVTIMEO`),
/// which the kernel counts in scheduler ticks, so while no sample arrives a 1 ms wait returns
/// up to a tick (4-10 ms) late. iceoryx2's `WaitSet` waits in `epoll_wait`, whose timeout is
/// rounded up to whole milliseconds (a 0.3 ms wait lasts 1 ms) and which allocates per
/// wake-up. This waiter blocks in `select(2)` on the listener's descriptor with a
/// microsecond timeout (a high-resolution timer: its slack is the thread's timer slack,
/// 50 us by default, 0 under SCHED_FIFO), recomputed from the absolute deadline on every
/// call, so the caller's tick grid does not drift. It blocks in the kernel (no polling: the
/// drive keeps its CPU share on a two-core host). No allocation per call.
#[derive(Debug)]
pub struct SampleWaiter<'ep> {
    set: FileDescriptorSet,
    ep: &'ep GuardEndpoint,
}

impl SampleWaiter<'_> {
    /// Blocks until a sample notification arrives or `deadline` passes (returns at once when
    /// it already passed). Drains the pending notifications and returns
    /// `(new_sample, drive_dead)` as [`GuardEndpoint::wait_sample`] does; both `false` when
    /// the deadline passed first. No allocation.
    ///
    /// # Errors
    /// [`SampleWaitError::Select`] (a signal: [`SampleWaitError::is_interrupt`]) or a drain
    /// failure.
    pub fn wait_until(&self, deadline: Instant) -> Result<(bool, bool), SampleWaitError> {
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(self.ep.try_wait_sample()?);
            }
            // the timeout is whole microseconds, truncated: round up so the deadline has
            // passed when select returns without an event
            let timeout = Duration::from_micros(
                u64::try_from(left.as_nanos().div_ceil(1000)).unwrap_or(u64::MAX),
            );
            let mut ready = false;
            self.set
                .timed_wait(timeout, FileEvent::Read, |_| ready = true)
                .map_err(SampleWaitError::Select)?;
            if ready {
                return Ok(self.ep.try_wait_sample()?);
            }
        }
    }
}
