//! iceoryx2 service names, QoS and open-or-create helpers (identical on both sides).
//!
//! Both processes call the same helpers, so the QoS a side asks for on `open` always equals
//! what the creator set (iceoryx2 treats QoS given on `open` as minimum requirements). Each
//! service also carries the attribute `robot_config_hash` (16 hex digits): a process with a
//! different robot description fails to open the services instead of exchanging frames.
//! Setup functions allocate (names, shared memory); call them before the real-time loop.

use iceoryx2::node::{NodeCreationFailure, NodeListFailure, NodeWaitFailure};
use iceoryx2::port::listener::{ListenerCreateError, ListenerWaitError};
use iceoryx2::port::notifier::{NotifierCreateError, NotifierNotifyError};
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::port::{LoanError, ReceiveError, SendError};
use iceoryx2::prelude::*;
use iceoryx2::service::attribute::{AttributeDefinitionError, AttributeKey, AttributeValue};
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use iceoryx2::service::port_factory::{event as ev_factory, publish_subscribe as ps_factory};
use iceoryx2::service::service_name::ServiceNameError;

use crate::{EncoderSample, SupervisorStatus, TensionCommand};

/// Event id notified after each published sample / command.
pub const EVENT_NEW_FRAME: usize = 1;
/// Event id a listener receives when a notifier's port is dropped.
pub const EVENT_NOTIFIER_DROPPED: usize = 2;
/// Event id a listener receives once a dead notifier's node has been cleaned up
/// (someone called `try_cleanup_dead_nodes`).
pub const EVENT_NOTIFIER_DEAD: usize = 3;

/// Which service an [`IpcError`] concerns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Role {
    /// `EncoderSample` publish-subscribe service.
    Samples,
    /// Event service notified per sample.
    SampleEvent,
    /// `TensionCommand` publish-subscribe service.
    Commands,
    /// Event service notified per command.
    CommandEvent,
    /// `SupervisorStatus` publish-subscribe service.
    Status,
    /// `RecordFrame` publish-subscribe service (guard -> flight-recorder process).
    Records,
}

/// iceoryx2 setup or transfer failure.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IpcError {
    /// Node creation failed.
    #[error("creating the iceoryx2 node failed: {0:?}")]
    Node(NodeCreationFailure),
    /// A node or service name was rejected.
    #[error("invalid iceoryx2 name {name:?}")]
    Name {
        /// The offending name.
        name: String,
    },
    /// A service name was rejected.
    #[error("invalid service name: {0:?}")]
    ServiceName(ServiceNameError),
    /// Attribute construction failed.
    #[error("service attribute: {0:?}")]
    Attribute(AttributeDefinitionError),
    /// Opening / creating a publish-subscribe service failed (e.g. incompatible QoS, type,
    /// or a different `robot_config_hash` attribute).
    #[error("opening {role:?} failed: {source:?}")]
    OpenPubSub {
        /// Service concerned.
        role: Role,
        /// iceoryx2 reason.
        source: PublishSubscribeOpenOrCreateError,
    },
    /// Opening / creating an event service failed.
    #[error("opening {role:?} failed: {source:?}")]
    OpenEvent {
        /// Service concerned.
        role: Role,
        /// iceoryx2 reason.
        source: EventOpenOrCreateError,
    },
    /// Publisher creation failed (for commands: another guard already publishes, since
    /// `max_publishers = 1`).
    #[error("creating the {role:?} publisher failed: {source:?}")]
    Publisher {
        /// Service concerned.
        role: Role,
        /// iceoryx2 reason.
        source: PublisherCreateError,
    },
    /// Subscriber creation failed.
    #[error("creating the {role:?} subscriber failed: {source:?}")]
    Subscriber {
        /// Service concerned.
        role: Role,
        /// iceoryx2 reason.
        source: SubscriberCreateError,
    },
    /// Notifier creation failed.
    #[error("creating the {role:?} notifier failed: {source:?}")]
    Notifier {
        /// Service concerned.
        role: Role,
        /// iceoryx2 reason.
        source: NotifierCreateError,
    },
    /// Listener creation failed.
    #[error("creating the {role:?} listener failed: {source:?}")]
    Listener {
        /// Service concerned.
        role: Role,
        /// iceoryx2 reason.
        source: ListenerCreateError,
    },
    /// Loaning a shared-memory slot failed.
    #[error("loan on {role:?} failed: {source:?}")]
    Loan {
        /// Service concerned.
        role: Role,
        /// iceoryx2 reason.
        source: LoanError,
    },
    /// Sending failed.
    #[error("send on {role:?} failed: {source:?}")]
    Send {
        /// Service concerned.
        role: Role,
        /// iceoryx2 reason.
        source: SendError,
    },
    /// Receiving failed.
    #[error("receive on {role:?} failed: {source:?}")]
    Receive {
        /// Service concerned.
        role: Role,
        /// iceoryx2 reason.
        source: ReceiveError,
    },
    /// Notifying failed.
    #[error("notify on {role:?} failed: {source:?}")]
    Notify {
        /// Service concerned.
        role: Role,
        /// iceoryx2 reason.
        source: NotifierNotifyError,
    },
    /// Waiting on a listener failed.
    #[error("wait on {role:?} failed: {source:?}")]
    Wait {
        /// Service concerned.
        role: Role,
        /// iceoryx2 reason.
        source: ListenerWaitError,
    },
    /// `Node::wait` was interrupted (SIGINT) or a termination was requested (SIGTERM).
    #[error("node wait ended: {0:?}")]
    NodeWait(NodeWaitFailure),
    /// Listing nodes failed.
    #[error("listing nodes failed: {0:?}")]
    NodeList(NodeListFailure),
}

impl IpcError {
    /// `true` for a wait cut short by a signal that is not (by itself) a stop request: the
    /// listener's `InterruptSignal` (EINTR, e.g. SIGCONT after a SIGSTOP freeze) and
    /// `NodeWaitFailure::Interrupt`. A SIGINT / SIGTERM also interrupts the wait, and is seen as
    /// a termination request by the next `Node::wait` (see [`termination_requested`]).
    pub fn is_interrupt(&self) -> bool {
        matches!(
            self,
            IpcError::Wait {
                source: ListenerWaitError::InterruptSignal,
                ..
            } | IpcError::NodeWait(NodeWaitFailure::Interrupt)
        )
    }
}

/// `true` when iceoryx2's signal handler has seen SIGINT or SIGTERM (a zero-length
/// `Node::wait`; an `Interrupt` from another signal is not a termination request).
pub fn termination_requested(node: &Node<ipc::Service>) -> bool {
    matches!(
        node.wait(std::time::Duration::ZERO),
        Err(NodeWaitFailure::TerminationRequest)
    )
}

/// Quality of service of one publish-subscribe service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// `max_publishers`.
    pub max_publishers: usize,
    /// `max_subscribers`.
    pub max_subscribers: usize,
    /// `subscriber_max_buffer_size` (frames queued per subscriber).
    pub subscriber_max_buffer_size: usize,
    /// `history_size` (frames replayed to a late subscriber).
    pub history_size: usize,
    /// `subscriber_max_borrowed_samples`.
    pub subscriber_max_borrowed_samples: usize,
    /// `max_nodes`.
    pub max_nodes: usize,
    /// `enable_safe_overflow`: a full subscriber queue drops its oldest frame (never blocks
    /// the publisher).
    pub safe_overflow: bool,
}

impl Qos {
    /// Samples: one drive publishes; the guard plus observers subscribe.
    pub const SAMPLES: Self = Self {
        max_publishers: 1,
        max_subscribers: 4,
        subscriber_max_buffer_size: 8,
        history_size: 0,
        subscriber_max_borrowed_samples: 2,
        max_nodes: 8,
        safe_overflow: true,
    };
    /// Commands: only one guard may publish (`max_publishers = 1`).
    pub const COMMANDS: Self = Self {
        max_publishers: 1,
        max_subscribers: 4,
        subscriber_max_buffer_size: 8,
        history_size: 0,
        subscriber_max_borrowed_samples: 2,
        max_nodes: 8,
        safe_overflow: true,
    };
    /// Status: the guard publishes; HMI, logger and drive subscribe.
    pub const STATUS: Self = Self {
        max_publishers: 1,
        max_subscribers: 8,
        subscriber_max_buffer_size: 4,
        history_size: 1,
        subscriber_max_borrowed_samples: 2,
        max_nodes: 10,
        safe_overflow: true,
    };
    /// Event services: notifiers / listeners per event service.
    pub const EVENT_MAX_NOTIFIERS: usize = 2;
    /// Listeners per event service.
    pub const EVENT_MAX_LISTENERS: usize = 4;
    /// Nodes per event service.
    pub const EVENT_MAX_NODES: usize = 10;
}

/// Service names of one guard / drive pair: `cdpr-guard/<instance>/<service>`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    /// `EncoderSample` publish-subscribe.
    pub samples: String,
    /// Sample notification event.
    pub sample_event: String,
    /// `TensionCommand` publish-subscribe.
    pub commands: String,
    /// Command notification event.
    pub command_event: String,
    /// `SupervisorStatus` publish-subscribe.
    pub status: String,
}

impl ServiceNames {
    /// The default instance name.
    pub const DEFAULT_INSTANCE: &'static str = "default";

    /// Names for `instance` (several robots on one host use distinct instances).
    pub fn new(instance: &str) -> Self {
        let p = format!("cdpr-guard/{instance}");
        Self {
            samples: format!("{p}/samples"),
            sample_event: format!("{p}/samples/event"),
            commands: format!("{p}/commands"),
            command_event: format!("{p}/commands/event"),
            status: format!("{p}/status"),
        }
    }
}

/// The iceoryx2 configuration every cdpr-guard node uses: iceoryx2's built-in defaults,
/// passed from code so no `config/iceoryx2.toml` is looked up (and no warning printed).
pub fn iceoryx2_config() -> Config {
    Config::default()
}

/// Lowers iceoryx2's own log output to warnings and errors (call once at start-up).
pub fn quiet_iceoryx2_logs() {
    set_log_level(LogLevel::Warn);
}

/// Creates a node named `name` with [`iceoryx2_config`]. Dead nodes left by crashed
/// processes are cleaned up on creation (iceoryx2 default).
pub fn create_node(name: &str) -> Result<Node<ipc::Service>, IpcError> {
    let node_name = NodeName::new(name).map_err(|_| IpcError::Name {
        name: name.to_owned(),
    })?;
    NodeBuilder::new()
        .name(&node_name)
        .config(&iceoryx2_config())
        // SIGINT / SIGTERM end `Node::wait` with an error instead of killing the process
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .map_err(IpcError::Node)
}

pub(crate) fn service_name(name: &str) -> Result<ServiceName, IpcError> {
    ServiceName::new(name).map_err(IpcError::ServiceName)
}

pub(crate) fn verifier(robot_hash: u64) -> Result<AttributeVerifier, IpcError> {
    let bad = |s: &str| IpcError::Name { name: s.to_owned() };
    let key = AttributeKey::try_from("robot_config_hash").map_err(|_| bad("robot_config_hash"))?;
    let text = format!("{robot_hash:016x}");
    let value = AttributeValue::try_from(text.as_str()).map_err(|_| bad(&text))?;
    AttributeVerifier::new()
        .require(&key, &value)
        .map_err(IpcError::Attribute)
}

/// Port factory of the sample service.
pub type SampleService = ps_factory::PortFactory<ipc::Service, EncoderSample, ()>;
/// Port factory of the command service.
pub type CommandService = ps_factory::PortFactory<ipc::Service, TensionCommand, ()>;
/// Port factory of the status service.
pub type StatusService = ps_factory::PortFactory<ipc::Service, SupervisorStatus, ()>;
/// Port factory of an event service.
pub type EventService = ev_factory::PortFactory<ipc::Service>;

macro_rules! open_pubsub {
    ($node:expr, $name:expr, $ty:ty, $qos:expr, $hash:expr, $role:expr) => {{
        let q: Qos = $qos;
        $node
            .service_builder(&service_name($name)?)
            .publish_subscribe::<$ty>()
            .max_publishers(q.max_publishers)
            .max_subscribers(q.max_subscribers)
            .subscriber_max_buffer_size(q.subscriber_max_buffer_size)
            .history_size(q.history_size)
            .subscriber_max_borrowed_samples(q.subscriber_max_borrowed_samples)
            .max_nodes(q.max_nodes)
            .enable_safe_overflow(q.safe_overflow)
            .open_or_create_with_attributes(&verifier($hash)?)
            .map_err(|source| IpcError::OpenPubSub {
                role: $role,
                source,
            })
    }};
}

/// Opens (or creates) the `EncoderSample` service with [`Qos::SAMPLES`].
pub fn open_sample_service(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    robot_hash: u64,
) -> Result<SampleService, IpcError> {
    open_pubsub!(
        node,
        &names.samples,
        EncoderSample,
        Qos::SAMPLES,
        robot_hash,
        Role::Samples
    )
}

/// Opens (or creates) the `TensionCommand` service with [`Qos::COMMANDS`].
pub fn open_command_service(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    robot_hash: u64,
) -> Result<CommandService, IpcError> {
    open_pubsub!(
        node,
        &names.commands,
        TensionCommand,
        Qos::COMMANDS,
        robot_hash,
        Role::Commands
    )
}

/// Opens (or creates) the `SupervisorStatus` service with [`Qos::STATUS`].
pub fn open_status_service(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    robot_hash: u64,
) -> Result<StatusService, IpcError> {
    open_pubsub!(
        node,
        &names.status,
        SupervisorStatus,
        Qos::STATUS,
        robot_hash,
        Role::Status
    )
}

fn open_event(
    node: &Node<ipc::Service>,
    name: &str,
    robot_hash: u64,
    role: Role,
) -> Result<EventService, IpcError> {
    node.service_builder(&service_name(name)?)
        .event()
        .max_notifiers(Qos::EVENT_MAX_NOTIFIERS)
        .max_listeners(Qos::EVENT_MAX_LISTENERS)
        .max_nodes(Qos::EVENT_MAX_NODES)
        .event_id_max_value(EVENT_NOTIFIER_DEAD)
        .disable_notifier_created_event()
        .notifier_dropped_event(EventId::new(EVENT_NOTIFIER_DROPPED))
        .notifier_dead_event(EventId::new(EVENT_NOTIFIER_DEAD))
        .open_or_create_with_attributes(&verifier(robot_hash)?)
        .map_err(|source| IpcError::OpenEvent { role, source })
}

/// Opens (or creates) the event service the drive notifies after each sample.
pub fn open_sample_event(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    robot_hash: u64,
) -> Result<EventService, IpcError> {
    open_event(node, &names.sample_event, robot_hash, Role::SampleEvent)
}

/// Opens (or creates) the event service the guard notifies after each command.
pub fn open_command_event(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    robot_hash: u64,
) -> Result<EventService, IpcError> {
    open_event(node, &names.command_event, robot_hash, Role::CommandEvent)
}
