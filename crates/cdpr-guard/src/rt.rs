//! Real-time deployment helpers: SCHED_FIFO, mlockall, CPU pinning, and signals to children.
//!
//! These are the only `unsafe` calls of the cdpr-guard crates (the `supervisor` core is
//! `#![forbid(unsafe_code)]`, every other module here is under the workspace's
//! `unsafe_code = "deny"`): plain libc system calls with valid arguments and no memory
//! handed to the kernel beyond stack-allocated structs. Each may fail unprivileged; failures
//! are reported (with the OS error), never fatal. What is reported is read back from the
//! kernel after the call (`sched_getscheduler`, `sched_getaffinity`, `VmLck` in
//! `/proc/self/status`), not assumed from the return code.
#![allow(unsafe_code)]

use std::fmt;

use crate::recorder::RunMeta;

/// Environment variable that skips the real-time set-up (shared development machines).
pub const NO_RT_ENV: &str = "CDPR_GUARD_NO_RT";

/// Environment variable choosing the CPU to pin to (default: the highest CPU this process may
/// run on, e.g. the one systemd's `CPUAffinity=` left it).
pub const CPU_ENV: &str = "CDPR_GUARD_CPU";

/// SCHED_FIFO priority requested for the loop thread.
pub const FIFO_PRIORITY: i32 = 80;

/// Outcome of one request.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Got<T> {
    /// Obtained (and confirmed by reading it back).
    Yes(T),
    /// Not obtained: the OS error or why.
    No(String),
    /// Not attempted (`CDPR_GUARD_NO_RT` set).
    Skipped,
}

impl<T: fmt::Display> fmt::Display for Got<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Got::Yes(v) => write!(f, "obtained ({v})"),
            Got::No(e) => write!(f, "not obtained ({e})"),
            Got::Skipped => write!(f, "not attempted ({NO_RT_ENV} set)"),
        }
    }
}

/// What the loop thread obtained.
#[derive(Debug, Clone)]
pub struct Tuning {
    /// SCHED_FIFO at this priority.
    pub sched_fifo: Got<String>,
    /// mlockall(MCL_CURRENT | MCL_FUTURE), with the locked size.
    pub mlockall: Got<String>,
    /// Pinned to this CPU.
    pub cpu: Got<String>,
}

impl fmt::Display for Tuning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "real-time: SCHED_FIFO {}, mlockall {}, CPU pinning {}",
            self.sched_fifo, self.mlockall, self.cpu
        )
    }
}

impl Tuning {
    /// The report as MCAP metadata (`rt_sched_fifo`, `rt_mlockall`, `rt_cpu_pinning`: `yes`
    /// / `no` / `skipped`, plus `_detail` keys and the whole line as `rt`).
    pub fn to_meta(&self) -> RunMeta {
        fn put<T: fmt::Display>(m: &mut RunMeta, key: &str, g: &Got<T>) {
            let (flag, detail) = match g {
                Got::Yes(v) => ("yes", v.to_string()),
                Got::No(e) => ("no", e.clone()),
                Got::Skipped => ("skipped", format!("{NO_RT_ENV} set")),
            };
            m.entries.insert(key.into(), flag.into());
            m.entries.insert(format!("{key}_detail"), detail);
        }
        let mut m = RunMeta::default();
        put(&mut m, "rt_sched_fifo", &self.sched_fifo);
        put(&mut m, "rt_mlockall", &self.mlockall);
        put(&mut m, "rt_cpu_pinning", &self.cpu);
        m.entries.insert("rt".into(), self.to_string());
        m
    }
}

fn os_err() -> String {
    std::io::Error::last_os_error().to_string()
}

/// `VmLck` of this process, kB (None if unreadable).
fn locked_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmLck:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Tries SCHED_FIFO ([`FIFO_PRIORITY`]), mlockall and pinning (to `CDPR_GUARD_CPU`, else the
/// highest CPU the process may use) for the calling thread. Opt out with `CDPR_GUARD_NO_RT=1`.
pub fn tune() -> Tuning {
    if std::env::var_os(NO_RT_ENV).is_some() {
        return Tuning {
            sched_fifo: Got::Skipped,
            mlockall: Got::Skipped,
            cpu: Got::Skipped,
        };
    }
    let sched_fifo = fifo(FIFO_PRIORITY);
    // SAFETY: flags are valid constants; the call takes no pointers.
    let mlockall = if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
        match locked_kb() {
            Some(kb) if kb > 0 => Got::Yes(format!("{kb} kB locked")),
            Some(_) => Got::No("VmLck reads 0 kB".into()),
            None => Got::Yes("VmLck unreadable".into()),
        }
    } else {
        Got::No(os_err())
    };
    let pinned = pin(std::env::var(CPU_ENV).ok().and_then(|v| v.parse().ok()));
    Tuning {
        sched_fifo,
        mlockall,
        cpu: pinned,
    }
}

/// SCHED_FIFO priority of the recorder's writer thread: above every ordinary process (so a
/// busy machine cannot starve the 25 ms flush), below the loop (which always preempts it).
pub const RECORDER_PRIORITY: i32 = 10;

/// The recorder thread's hook: SCHED_FIFO [`RECORDER_PRIORITY`] for the calling thread (no
/// pinning), reported as `rt_recorder_sched_fifo` (`yes` / `no` / `skipped`) and `_detail`.
pub fn recorder_thread() -> RunMeta {
    let got = if std::env::var_os(NO_RT_ENV).is_some() {
        Got::Skipped
    } else {
        fifo(RECORDER_PRIORITY)
    };
    let mut m = RunMeta::default();
    let (flag, detail) = match &got {
        Got::Yes(v) => ("yes", v.clone()),
        Got::No(e) => ("no", e.clone()),
        Got::Skipped => ("skipped", format!("{NO_RT_ENV} set")),
    };
    m.entries
        .insert("rt_recorder_sched_fifo".into(), flag.into());
    m.entries
        .insert("rt_recorder_sched_fifo_detail".into(), detail);
    m
}

fn fifo(priority: i32) -> Got<String> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: `param` is a valid, initialised sched_param on the stack; pid 0 = this thread.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } == 0 {
        // SAFETY: no arguments besides pid 0 (this thread).
        match unsafe { libc::sched_getscheduler(0) } {
            libc::SCHED_FIFO => Got::Yes(format!("priority {priority}")),
            p => Got::No(format!("policy reads back as {p}")),
        }
    } else {
        Got::No(os_err())
    }
}

/// Pins the calling thread to `want`, or to the highest CPU of its current affinity mask.
fn pin(want: Option<usize>) -> Got<String> {
    let size = std::mem::size_of::<libc::cpu_set_t>();
    let max = usize::try_from(libc::CPU_SETSIZE).unwrap_or(1024);
    // SAFETY: the cpu_set_t values are zeroed structs on the stack; CPU_SET / CPU_ISSET /
    // CPU_COUNT index below CPU_SETSIZE inside them, and sched_{get,set}affinity access exactly
    // `size` bytes of them.
    unsafe {
        let mut cur: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, size, &mut cur) != 0 {
            return Got::No(os_err());
        }
        let Some(cpu) = want.or_else(|| (0..max).rev().find(|&c| libc::CPU_ISSET(c, &cur))) else {
            return Got::No("empty affinity mask".into());
        };
        if cpu >= max {
            return Got::No(format!("CPU {cpu} out of range"));
        }
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        if libc::sched_setaffinity(0, size, &set) != 0 {
            return Got::No(format!("CPU {cpu}: {}", os_err()));
        }
        let mut back: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, size, &mut back) == 0
            && libc::CPU_ISSET(cpu, &back)
            && libc::CPU_COUNT(&back) == 1
        {
            Got::Yes(format!("CPU {cpu}"))
        } else {
            Got::No("affinity reads back differently".into())
        }
    }
}

/// The daemon's real-time hook: tunes the calling (loop) thread, prints the report line, and
/// returns it as metadata for the MCAP.
pub fn tune_and_report() -> RunMeta {
    let t = tune();
    eprintln!("cdpr-guard: {t}");
    t.to_meta()
}

fn signal(pid: u32, sig: libc::c_int) {
    if let Ok(p) = libc::pid_t::try_from(pid) {
        // SAFETY: kill takes plain integers; a stale pid at worst returns ESRCH.
        unsafe {
            libc::kill(p, sig);
        }
    }
}

/// Sends SIGTERM to a child process (clean stop: the drive prints its ground truth).
pub fn terminate(pid: u32) {
    signal(pid, libc::SIGTERM);
}

/// Sends SIGKILL to a child process (crash injection).
pub fn kill9(pid: u32) {
    signal(pid, libc::SIGKILL);
}
