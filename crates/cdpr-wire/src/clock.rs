//! Monotonic timestamps and session ids for frame headers.

use iceoryx2_bb_posix::clock::{ClockType, Time};

/// `CLOCK_MONOTONIC` now, in ns (the `t_mono_ns` of a header). Comparable between processes
/// on one machine. Returns 0 if the clock cannot be read (never seen on Linux).
///
/// Does not allocate or block (one `clock_gettime` call).
pub fn monotonic_ns() -> u64 {
    match Time::now_with_clock(ClockType::Monotonic) {
        Ok(t) => t
            .seconds()
            .saturating_mul(1_000_000_000)
            .saturating_add(u64::from(t.nanoseconds())),
        Err(_) => 0,
    }
}

/// A fresh random session id (never 0), drawn once per process start.
///
/// Uses the OS random source; if that fails, mixes the monotonic clock and the process id
/// (still distinct across restarts, just not unpredictable).
pub fn new_session_id() -> u64 {
    let raw = getrandom::u64().unwrap_or_else(|_| {
        let t = monotonic_ns();
        let pid = u64::from(std::process::id());
        // splitmix64 finaliser over (time, pid)
        let mut z = t ^ pid.rotate_left(32) ^ 0x9E37_79B9_7F4A_7C15;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    });
    if raw == 0 { 1 } else { raw }
}
