//! Real-time deployment helpers: SCHED_FIFO, mlockall, CPU pinning, and SIGTERM to a child.
//!
//! These are the only `unsafe` calls of the supervisor crate (the library itself is
//! `#![forbid(unsafe_code)]`): plain libc system calls with valid arguments and no memory
//! handed to the kernel beyond stack-allocated structs. Each may fail unprivileged; failures
//! are reported, never fatal.
#![allow(unsafe_code)]

use std::fmt;

/// What the process obtained.
#[derive(Debug, Clone, Copy)]
pub struct Tuning {
    /// SCHED_FIFO priority obtained.
    pub sched_fifo: Option<i32>,
    /// mlockall(MCL_CURRENT | MCL_FUTURE) succeeded.
    pub mlockall: bool,
    /// Pinned to this CPU.
    pub cpu: Option<usize>,
}

impl fmt::Display for Tuning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "real-time: SCHED_FIFO {}, mlockall {}, CPU pinning {}",
            self.sched_fifo
                .map_or("not obtained".to_string(), |p| format!(
                    "obtained (priority {p})"
                )),
            if self.mlockall {
                "obtained"
            } else {
                "not obtained"
            },
            self.cpu.map_or("not obtained".to_string(), |c| format!(
                "obtained (CPU {c})"
            )),
        )
    }
}

/// Tries SCHED_FIFO (priority 80), mlockall and pinning to the last CPU. Opt out with
/// `CDPR_GUARD_NO_RT=1` (shared development machines).
pub fn tune() -> Tuning {
    let mut t = Tuning {
        sched_fifo: None,
        mlockall: false,
        cpu: None,
    };
    if std::env::var_os("CDPR_GUARD_NO_RT").is_some() {
        return t;
    }
    let prio = 80;
    let param = libc::sched_param {
        sched_priority: prio,
    };
    // SAFETY: `param` is a valid, initialised sched_param on the stack; pid 0 = this thread.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } == 0 {
        t.sched_fifo = Some(prio);
    }
    // SAFETY: flags are valid constants; the call takes no pointers.
    if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
        t.mlockall = true;
    }
    let n = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get);
    let cpu = n.saturating_sub(1);
    // SAFETY: `set` is a zeroed cpu_set_t on the stack, CPU_SET writes inside it, and
    // sched_setaffinity reads exactly size_of::<cpu_set_t>() bytes from it.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0 {
            t.cpu = Some(cpu);
        }
    }
    t
}

/// Sends SIGTERM to a child process (clean stop: the drive prints its ground truth).
pub fn terminate(pid: u32) {
    if let Ok(p) = libc::pid_t::try_from(pid) {
        // SAFETY: kill takes plain integers; a stale pid at worst returns ESRCH.
        unsafe {
            libc::kill(p, libc::SIGTERM);
        }
    }
}
