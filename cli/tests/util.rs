//! The one way the tests run `ksph`: the built binary, in a fresh temporary folder per test,
//! with a check that it never panicked (ripgrep's `tests/util.rs` habit).

use std::path::PathBuf;
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A fresh folder under the system's temporary directory, removed when dropped.
pub struct Dir(pub PathBuf);

impl Dir {
    pub fn new(name: &str) -> Dir {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!("ksph-cli-{}-{n}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path).unwrap();
        Dir(path)
    }

    /// Writes `contents` to `name` and returns its path as a string (the form messages use).
    pub fn write(&self, name: &str, contents: impl AsRef<[u8]>) -> String {
        let path = self.0.join(name);
        std::fs::write(&path, contents).unwrap();
        path.to_str().unwrap().to_string()
    }

    pub fn path(&self, name: &str) -> String {
        self.0.join(name).to_str().unwrap().to_string()
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// What a `ksph` process returned.
pub struct Run {
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

/// Runs the `ksph` binary; fails the test if it panicked.
pub fn ksph(args: &[&str]) -> Run {
    let out = Command::new(env!("CARGO_BIN_EXE_ksph"))
        .args(args)
        .stdin(std::process::Stdio::null())
        .output()
        .expect("the ksph binary runs");
    let run = Run {
        code: out.status.code(),
        stdout: String::from_utf8(out.stdout).expect("stdout is UTF-8"),
        stderr: String::from_utf8(out.stderr).expect("stderr is UTF-8"),
    };
    assert!(
        !run.stderr.contains("panicked"),
        "ksph panicked on {args:?}:\n{}",
        run.stderr
    );
    without_reference_note(run)
}

/// The note `ksph approx` prints when a pair is not generated in this build: `(d, k)` and the
/// line, if `stderr` has one.
pub fn reference_note(stderr: &str) -> Option<((usize, u32), &str)> {
    let line = stderr.lines().find(|l| l.starts_with("note: (d="))?;
    let rest = line.strip_prefix("note: (d=")?;
    let (d, rest) = rest.split_once(", k=")?;
    let (k, rest) = rest.split_once(')')?;
    assert_eq!(
        rest, " is not generated in this build; using the reference path (slower)",
        "{line}"
    );
    Some(((d.parse().ok()?, k.parse().ok()?), line))
}

/// Removes the reference-path note, after checking that its pair is indeed not generated, so
/// that the tests' expectations about stderr hold whichever pairs the build generates (with the
/// default features no test here meets the note but `reference_path_note_once`).
pub fn without_reference_note(mut run: Run) -> Run {
    if let Some(((d, k), line)) = reference_note(&run.stderr) {
        assert!(!ksph::is_generated(d, k), "note for a generated pair: {line}");
        let line = format!("{line}\n");
        assert_eq!(run.stderr.matches(&line).count(), 1, "the note once:\n{}", run.stderr);
        run.stderr = run.stderr.replacen(&line, "", 1);
    }
    run
}

/// Bad input: exit status 2, nothing on stdout, one line `ksph: error: …` containing every needle.
#[track_caller]
pub fn assert_rejected(run: &Run, needles: &[&str]) {
    assert_eq!(run.code, Some(2), "exit status; stderr:\n{}", run.stderr);
    assert!(run.stdout.is_empty(), "stdout should be empty:\n{}", run.stdout);
    let lines: Vec<&str> = run.stderr.lines().collect();
    assert_eq!(lines.len(), 1, "exactly one line on stderr:\n{}", run.stderr);
    assert!(lines[0].starts_with("ksph: error: "), "{}", lines[0]);
    for needle in needles {
        assert!(lines[0].contains(needle), "{needle:?} missing from: {}", lines[0]);
    }
}
