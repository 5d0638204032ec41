//! Fresh random cases that can be replayed (tests/common/replay.rs, ARCHITECTURE.md "Tests"):
//! every property test persists its failures, and a seeded test's failing seed is recorded.

use crate::common::replay;
use std::path::Path;

/// The test sources of both crates, with their paths.
fn sources() -> Vec<(String, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = vec![];
    for dir in ["tests", "tests/common", "cli/tests"] {
        for entry in std::fs::read_dir(root.join(dir)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "rs") {
                out.push((path.display().to_string(), std::fs::read_to_string(&path).unwrap()));
            }
        }
    }
    assert!(out.len() > 30, "{} test files found", out.len());
    out
}

/// proptest persists a failing case's seed only when its configuration names the source file: the
/// `proptest!` macro does so itself, a hand-built `TestRunner` does not. Every runner and every
/// `proptest!` block is therefore configured by `replay::proptest_config(file!(), …)`, and nothing
/// turns persistence off.
#[test]
fn every_property_test_persists_its_failures() {
    let mut runners = 0;
    for (path, text) in sources() {
        if path.ends_with("replay.rs") {
            continue;
        }
        for opening in ["TestRunner::new(", "#![proptest_config("] {
            for (at, _) in text.match_indices(opening) {
                let rest = text[at + opening.len()..].trim_start();
                let rest = rest.strip_prefix("crate::common::").unwrap_or(rest);
                assert!(
                    rest.starts_with("replay::proptest_config(file!(),"),
                    "{path}: `{opening}` at byte {at} is not configured by replay::proptest_config(file!(), …): {}",
                    &rest[..rest.len().min(60)]
                );
                runners += 1;
            }
        }
        assert!(
            !text.contains("failure_persistence: None"),
            "{path} turns failure persistence off"
        );
    }
    assert!(runners >= 10, "only {runners} property tests found");
}

/// A seed that is alive when its test panics appends itself to the test's regression list (once),
/// and the next run replays the list before its fresh seed.
#[test]
fn a_failing_seed_is_recorded_and_replayed_first() {
    let name = "replay_self_test";
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/seeds/{name}.txt"));
    let _ = std::fs::remove_file(&file);
    if std::env::var("KSPH_TEST_SEED").is_ok() {
        return; // one replayed seed only: nothing fresh to record here
    }
    let first: Vec<u64> = replay::seeds(name).map(|s| s.value).collect();
    assert_eq!(first.len(), 1, "no regression list yet: one fresh seed");
    for _ in 0..2 {
        let result = std::panic::catch_unwind(|| {
            let seed = replay::seeds(name).last().unwrap();
            panic!("planted failure with {seed}");
        });
        assert!(result.is_err());
    }
    let listed = std::fs::read_to_string(&file).unwrap_or_default();
    let _ = std::fs::remove_file(&file);
    let values: Vec<u64> = listed.lines().map(|l| l.trim().parse().unwrap()).collect();
    assert_eq!(values.len(), 2, "two different fresh seeds failed: {listed:?}");
    std::fs::write(&file, format!("# a comment\n{}\n", values[0])).unwrap();
    let replayed: Vec<u64> = replay::seeds(name).map(|s| s.value).collect();
    let _ = std::fs::remove_file(&file);
    assert_eq!(replayed.len(), 2);
    assert_eq!(replayed[0], values[0], "the listed seed runs first");
}
