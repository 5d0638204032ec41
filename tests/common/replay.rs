//! Fresh random cases that can be replayed (ARCHITECTURE.md, "Tests").
//!
//! - Property tests run through [`proptest_config`]: proptest draws a fresh seed each run and, on a
//!   failure, writes the failing case's seed to `proptest-regressions/<file>.txt` in the crate's
//!   folder (the root for `tests/`, `cli/` for `cli/tests/`), which every later run replays first. The
//!   `proptest!` macro sets the source file itself; a hand-built `TestRunner` has none unless it is
//!   given one, and then persists nothing (`tests/folders.rs` checks that every runner is built
//!   here).
//! - Hand-rolled generators ([`ksph::scene::SplitMix64`]) take their seeds from [`seeds`]: the
//!   failures seen before (`tests/seeds/<name>.txt`, replayed first), then `KSPH_TEST_SEED` if it
//!   is set, else a fresh seed from the clock. A [`Seed`] prints itself in assertion messages and,
//!   if the test panics while it is alive, appends itself to that file.

use proptest::test_runner::{Config, FileFailurePersistence};
use std::fmt;
use std::io::Write;
use std::path::PathBuf;

/// `cases` random cases with failure persistence on (`source_file` is the caller's `file!()`),
/// and at most `max_rejects` rejected ones (`prop_assume!`): a run in which fewer than
/// `cases / (cases + max_rejects)` of the drawn cases were checked fails ("Too many global
/// rejects") instead of passing on what it skipped.
pub fn proptest_config(source_file: &'static str, cases: u32, max_rejects: u32) -> Config {
    Config {
        cases,
        max_global_rejects: max_rejects,
        source_file: Some(source_file),
        failure_persistence: Some(Box::new(FileFailurePersistence::SourceParallel("proptest-regressions"))),
        ..Config::default()
    }
}

/// One seed of a hand-rolled random test. `Display` names it and how to replay it; dropped during
/// a panic, it appends itself to the test's regression list.
pub struct Seed {
    name: &'static str,
    pub value: u64,
}

impl fmt::Display for Seed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "seed {} (replay: KSPH_TEST_SEED={} or tests/seeds/{}.txt)",
            self.value, self.value, self.name
        )
    }
}

impl fmt::Debug for Seed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

impl Drop for Seed {
    fn drop(&mut self) {
        if std::thread::panicking() {
            let path = regression_file(self.name);
            let known = std::fs::read_to_string(&path).unwrap_or_default();
            if known
                .lines()
                .any(|l| l.split('#').next().unwrap().trim() == self.value.to_string())
            {
                eprintln!("{}: failed again with {self}", self.name);
                return;
            }
            let written = std::fs::create_dir_all(path.parent().unwrap()).and_then(|_| {
                let mut file = std::fs::OpenOptions::new().create(true).append(true).open(&path)?;
                writeln!(file, "{}", self.value)
            });
            match written {
                Ok(()) => eprintln!("{}: failed with {self}; appended to {}", self.name, path.display()),
                Err(e) => eprintln!(
                    "{}: failed with {self}; could not append to {}: {e}",
                    self.name,
                    path.display()
                ),
            }
        }
    }
}

/// `tests/seeds/<name>.txt` of the crate under test.
fn regression_file(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/seeds")
        .join(format!("{name}.txt"))
}

/// The seeds `name` runs with: the seeds it failed with before (one per line in
/// `tests/seeds/<name>.txt`, `#` comments allowed), then `KSPH_TEST_SEED` if it is set (only that,
/// to replay one run), else a fresh one from the clock.
pub fn seeds(name: &'static str) -> impl Iterator<Item = Seed> {
    let mut values = parse(
        name,
        &std::fs::read_to_string(regression_file(name)).unwrap_or_default(),
    );
    match std::env::var("KSPH_TEST_SEED") {
        Ok(v) => {
            values = vec![
                v.trim()
                    .parse()
                    .unwrap_or_else(|_| panic!("KSPH_TEST_SEED={v:?} is not a u64")),
            ]
        }
        Err(_) => {
            let nanos = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos() as u64);
            // One SplitMix64 step, so that runs a nanosecond apart differ in every bit.
            let mut z = nanos.wrapping_add(0x9e37_79b9_7f4a_7c15);
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            values.push(z ^ (z >> 31));
        }
    }
    // Plain numbers until each is handed out: only the seed being run is recorded on a panic.
    values.into_iter().map(move |value| Seed { name, value })
}

/// The seeds listed in a regression file's text.
fn parse(name: &str, text: &str) -> Vec<u64> {
    text.lines()
        .map(|l| l.split('#').next().unwrap().trim())
        .filter(|l| !l.is_empty())
        .map(|l| {
            l.parse()
                .unwrap_or_else(|_| panic!("tests/seeds/{name}.txt: {l:?} is not a u64"))
        })
        .collect()
}
