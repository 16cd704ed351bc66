//! A wire watcher for the kill campaign: a subscriber to the daemon's status service in the
//! campaign process, remembering the stamp (`t_mono_ns`, the daemon's cycle clock) of the
//! latest status frame the daemon published. Status frame k is published in the same cycle,
//! with the same stamp, as flight-log record k, so "latest published" minus "latest recovered
//! from the file" is exactly the daemon's output that the SIGKILL took from the log. The time
//! from the last recovered record to the kill is reported beside it: on a loaded host it also
//! contains stretches where the daemon was descheduled and produced nothing to lose.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use cdpr_guard::GuardError;

use cdpr_guard::setup::err;

/// Background status subscriber (allocates; off-line tool only).
pub struct StatusWatch {
    latest_ns: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl StatusWatch {
    /// Subscribes to the status service of `instance` (robot `hash`) and starts polling.
    ///
    /// # Errors
    /// The node, service or subscriber cannot be created.
    pub fn start(instance: &str, hash: u64) -> Result<Self, GuardError> {
        let latest_ns = Arc::new(AtomicU64::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let (l2, s2) = (latest_ns.clone(), stop.clone());
        let names = cdpr_wire::ServiceNames::new(instance);
        let (tx, rx) = std::sync::mpsc::channel::<Result<(), String>>();
        let thread = std::thread::Builder::new()
            .name("campaign-status-watch".into())
            .spawn(move || {
                let setup = (|| {
                    let node =
                        cdpr_wire::create_node("campaign-watch").map_err(|e| e.to_string())?;
                    let svc = cdpr_wire::open_status_service(&node, &names, hash)
                        .map_err(|e| e.to_string())?;
                    let sub = svc
                        .subscriber_builder()
                        .create()
                        .map_err(|e| format!("{e:?}"))?;
                    Ok::<_, String>((node, svc, sub))
                })();
                let (_node, _svc, sub) = match setup {
                    Ok(v) => {
                        let _ = tx.send(Ok(()));
                        v
                    }
                    Err(e) => {
                        let _ = tx.send(Err(e));
                        return;
                    }
                };
                while !s2.load(Ordering::Relaxed) {
                    while let Ok(Some(m)) = sub.receive() {
                        let f: &cdpr_wire::SupervisorStatus = &m;
                        l2.fetch_max(f.header.t_mono_ns, Ordering::Relaxed);
                    }
                    std::thread::sleep(Duration::from_micros(500));
                }
            })
            .map_err(|e| err("spawn status watch", e))?;
        match rx.recv_timeout(Duration::from_secs(10)) {
            Ok(Ok(())) => Ok(Self {
                latest_ns,
                stop,
                thread: Some(thread),
            }),
            Ok(Err(e)) => Err(err("status watch", e)),
            Err(e) => Err(err("status watch", e)),
        }
    }

    /// Forgets what was seen (call before a new daemon starts).
    pub fn reset(&self) {
        self.latest_ns.store(0, Ordering::Relaxed);
    }

    /// Stamp of the latest status frame seen since the last reset, ns (`None`: none seen).
    pub fn latest_published_ns(&self) -> Option<u64> {
        match self.latest_ns.load(Ordering::Relaxed) {
            0 => None,
            t => Some(t),
        }
    }
}

impl Drop for StatusWatch {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
