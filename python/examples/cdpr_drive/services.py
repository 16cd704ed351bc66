"""The iceoryx2 node and the five cdpr-guard services, with the settings of `docs/ipc.md`.

Every side opens (or creates) every service with exactly these values, so either side may
start first: iceoryx2 checks a service opened later against the creator's settings (a
larger count / size than the creator's fails, a smaller one opens; the notifier
created / dropped / dead event ids and `enable_safe_overflow` must be equal; see the
contract page for the exact rules).
"""

from __future__ import annotations

import signal
from dataclasses import dataclass
from typing import Any

import iceoryx2 as iox2

from .wire import EncoderSample, SupervisorStatus, TensionCommand, hash_hex

EVENT_NEW_FRAME = 1
EVENT_NOTIFIER_DROPPED = 2
EVENT_NOTIFIER_DEAD = 3


@dataclass(frozen=True)
class PubSubQos:
    """Publish-subscribe settings of one service."""

    max_publishers: int
    max_subscribers: int
    subscriber_max_buffer_size: int
    history_size: int
    subscriber_max_borrowed_samples: int
    max_nodes: int
    enable_safe_overflow: bool = True


SAMPLES_QOS = PubSubQos(1, 4, 8, 0, 2, 8)
COMMANDS_QOS = PubSubQos(1, 4, 8, 0, 2, 8)
STATUS_QOS = PubSubQos(1, 8, 4, 1, 2, 10)
EVENT_MAX_NOTIFIERS = 2
EVENT_MAX_LISTENERS = 4
EVENT_MAX_NODES = 10
EVENT_ID_MAX_VALUE = 3


def names(instance: str) -> dict[str, str]:
    """Service names of one instance."""
    p = f"cdpr-guard/{instance}"
    return {
        "samples": f"{p}/samples",
        "sample_event": f"{p}/samples/event",
        "commands": f"{p}/commands",
        "command_event": f"{p}/commands/event",
        "status": f"{p}/status",
    }


def create_node(name: str) -> Any:
    """A node with iceoryx2's built-in default configuration (no config file looked up);
    SIGINT / SIGTERM end `Node.wait` instead of killing the process."""
    return (
        iox2.NodeBuilder.new()
        .name(iox2.NodeName.new(name))
        .config(iox2.config.default())
        .signal_handling_mode(iox2.SignalHandlingMode.HandleTerminationRequests)
        .create(iox2.ServiceType.Ipc)
    )


def verifier(robot_hash: int) -> Any:
    """The `robot_config_hash` attribute: 16 lower-case hex digits (required on open, set on
    create)."""
    return iox2.AttributeVerifier.new().require(
        iox2.AttributeKey.new("robot_config_hash"),
        iox2.AttributeValue.new(hash_hex(robot_hash)),
    )


def open_pubsub(node: Any, name: str, payload: type, q: PubSubQos, robot_hash: int) -> Any:
    """Opens or creates one publish-subscribe service."""
    return (
        node.service_builder(iox2.ServiceName.new(name))
        .publish_subscribe(payload)
        .max_publishers(q.max_publishers)
        .max_subscribers(q.max_subscribers)
        .subscriber_max_buffer_size(q.subscriber_max_buffer_size)
        .history_size(q.history_size)
        .subscriber_max_borrowed_samples(q.subscriber_max_borrowed_samples)
        .max_nodes(q.max_nodes)
        .enable_safe_overflow(q.enable_safe_overflow)
        .open_or_create_with_attributes(verifier(robot_hash))
    )


def open_event(node: Any, name: str, robot_hash: int) -> Any:
    """Opens or creates one event service. The three notifier event settings are part of
    the contract: the guard sets (and so iceoryx2 compares) all of them."""
    return (
        node.service_builder(iox2.ServiceName.new(name))
        .event()
        .max_notifiers(EVENT_MAX_NOTIFIERS)
        .max_listeners(EVENT_MAX_LISTENERS)
        .max_nodes(EVENT_MAX_NODES)
        .event_id_max_value(EVENT_ID_MAX_VALUE)
        .disable_notifier_created_event()
        .notifier_dropped_event(iox2.EventId.new(EVENT_NOTIFIER_DROPPED))
        .notifier_dead_event(iox2.EventId.new(EVENT_NOTIFIER_DEAD))
        .open_or_create_with_attributes(verifier(robot_hash))
    )


class Services:
    """The five services of one instance (opened in the same order as the Rust side)."""

    def __init__(self, node: Any, instance: str, robot_hash: int) -> None:
        n = names(instance)
        self.samples = open_pubsub(node, n["samples"], EncoderSample, SAMPLES_QOS, robot_hash)
        self.commands = open_pubsub(
            node, n["commands"], TensionCommand, COMMANDS_QOS, robot_hash
        )
        self.status = open_pubsub(node, n["status"], SupervisorStatus, STATUS_QOS, robot_hash)
        self.sample_event = open_event(node, n["sample_event"], robot_hash)
        self.command_event = open_event(node, n["command_event"], robot_hash)


_STOP = {"requested": False}


def install_stop_handlers() -> None:
    """SIGINT / SIGTERM set a flag (read by `termination_requested`) instead of killing the
    process, so the loop ends cleanly: ports and node are released, the report written."""

    def handler(signum: int, frame: Any) -> None:
        _STOP["requested"] = True

    signal.signal(signal.SIGTERM, handler)
    signal.signal(signal.SIGINT, handler)


def termination_requested(node: Any) -> bool:
    """`True` once SIGINT / SIGTERM arrived (our handler, or iceoryx2's)."""
    if _STOP["requested"]:
        return True
    try:
        node.wait(iox2.Duration.from_secs(0))
    except iox2.NodeWaitFailure:
        return True
    return False
