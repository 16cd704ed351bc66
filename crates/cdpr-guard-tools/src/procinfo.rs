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

/// The iceoryx2 objects of one process's node, attributed exactly (so other iceoryx2 users on
/// the machine do not blur the check): its node id and the ids of its ports and services, read
/// from `/tmp/iceoryx2/nodes/<node id>/` (`iox2_node.details` names the process id).
#[derive(Debug, Clone, Default, Serialize, PartialEq, Eq)]
pub struct NodeObjects {
    /// Node id.
    pub node_id: String,
    /// Port ids (`*.port_tag`).
    pub ports: Vec<String>,
    /// Service hashes (`*.service_tag`).
    pub services: Vec<String>,
}

/// The node of process `pid`, if it has one.
pub fn node_of_pid(pid: u32) -> Option<NodeObjects> {
    nodes_of_pid(pid).into_iter().next()
}

/// Every iceoryx2 node of process `pid` (a daemon feeding a recorder process has two).
pub fn nodes_of_pid(pid: u32) -> Vec<NodeObjects> {
    let want = format!("process = {pid}");
    let mut found = Vec::new();
    let Ok(dirs) = std::fs::read_dir("/tmp/iceoryx2/nodes") else {
        return found;
    };
    for d in dirs.flatten() {
        let details =
            std::fs::read_to_string(d.path().join("iox2_node.details")).unwrap_or_default();
        if !details.lines().any(|l| l.trim() == want) {
            continue;
        }
        let mut n = NodeObjects {
            node_id: d.file_name().to_string_lossy().into_owned(),
            ..NodeObjects::default()
        };
        let Ok(entries) = std::fs::read_dir(d.path()) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let id = name.trim_start_matches("iox2_");
            if let Some(p) = id.strip_suffix(".port_tag") {
                n.ports.push(p.to_string());
            } else if let Some(s) = id.strip_suffix(".service_tag") {
                n.services.push(s.to_string());
            }
        }
        found.push(n);
    }
    found
}

fn names_below(p: &Path, out: &mut Vec<String>) {
    let Ok(d) = std::fs::read_dir(p) else {
        return;
    };
    for e in d.flatten() {
        out.push(e.file_name().to_string_lossy().into_owned());
        if e.file_type().is_ok_and(|t| t.is_dir()) {
            names_below(&e.path(), out);
        }
    }
}

/// Entries of `/dev/shm` and `/tmp/iceoryx2` still carrying the node's id, one of its port
/// ids, or (with `with_services`) one of its service hashes.
pub fn leftovers(n: &NodeObjects, with_services: bool) -> Vec<String> {
    let mut names = Vec::new();
    names_below(Path::new("/dev/shm"), &mut names);
    names_below(Path::new("/tmp/iceoryx2"), &mut names);
    let mut ids: Vec<&str> = vec![n.node_id.as_str()];
    ids.extend(n.ports.iter().map(String::as_str));
    if with_services {
        ids.extend(n.services.iter().map(String::as_str));
    }
    names
        .into_iter()
        .filter(|name| ids.iter().any(|id| !id.is_empty() && name.contains(id)))
        .collect()
}
