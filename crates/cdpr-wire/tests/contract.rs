//! The service rules of `docs/ipc.md` ("What opens and what fails"), checked against
//! iceoryx2 0.10 itself: one side creates a service with the guard's helpers (or with raw
//! iceoryx2 builders, as a drive in another language would), the other opens it with one
//! setting changed, and the outcome is the one the page states.
//!
//! Each test uses its own instance name, so the tests run in parallel without sharing a
//! service.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // test code

use cdpr_wire::{
    EVENT_NOTIFIER_DEAD, EVENT_NOTIFIER_DROPPED, EncoderSample, GuardEndpoint, IpcError, Qos,
    ServiceNames, SupervisorStatus, TensionCommand, create_node, open_command_service,
    open_sample_event, open_sample_service,
};
use iceoryx2::prelude::*;
use iceoryx2::service::attribute::{AttributeKey, AttributeValue};
use iceoryx2::service::builder::event::{EventOpenError, EventOpenOrCreateError};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;

const HASH: u64 = 0x9530_5152_db29_d3c5;

fn instance(tag: &str) -> String {
    format!("contract-{}-{tag}", std::process::id())
}

fn attrs(text: Option<&str>) -> AttributeVerifier {
    match text {
        None => AttributeVerifier::new(),
        Some(t) => AttributeVerifier::new()
            .require(
                &AttributeKey::try_from("robot_config_hash").unwrap(),
                &AttributeValue::try_from(t).unwrap(),
            )
            .unwrap(),
    }
}

/// Settings a raw event builder applies; `None` fields are not set at all (so iceoryx2
/// neither applies nor checks them).
#[derive(Clone, Copy, Default)]
struct Ev {
    notifiers: Option<usize>,
    listeners: Option<usize>,
    nodes: Option<usize>,
    max_id: Option<usize>,
    /// `Some(None)`: `disable_notifier_created_event()`.
    created: Option<Option<usize>>,
    dropped: Option<Option<usize>>,
    dead: Option<Option<usize>>,
}

/// The event settings of the page (what the guard sets).
const DOC_EVENT: Ev = Ev {
    notifiers: Some(2),
    listeners: Some(4),
    nodes: Some(10),
    max_id: Some(3),
    created: Some(None),
    dropped: Some(Some(2)),
    dead: Some(Some(3)),
};

/// What the page listed before issue 17: the counts only.
const OLD_PAGE_EVENT: Ev = Ev {
    notifiers: Some(2),
    listeners: Some(4),
    nodes: Some(10),
    max_id: Some(3),
    created: None,
    dropped: None,
    dead: None,
};

fn raw_event(
    node: &Node<ipc::Service>,
    name: &str,
    ev: Ev,
    hash_text: Option<&str>,
) -> Result<EventFactory<ipc::Service>, EventOpenOrCreateError> {
    let mut b = node
        .service_builder(&ServiceName::new(name).unwrap())
        .event();
    if let Some(v) = ev.notifiers {
        b = b.max_notifiers(v);
    }
    if let Some(v) = ev.listeners {
        b = b.max_listeners(v);
    }
    if let Some(v) = ev.nodes {
        b = b.max_nodes(v);
    }
    if let Some(v) = ev.max_id {
        b = b.event_id_max_value(v);
    }
    b = match ev.created {
        None => b,
        Some(None) => b.disable_notifier_created_event(),
        Some(Some(id)) => b.notifier_created_event(EventId::new(id)),
    };
    b = match ev.dropped {
        None => b,
        Some(None) => b.disable_notifier_dropped_event(),
        Some(Some(id)) => b.notifier_dropped_event(EventId::new(id)),
    };
    b = match ev.dead {
        None => b,
        Some(None) => b.disable_notifier_dead_event(),
        Some(Some(id)) => b.notifier_dead_event(EventId::new(id)),
    };
    b.open_or_create_with_attributes(&attrs(hash_text))
}

/// Publish-subscribe settings of a raw builder (all set).
#[derive(Clone, Copy)]
struct Ps {
    publishers: usize,
    subscribers: usize,
    buffer: usize,
    history: usize,
    borrowed: usize,
    nodes: usize,
    safe_overflow: bool,
}

impl From<Qos> for Ps {
    fn from(q: Qos) -> Self {
        Self {
            publishers: q.max_publishers,
            subscribers: q.max_subscribers,
            buffer: q.subscriber_max_buffer_size,
            history: q.history_size,
            borrowed: q.subscriber_max_borrowed_samples,
            nodes: q.max_nodes,
            safe_overflow: q.safe_overflow,
        }
    }
}

macro_rules! raw_pubsub {
    ($node:expr, $name:expr, $ty:ty, $ps:expr, $hash:expr) => {{
        let p: Ps = $ps;
        $node
            .service_builder(&ServiceName::new($name).unwrap())
            .publish_subscribe::<$ty>()
            .max_publishers(p.publishers)
            .max_subscribers(p.subscribers)
            .subscriber_max_buffer_size(p.buffer)
            .history_size(p.history)
            .subscriber_max_borrowed_samples(p.borrowed)
            .max_nodes(p.nodes)
            .enable_safe_overflow(p.safe_overflow)
            .open_or_create_with_attributes(&attrs($hash))
    }};
}

fn event_open_error(
    r: &Result<EventFactory<ipc::Service>, EventOpenOrCreateError>,
) -> EventOpenError {
    match r {
        Err(EventOpenOrCreateError::EventOpenError(e)) => *e,
        Err(e) => panic!("expected an open error, got {e:?}"),
        Ok(_) => panic!("expected an open error, the service opened"),
    }
}

fn guard_event_error(r: &Result<cdpr_wire::EventService, IpcError>) -> EventOpenError {
    match r {
        Err(IpcError::OpenEvent {
            source: EventOpenOrCreateError::EventOpenError(e),
            ..
        }) => *e,
        Err(e) => panic!("expected an event open error, got {e:?}"),
        Ok(_) => panic!("expected an event open error, the service opened"),
    }
}

#[test]
fn drive_first_with_the_old_page_settings_breaks_the_guard_and_the_new_page_does_not() {
    let names = ServiceNames::new(&instance("old-page"));
    let drive = create_node("contract-drive").unwrap();
    let guard = create_node("contract-guard").unwrap();
    let hex = format!("{HASH:016x}");
    // the drive creates the sample event the way the old page described it
    let _ev = raw_event(&drive, &names.sample_event, OLD_PAGE_EVENT, Some(&hex)).unwrap();
    let e = guard_event_error(&open_sample_event(&guard, &names, HASH));
    assert_eq!(e, EventOpenError::IncompatibleNotifierDroppedEvent);

    // the same drive following the new page: every service created by the drive, then the
    // real guard endpoint opens all five and creates its ports
    let names = ServiceNames::new(&instance("new-page"));
    let q = |q: Qos| Ps::from(q);
    let _s = raw_pubsub!(
        drive,
        &names.samples,
        EncoderSample,
        q(Qos::SAMPLES),
        Some(&hex)
    )
    .unwrap();
    let _c = raw_pubsub!(
        drive,
        &names.commands,
        TensionCommand,
        q(Qos::COMMANDS),
        Some(&hex)
    )
    .unwrap();
    let _t = raw_pubsub!(
        drive,
        &names.status,
        SupervisorStatus,
        q(Qos::STATUS),
        Some(&hex)
    )
    .unwrap();
    let _e1 = raw_event(&drive, &names.sample_event, DOC_EVENT, Some(&hex)).unwrap();
    let _e2 = raw_event(&drive, &names.command_event, DOC_EVENT, Some(&hex)).unwrap();
    let ep = GuardEndpoint::new(&instance("new-page"), "contract-guard-ep", HASH);
    assert!(ep.is_ok(), "guard after a new-page drive: {:?}", ep.err());
}

#[test]
fn event_counts_open_when_smaller_or_equal_and_fail_when_larger() {
    let names = ServiceNames::new(&instance("event-counts"));
    let guard = create_node("contract-guard").unwrap();
    let other = create_node("contract-other").unwrap();
    let _created = open_sample_event(&guard, &names, HASH).unwrap();
    let hex = format!("{HASH:016x}");
    let name = &names.sample_event;
    assert!(
        raw_event(&other, name, DOC_EVENT, Some(&hex)).is_ok(),
        "equal settings"
    );
    type Case = (fn(&mut Ev, isize), EventOpenError);
    let cases: [Case; 4] = [
        (
            |e, d| e.notifiers = Some((2 + d) as usize),
            EventOpenError::DoesNotSupportRequestedAmountOfNotifiers,
        ),
        (
            |e, d| e.listeners = Some((4 + d) as usize),
            EventOpenError::DoesNotSupportRequestedAmountOfListeners,
        ),
        (
            |e, d| e.nodes = Some((10 + d) as usize),
            EventOpenError::DoesNotSupportRequestedAmountOfNodes,
        ),
        (
            |e, d| e.max_id = Some((3 + d) as usize),
            EventOpenError::DoesNotSupportRequestedMaxEventId,
        ),
    ];
    for (set, err) in cases {
        let mut smaller = DOC_EVENT;
        set(&mut smaller, -1);
        assert!(
            raw_event(&other, name, smaller, Some(&hex)).is_ok(),
            "{err:?}: smaller opens"
        );
        let mut larger = DOC_EVENT;
        set(&mut larger, 1);
        assert_eq!(
            event_open_error(&raw_event(&other, name, larger, Some(&hex))),
            err
        );
    }
}

#[test]
fn event_ids_must_be_equal_when_set_and_are_not_checked_when_not_set() {
    let names = ServiceNames::new(&instance("event-ids"));
    let guard = create_node("contract-guard").unwrap();
    let other = create_node("contract-other").unwrap();
    let _created = open_sample_event(&guard, &names, HASH).unwrap();
    let hex = format!("{HASH:016x}");
    let name = &names.sample_event;
    let with = |f: fn(&mut Ev)| {
        let mut e = DOC_EVENT;
        f(&mut e);
        raw_event(&other, name, e, Some(&hex))
    };
    assert_eq!(
        event_open_error(&with(|e| e.created = Some(Some(1)))),
        EventOpenError::IncompatibleNotifierCreatedEvent
    );
    assert_eq!(
        event_open_error(&with(|e| e.dropped = Some(Some(EVENT_NOTIFIER_DEAD)))),
        EventOpenError::IncompatibleNotifierDroppedEvent
    );
    assert_eq!(
        event_open_error(&with(|e| e.dropped = Some(None))),
        EventOpenError::IncompatibleNotifierDroppedEvent
    );
    assert_eq!(
        event_open_error(&with(|e| e.dead = Some(Some(EVENT_NOTIFIER_DROPPED)))),
        EventOpenError::IncompatibleNotifierDeadEvent
    );
    // an opener that sets none of the three (nor any count) is not checked against them
    assert!(raw_event(&other, name, Ev::default(), Some(&hex)).is_ok());
}

#[test]
fn pubsub_settings_open_when_smaller_fail_when_larger_and_overflow_must_match() {
    let names = ServiceNames::new(&instance("pubsub"));
    let guard = create_node("contract-guard").unwrap();
    let other = create_node("contract-other").unwrap();
    let _created = open_sample_service(&guard, &names, HASH).unwrap();
    let hex = format!("{HASH:016x}");
    let doc = Ps::from(Qos::SAMPLES);
    let open = |p: Ps| raw_pubsub!(other, &names.samples, EncoderSample, p, Some(&hex));
    let err = |p: Ps| match open(p) {
        Err(PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(e)) => e,
        Err(e) => panic!("expected an open error, got {e:?}"),
        Ok(_) => panic!("expected an open error, the service opened"),
    };
    assert!(open(doc).is_ok());
    type Case = (fn(&mut Ps, usize), PublishSubscribeOpenError);
    let cases: [Case; 6] = [
        (
            |p, v| p.publishers = v,
            PublishSubscribeOpenError::DoesNotSupportRequestedAmountOfPublishers,
        ),
        (
            |p, v| p.subscribers = v,
            PublishSubscribeOpenError::DoesNotSupportRequestedAmountOfSubscribers,
        ),
        (
            |p, v| p.buffer = v,
            PublishSubscribeOpenError::DoesNotSupportRequestedMinBufferSize,
        ),
        (
            |p, v| p.history = v,
            PublishSubscribeOpenError::DoesNotSupportRequestedMinHistorySize,
        ),
        (
            |p, v| p.borrowed = v,
            PublishSubscribeOpenError::DoesNotSupportRequestedMinSubscriberBorrowedSamples,
        ),
        (
            |p, v| p.nodes = v,
            PublishSubscribeOpenError::DoesNotSupportRequestedAmountOfNodes,
        ),
    ];
    let doc_values = [
        doc.publishers,
        doc.subscribers,
        doc.buffer,
        doc.history,
        doc.borrowed,
        doc.nodes,
    ];
    for ((set, e), v) in cases.into_iter().zip(doc_values) {
        let mut larger = doc;
        set(&mut larger, v + 1);
        assert_eq!(err(larger), e);
        if v > 1 {
            // (iceoryx2 raises 0 to 1 for counts and sizes, history 0 stays 0)
            let mut smaller = doc;
            set(&mut smaller, v - 1);
            assert!(open(smaller).is_ok(), "{e:?}: smaller opens");
        }
    }
    let mut no_overflow = doc;
    no_overflow.safe_overflow = false;
    assert_eq!(
        err(no_overflow),
        PublishSubscribeOpenError::IncompatibleOverflowBehavior
    );
    // another payload type of the same size and alignment: the type name differs
    let other_type = other
        .service_builder(&ServiceName::new(&names.samples).unwrap())
        .publish_subscribe::<[u64; 55]>()
        .open_or_create_with_attributes(&attrs(Some(&hex)));
    assert!(matches!(
        other_type,
        Err(
            PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                PublishSubscribeOpenError::IncompatibleTypes
            )
        )
    ));
}

#[test]
fn the_hash_attribute_is_lower_case_and_checked_only_by_the_side_that_requires_it() {
    let names = ServiceNames::new(&instance("attr"));
    let guard = create_node("contract-guard").unwrap();
    let other = create_node("contract-other").unwrap();
    let _created = open_command_service(&guard, &names, HASH).unwrap();
    let doc = Ps::from(Qos::COMMANDS);
    let upper = format!("{HASH:016X}");
    let r = raw_pubsub!(other, &names.commands, TensionCommand, doc, Some(&upper));
    assert!(matches!(
        r,
        Err(
            PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                PublishSubscribeOpenError::IncompatibleAttributes
            )
        )
    ));
    // an opener that requires nothing opens the guard's service (the check is not mutual)
    assert!(raw_pubsub!(other, &names.commands, TensionCommand, doc, None).is_ok());

    // a service created without the attribute (a drive first that sets none) is refused by
    // the guard
    let names = ServiceNames::new(&instance("attr-missing"));
    let _bare = raw_pubsub!(
        other,
        &names.samples,
        EncoderSample,
        Ps::from(Qos::SAMPLES),
        None
    )
    .unwrap();
    let r = open_sample_service(&guard, &names, HASH);
    assert!(matches!(
        r,
        Err(IpcError::OpenPubSub {
            source: PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                PublishSubscribeOpenError::IncompatibleAttributes
            ),
            ..
        })
    ));
}

#[test]
fn the_creators_single_publisher_limit_holds_for_every_opener() {
    // a drive that opens the command service (created by the guard) cannot add a publisher
    let names = ServiceNames::new(&instance("one-commander"));
    let guard = GuardEndpoint::new(&instance("one-commander"), "contract-guard", HASH).unwrap();
    let other = create_node("contract-other").unwrap();
    let svc = raw_pubsub!(
        other,
        &names.commands,
        TensionCommand,
        Ps::from(Qos::COMMANDS),
        Some(&format!("{HASH:016x}"))
    )
    .unwrap();
    assert!(svc.publisher_builder().create().is_err());
    drop(guard);
}
