//! Config mutation corpus (issue 8): every file in `configs/mutations/` breaks exactly one
//! invariant of a shipped robot description and must be rejected, without a panic, by an
//! error that names the field path given on its first line (`# expect: <path>`).
//! Plus a property test: random line- and byte-level mutations of the shipped robots never
//! make the parser panic, and whatever it accepts satisfies the documented invariants.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(clippy::needless_range_loop, clippy::float_cmp)]

use cdpr_model::{ConfigError, Robot};
use proptest::prelude::*;
use std::collections::BTreeSet;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

/// Variant name of a field-path error (the enum is `#[non_exhaustive]`).
fn variant(e: &ConfigError) -> &'static str {
    match e {
        ConfigError::MissingField { .. } => "MissingField",
        ConfigError::UnknownField { .. } => "UnknownField",
        ConfigError::WrongType { .. } => "WrongType",
        ConfigError::WrongLength { .. } => "WrongLength",
        ConfigError::NonFinite { .. } => "NonFinite",
        ConfigError::OutOfRange { .. } => "OutOfRange",
        ConfigError::TensionLimits { .. } => "TensionLimits",
        ConfigError::CoincidentAnchors { .. } => "CoincidentAnchors",
        ConfigError::UnknownMotion { .. } => "UnknownMotion",
        ConfigError::CableCount { .. } => "CableCount",
        ConfigError::InertiaNotPositiveDefinite { .. } => "InertiaNotPositiveDefinite",
        ConfigError::EmptyBox { .. } => "EmptyBox",
        ConfigError::OutsideBox { .. } => "OutsideBox",
        ConfigError::DuplicateName { .. } => "DuplicateName",
        _ => "other",
    }
}

/// Invariants every accepted robot must satisfy (configs/robots/README.md).
fn check_valid(r: &Robot) {
    assert!(r.n_cables() >= r.dof() && r.n_cables() <= cdpr_model::MAX_CABLES);
    assert!(r.mass_kg().is_finite() && r.mass_kg() > 0.0);
    assert!(r.gravity_in_world_m_s2().iter().all(|g| g.is_finite()));
    let b = r.collision_box();
    assert!(
        b.min_in_world
            .iter()
            .chain(b.max_in_world.iter())
            .all(|v| v.is_finite())
    );
    let dim = if r.motion().is_planar() { 2 } else { 3 };
    for k in 0..dim {
        assert!(b.min_in_world[k] < b.max_in_world[k], "empty box axis {k}");
    }
    for (i, c) in r.cables().iter().enumerate() {
        if let cdpr_model::CableKind::Counterweight { mass_kg } = c.kind {
            // a counterweight: both limits its constant tension m3 |g| > 0, no encoder
            let t = mass_kg * r.gravity_in_world_m_s2().norm();
            assert!(mass_kg > 0.0 && mass_kg.is_finite() && t > 0.0);
            assert!(c.tension_min_n == t && c.tension_max_n == t);
            assert!(c.encoder_counts_per_rev == 0);
        } else {
            assert!(c.tension_min_n >= 0.0 && c.tension_min_n < c.tension_max_n);
            assert!(c.tension_max_n.is_finite());
            assert!(c.drum_radius_m > 0.0 && c.drum_radius_m.is_finite());
            assert!(c.winch_inertia_kg_m2 > 0.0 && c.winch_damping_nm_s_per_rad >= 0.0);
            assert!(c.encoder_counts_per_rev >= 1);
        }
        assert!(c.anchor_in_world.iter().all(|v| v.is_finite()));
        for other in &r.cables()[..i] {
            assert!((other.anchor_in_world - c.anchor_in_world).norm() > 0.0);
        }
    }
    for sp in r.safe_points() {
        assert!(b.contains(sp.position_in_world.as_slice()));
    }
}

#[test]
fn every_mutation_is_rejected_with_its_field_path_and_no_panic() {
    let files = toml_files(&root().join("configs/mutations"));
    assert!(
        files.len() >= 100,
        "mutation corpus too small: {}",
        files.len()
    );
    let mut panics = Vec::new();
    let mut accepted = Vec::new();
    let mut wrong_path = Vec::new();
    let mut covered = BTreeSet::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let mut lines = text.lines();
        let expect = lines
            .next()
            .and_then(|l| l.strip_prefix("# expect: "))
            .unwrap_or_else(|| panic!("{}: first line must be `# expect: <path>`", f.display()))
            .trim()
            .to_owned();
        // The unmutated source robot must load: the single edit is what breaks the file.
        let src = lines
            .next()
            .and_then(|l| l.strip_prefix("# mutation of "))
            .and_then(|l| l.split(':').next())
            .unwrap_or_else(|| panic!("{}: second line must name the source robot", f.display()));
        Robot::from_toml_path(root().join(src)).unwrap_or_else(|e| panic!("source {src}: {e}"));

        match catch_unwind(AssertUnwindSafe(|| Robot::from_toml_path(f))) {
            Err(_) => panics.push(f.display().to_string()),
            Ok(Ok(_)) => accepted.push(f.display().to_string()),
            Ok(Err(e)) => {
                let shown = e.to_string();
                let path = e.field_path().unwrap_or("<none>").to_owned();
                if path != expect || !shown.contains(&expect) {
                    wrong_path.push(format!(
                        "{}: expected `{expect}`, got `{path}` ({shown})",
                        f.display()
                    ));
                }
                covered.insert(variant(&e));
            }
        }
    }
    assert!(panics.is_empty(), "{} panics: {panics:#?}", panics.len());
    assert!(
        accepted.is_empty(),
        "{} of {} accepted: {accepted:#?}",
        accepted.len(),
        files.len()
    );
    assert!(
        wrong_path.is_empty(),
        "{} wrong field paths: {wrong_path:#?}",
        wrong_path.len()
    );
    let all = [
        "MissingField",
        "UnknownField",
        "WrongType",
        "WrongLength",
        "NonFinite",
        "OutOfRange",
        "TensionLimits",
        "CoincidentAnchors",
        "UnknownMotion",
        "CableCount",
        "InertiaNotPositiveDefinite",
        "EmptyBox",
        "OutsideBox",
        "DuplicateName",
    ];
    for v in all {
        assert!(
            covered.contains(v),
            "no mutation exercises ConfigError::{v}"
        );
    }
}

const SPECIALS: &[&str] = &[
    "nan",
    "-nan",
    "inf",
    "-inf",
    "0",
    "-0.0",
    "1e308",
    "-1e308",
    "5e-324",
    "2.2e-308",
    "\"x\"",
    "[]",
    "true",
    "9223372036854775807",
    "-1",
    "[nan, inf]",
    "{}",
];

#[derive(Debug, Clone)]
enum Edit {
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    /// Replace the value after `=` on a line with one of [`SPECIALS`].
    ReplaceValue(usize, usize),
    FlipBit(usize, u8),
    InsertByte(usize, u8),
    Truncate(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        any::<usize>().prop_map(Edit::DeleteLine),
        any::<usize>().prop_map(Edit::DuplicateLine),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::SwapLines(a, b)),
        (any::<usize>(), 0..SPECIALS.len()).prop_map(|(a, b)| Edit::ReplaceValue(a, b)),
        (any::<usize>(), 0u8..8).prop_map(|(a, b)| Edit::FlipBit(a, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(a, b)| Edit::InsertByte(a, b)),
        any::<usize>().prop_map(Edit::Truncate),
    ]
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    for e in edits {
        let n = lines.len().max(1);
        match *e {
            Edit::DeleteLine(i) if !lines.is_empty() => {
                lines.remove(i % n);
            }
            Edit::DuplicateLine(i) if !lines.is_empty() => {
                let l = lines[i % n].clone();
                lines.insert(i % n, l);
            }
            Edit::SwapLines(a, b) if !lines.is_empty() => lines.swap(a % n, b % n),
            Edit::ReplaceValue(i, s) if !lines.is_empty() => {
                let l = &mut lines[i % n];
                if let Some(eq) = l.find('=') {
                    *l = format!("{}= {}", &l[..eq], SPECIALS[s]);
                }
            }
            _ => {}
        }
    }
    let mut bytes = lines.join("\n").into_bytes();
    for e in edits {
        let n = bytes.len().max(1);
        match *e {
            Edit::FlipBit(p, b) if !bytes.is_empty() => bytes[p % n] ^= 1 << b,
            Edit::InsertByte(p, v) => bytes.insert(p % (bytes.len() + 1), v),
            Edit::Truncate(p) => bytes.truncate(p % (bytes.len() + 1)),
            _ => {}
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

fn shipped() -> Vec<String> {
    toml_files(&root().join("configs/robots"))
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]
    #[test]
    fn random_mutations_never_panic(robot in 0usize..64, edits in prop::collection::vec(edit(), 1..5)) {
        let robots = shipped();
        let text = apply(&robots[robot % robots.len()], &edits);
        let result = catch_unwind(AssertUnwindSafe(|| Robot::from_toml_str(&text, "proptest")));
        prop_assert!(result.is_ok(), "parser panicked on {edits:?}");
        match result.unwrap() {
            Ok(r) => check_valid(&r),
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}
