//! The cdpr-guard adapters around the pure `supervisor` core: the wire adapter between the
//! core's types and the `cdpr-wire` frames ([`wire`]), the iceoryx2 daemon at 1 kHz beside a
//! drive process ([`daemon`]), the MCAP flight recorder ([`record`], [`recorder`]), the run
//! summary ([`summary`]) and deterministic replay ([`replay`]) of a flight log; plus what the
//! `cdpr-guard` commands (pose, run, record, demo, inspect) and the `cdpr-guard-tools`
//! campaigns share: the drive child process ([`drive`]), the real-time set-up ([`rt`]) and
//! the daemon's start-up ([`setup`]).
//!
//! `unsafe` is denied (workspace lint); the only exception is [`rt`] (plain libc calls:
//! SCHED_FIFO, mlockall, CPU pinning, signals to children), which documents each call.
// Per-cable loops index several fixed-capacity arrays by the same cable index; iterator
// chains over 3-4 zipped arrays would obscure the equations.
#![allow(clippy::needless_range_loop)]

// The wire frames' per-cable capacity is the kernel's: `cdpr-wire` is dependency-free (a drive
// links it alone), so the two constants are tied here, where both crates meet, at compile time.
const _: () = assert!(cdpr_wire::MAX_CABLES == cdpr_model::MAX_CABLES);

pub mod daemon;
pub mod drive;
pub mod error;
pub mod log;
pub mod record;
pub mod recorder;
pub mod replay;
pub mod rt;
pub mod setup;
pub mod summary;
pub mod wire;

pub use error::GuardError;
