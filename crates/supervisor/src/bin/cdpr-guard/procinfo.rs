//! Process resources read from `/proc` and the iceoryx2 shared-memory footprint (soak and
//! kill-campaign reports). Off the real-time path (allocates, reads files).

use std::path::Path;

use serde::Serialize;

/// Resources of one process at one moment.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq, Eq)]
pub struct ProcResources {
    /// Resident set size, kB (`VmRSS`).
    pub rss_kb: u64,
    /// Open file descriptors (entries of `/proc/<pid>/fd`).
    pub open_fds: u64,
    /// Threads.
    pub threads: u64,
}

fn status_field(text: &str, key: &str) -> u64 {
    text.lines()
        .find(|l| l.starts_with(key))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

fn count_dir(p: &Path) -> u64 {
    std::fs::read_dir(p).map_or(0, |d| d.count() as u64)
}

/// Resources of process `pid` ("self" for this one); zeros when it is gone.
pub fn resources(pid: &str) -> ProcResources {
    let base = Path::new("/proc").join(pid);
    let status = std::fs::read_to_string(base.join("status")).unwrap_or_default();
    ProcResources {
        rss_kb: status_field(&status, "VmRSS:"),
        open_fds: count_dir(&base.join("fd")),
        threads: status_field(&status, "Threads:"),
    }
}

/// iceoryx2 objects on the machine: shared-memory segments and the node / service files.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq, Eq)]
pub struct ShmFootprint {
    /// Entries of `/dev/shm` named `iox2_*`.
    pub dev_shm_iox2: u64,
    /// Files below `/tmp/iceoryx2` (node and service static configs, monitor tokens).
    pub iceoryx2_files: u64,
}

fn count_files(p: &Path) -> u64 {
    let Ok(d) = std::fs::read_dir(p) else {
        return 0;
    };
    d.flatten()
        .map(|e| match e.file_type() {
            Ok(t) if t.is_dir() => count_files(&e.path()),
            _ => 1,
        })
        .sum()
}

/// Counts the iceoryx2 objects now.
pub fn shm_footprint() -> ShmFootprint {
    let dev_shm_iox2 = std::fs::read_dir("/dev/shm").map_or(0, |d| {
        d.flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with("iox2_"))
            .count() as u64
    });
    ShmFootprint {
        dev_shm_iox2,
        iceoryx2_files: count_files(Path::new("/tmp/iceoryx2")),
    }
}

/// Cleans up the resources of dead iceoryx2 nodes (what the next daemon does when it starts),
/// returning how many were released.
pub fn cleanup_dead_nodes() -> u64 {
    match cdpr_wire::create_node("cdpr-guard-probe") {
        Ok(node) => node.try_cleanup_dead_nodes().cleanups,
        Err(_) => 0,
    }
}
