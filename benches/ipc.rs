//! iceoryx2 sample -> command round trip between two processes (cdpr-wire).
//!
//! The bench process plays the drive (`DriveEndpoint`): it seals an `EncoderSample`,
//! publishes it and waits for the `TensionCommand` answering that sequence number. A child
//! process (this same executable, re-run with `CDPR_IPC_BENCH_ECHO` set) plays the guard
//! (`GuardEndpoint`): it receives, validates, builds, seals and publishes the answer. Two wake
//! modes: blocking event waits on both sides (`wait`) and busy polling (`poll`). Baseline in
//! the same run: the same seal / validate work in one process without IPC. After criterion,
//! 20,000 (blocking) / 5,000 (polling) timed round trips print p50 / p99 / max.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::{Child, Command};
use std::time::{Duration, Instant};

use cdpr_wire::{
    CommandMode, DriveEndpoint, DriveState, EncoderSample, Frame, FrameHeader, FrameKind,
    GuardEndpoint, TensionCommand,
};
use criterion::Criterion;
use std::hint::black_box;

const ECHO_ENV: &str = "CDPR_IPC_BENCH_ECHO";
const MODE_ENV: &str = "CDPR_IPC_BENCH_MODE";
const HASH: u64 = 0x00c0_ffee_d00d_f00d;
const N_CABLES: usize = 8;

fn make_sample(seq: u64, session: u64) -> EncoderSample {
    let mut s = EncoderSample::ZERO;
    s.header = FrameHeader::new(
        FrameKind::EncoderSample,
        session,
        seq,
        cdpr_wire::monotonic_ns(),
        HASH,
    );
    s.n_cables = N_CABLES as u32;
    s.drive_state = DriveState::Nominal as u32;
    for i in 0..N_CABLES {
        s.angle_rad[i] = 0.1 * i as f64 + seq as f64 * 1e-6;
        s.rate_rad_s[i] = 0.01 * i as f64;
        s.tension_n[i] = f64::NAN;
        s.torque_nm[i] = 1.0 + i as f64;
    }
    s.seal();
    s
}

/// The guard's per-sample work: validate, answer, seal.
fn answer(s: &EncoderSample, session: u64, seq: u64) -> Option<TensionCommand> {
    s.validate().ok()?;
    s.check_robot(HASH, N_CABLES).ok()?;
    let mut c = TensionCommand::ZERO;
    c.header = FrameHeader::new(
        FrameKind::TensionCommand,
        session,
        seq,
        cdpr_wire::monotonic_ns(),
        HASH,
    );
    c.mode = CommandMode::Monitor as u32;
    c.n_cables = s.n_cables;
    c.answers_seq = s.header.seq;
    c.tension_n[..N_CABLES].copy_from_slice(&s.torque_nm[..N_CABLES]);
    c.torque_nm = s.torque_nm;
    c.seal();
    Some(c)
}

/// Child process: the guard side, until no sample came for 60 s or the parent is gone.
fn echo(instance: &str, poll: bool) {
    cdpr_wire::quiet_iceoryx2_logs();
    let g = GuardEndpoint::new(instance, "bench-guard", HASH).expect("guard endpoint");
    let session = cdpr_wire::new_session_id();
    let mut seq = 0;
    let mut s = EncoderSample::ZERO;
    let mut last = Instant::now();
    while last.elapsed() < Duration::from_secs(60) && std::os::unix::process::parent_id() != 1 {
        if !poll {
            let _ = g.wait_sample(Duration::from_millis(100));
        }
        while g.receive_sample(&mut s).unwrap_or(false) {
            seq += 1;
            if let Some(c) = answer(&s, session, seq) {
                let _ = g.publish_command(&c);
            }
            last = Instant::now();
        }
    }
}

struct Pair {
    drive: DriveEndpoint,
    child: Child,
    poll: bool,
    seq: u64,
    session: u64,
}

impl Pair {
    fn new(poll: bool) -> Self {
        let instance = format!("bench-ipc-{}-{}", std::process::id(), u8::from(poll));
        let drive = DriveEndpoint::new(&instance, "bench-drive", HASH).expect("drive endpoint");
        let child = Command::new(std::env::current_exe().unwrap())
            .env(ECHO_ENV, &instance)
            .env(MODE_ENV, if poll { "poll" } else { "wait" })
            .spawn()
            .unwrap();
        let mut p = Self {
            drive,
            child,
            poll,
            seq: 0,
            session: cdpr_wire::new_session_id(),
        };
        // wait until the child answers
        let end = Instant::now() + Duration::from_secs(20);
        while p.try_round_trip(Duration::from_millis(200)).is_none() {
            assert!(Instant::now() < end, "echo child did not come up");
        }
        p
    }

    fn try_round_trip(&mut self, timeout: Duration) -> Option<Duration> {
        self.seq += 1;
        let s = make_sample(self.seq, self.session);
        let mut c = TensionCommand::ZERO;
        let t0 = Instant::now();
        self.drive.publish_sample(&s).ok()?;
        loop {
            while self.drive.receive_command(&mut c).ok()? {
                if c.answers_seq == self.seq && c.validate().is_ok() {
                    return Some(t0.elapsed());
                }
            }
            if t0.elapsed() > timeout {
                return None;
            }
            if !self.poll {
                let _ = self.drive.wait_command(Duration::from_millis(10));
            }
        }
    }

    fn round_trip(&mut self) -> Duration {
        loop {
            if let Some(d) = self.try_round_trip(Duration::from_secs(1)) {
                return d;
            }
        }
    }
}

impl Drop for Pair {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn percentiles(pair: &mut Pair, label: &str, n: usize) {
    let mut v: Vec<f64> = (0..n)
        .map(|_| pair.round_trip().as_secs_f64() * 1e6)
        .collect();
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p) as usize];
    println!(
        "ipc_round_trip/{label}: n = {}, p50 = {:.1} us, p99 = {:.1} us, max = {:.1} us",
        v.len(),
        q(0.5),
        q(0.99),
        v[v.len() - 1]
    );
}

fn main() {
    if let Ok(instance) = std::env::var(ECHO_ENV) {
        echo(
            &instance,
            std::env::var(MODE_ENV).is_ok_and(|m| m == "poll"),
        );
        return;
    }
    cdpr_wire::quiet_iceoryx2_logs();
    let mut c = Criterion::default()
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1))
        .sample_size(50)
        .configure_from_args();

    let mut g = c.benchmark_group("ipc_round_trip");
    g.bench_function("baseline_in_process_seal_validate", |b| {
        let mut seq = 0;
        b.iter(|| {
            seq += 1;
            let s = make_sample(seq, 1);
            let cmd = answer(black_box(&s), 2, seq).unwrap();
            black_box(cmd.validate().is_ok())
        })
    });
    let mut wait = Pair::new(false);
    g.bench_function("two_process_blocking_wait", |b| {
        b.iter_custom(|iters| (0..iters).map(|_| wait.round_trip()).sum())
    });
    percentiles(&mut wait, "two_process_blocking_wait", 20_000);
    drop(wait);
    let mut poll = Pair::new(true);
    g.bench_function("two_process_busy_poll", |b| {
        b.iter_custom(|iters| (0..iters).map(|_| poll.round_trip()).sum())
    });
    percentiles(&mut poll, "two_process_busy_poll", 5_000);
    drop(poll);
    g.finish();
    c.final_summary();
}
