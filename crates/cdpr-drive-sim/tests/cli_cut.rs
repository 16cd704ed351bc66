//! The drive binary re-targets the scenario's cut from the command line (`--cut-cable`,
//! `--cut-at-s`, issue 15: the end-to-end tests cut every cable of one rotating flight).
#![allow(clippy::unwrap_used)]

use std::process::Command;

fn scenario(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../../configs/scenarios/{name}.toml"))
}

/// A cut moved to cable 5 at 0.02 s is the one the drive injects (its truth JSON); a cable
/// index beyond the robot is a configuration error before the drive starts.
#[test]
fn cut_cable_override_is_applied_and_checked() {
    let dir = std::env::temp_dir().join(format!("cdpr-drive-sim-cli-cut-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let truth = dir.join("truth.json");
    let inst = format!("cli-cut-{}", std::process::id());
    let out = Command::new(env!("CARGO_BIN_EXE_cdpr-drive-sim"))
        .arg("--scenario")
        .arg(scenario("ipanema_2_rotate_cut"))
        .args([
            "--instance",
            &inst,
            "--duration-s",
            "0.06",
            "--cut-cable",
            "5",
        ])
        .args(["--cut-at-s", "0.02", "--truth-json"])
        .arg(&truth)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&truth).unwrap()).unwrap();
    let cuts = js["cuts"].as_array().unwrap();
    assert_eq!(cuts.len(), 1, "{js}");
    assert_eq!(cuts[0]["cable"], 5);
    assert!((cuts[0]["at_s"].as_f64().unwrap() - 0.02).abs() < 1.5e-3);
    assert_eq!(js["orientation_rad"].as_array().unwrap().len(), 3);
    let bad = Command::new(env!("CARGO_BIN_EXE_cdpr-drive-sim"))
        .arg("--scenario")
        .arg(scenario("ipanema_2_rotate_cut"))
        .args(["--instance", &inst, "--cut-cable", "8"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("faults[0].cable") && err.contains("8 >= 8"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
