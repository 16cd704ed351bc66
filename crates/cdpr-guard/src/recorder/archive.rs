//! Keeping the previous run's flight log when a daemon starts on the same path.
//!
//! A daemon restarted by its supervisor (`Restart=on-failure` in the shipped systemd unit) is
//! started with the same `--mcap` path, and the log of the run that just failed is the one an
//! investigation needs. Before a new recording starts, [`archive_previous_run`] moves every
//! segment of the run found at that path ([`super::segments::run_segments`]: the first file
//! and its chained `<stem>.<k:04>.mcap` segments) into a new folder
//! `<stem>.prev-<mtime_unix_s>[-<n>]` beside it, keeping the file names, so the archived run
//! still reads, checks and replays as a chain from its first file. Nothing is deleted. Off the
//! real-time path (allocates, renames files).

use std::path::{Path, PathBuf};

use crate::error::GuardError;

fn io(action: &'static str, path: &Path, source: std::io::Error) -> GuardError {
    GuardError::Io {
        action,
        path: path.display().to_string(),
        source,
    }
}

/// Moves the run whose first segment is `first` (if the file exists) into a fresh folder beside
/// it and returns that folder; `Ok(None)` when there is no previous run. Segment files that
/// belong to an older run (not chained to `first`) are left where they are: the new run's
/// readers do not follow them either.
///
/// # Errors
/// The previous files cannot be listed, the folder cannot be created, or a file cannot be
/// moved (e.g. another filesystem): the caller should not start recording over them.
pub fn archive_previous_run(first: &Path) -> Result<Option<PathBuf>, GuardError> {
    if !first.exists() {
        return Ok(None);
    }
    let files = super::segments::run_segments(first)?;
    let mtime_s = std::fs::metadata(first)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
        .map_or(0, |d| d.as_secs());
    let stem = first
        .file_stem()
        .map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned());
    let parent = first.parent().unwrap_or_else(|| Path::new("."));
    let mut dir = parent.join(format!("{stem}.prev-{mtime_s}"));
    let mut n = 1u32;
    while dir.exists() {
        dir = parent.join(format!("{stem}.prev-{mtime_s}-{n}"));
        n += 1;
    }
    std::fs::create_dir(&dir).map_err(|e| io("create", &dir, e))?;
    for f in &files {
        let to = dir.join(f.file_name().unwrap_or_default());
        std::fs::rename(f, &to).map_err(|e| io("rename", f, e))?;
    }
    Ok(Some(dir))
}
