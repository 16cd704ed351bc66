//! Repository-level tests (filled as crates land).
#[test]
fn workspace_crates_link() {
    // Replaced by real cross-crate tests as the crates land.
    assert_eq!(2 + 2, 4);
}
