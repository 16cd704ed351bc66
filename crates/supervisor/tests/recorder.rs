//! SUP-REQ-016: logging never blocks the cycle. With a tiny queue and a burst far faster than
//! the writer, `push` returns at once and the overflow is counted as drops; the file is still a
//! finished, readable MCAP holding exactly the records that were accepted.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use supervisor::record::CycleRecord;
use supervisor::recorder::{RecorderHandle, RunMeta};
use supervisor::summary::read_log;
use supervisor::{CycleInput, CycleOutput};

#[test]
fn full_queue_drops_and_counts_instead_of_blocking() {
    let dir = std::env::temp_dir().join(format!("cdpr-guard-rec-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("burst.mcap");
    let mut rec = RecorderHandle::start(&path, 4, &RunMeta::default()).unwrap();
    let mut accepted = 0u64;
    let n = 20_000u64;
    for k in 0..n {
        let r = CycleRecord {
            now_ns: k,
            input: CycleInput::EMPTY,
            output: CycleOutput::default(),
        };
        accepted += u64::from(rec.push(&r));
    }
    let drops = rec.drops();
    assert_eq!(accepted + drops, n);
    assert!(drops > 0, "a 4-slot queue cannot absorb a 20k burst");
    let written = rec.finish().unwrap();
    assert_eq!(written, accepted);
    let log = read_log(&path).unwrap();
    assert_eq!(log.cycles.len() as u64, accepted);
    // accepted records are in order (a contiguous prefix plus counted drops, never reordered)
    assert!(log.cycles.windows(2).all(|w| w[0].0.now_ns < w[1].0.now_ns));
    std::fs::remove_dir_all(&dir).ok();
}
