//! The one way the tests run `ksph`: the built binary, in a fresh temporary folder per test,
//! with a check that it never panicked (ripgrep's `tests/util.rs` habit); and what more than one
//! subcommand's tests need around it: CSV written and read back, and the brute-force
//! neighbourhood of a target for the numerical bounds.

use ksph::neighbourhood::Neighbourhood;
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

/// HDF5 files the tests open themselves, always without HDF5's file lock. Why: the lock is an
/// `flock` on a descriptor that HDF5 opens without close-on-exec, so a `ksph` child spawned by a
/// parallel test while this one holds a file inherits the descriptor, and the lock with it, for
/// as long as the child runs; this test's next open of that file then fails with EAGAIN ("unable
/// to lock file, errno = 11", seen in CI). Descriptors without a lock pass nothing on.
#[cfg(feature = "hdf5")]
pub mod h5 {
    use hdf5::File;

    fn unlocked() -> hdf5::FileBuilder {
        let mut builder = File::with_options();
        builder.with_fapl(|p| p.file_locking(false));
        builder
    }

    /// Opens `path` read-only.
    pub fn open(path: impl AsRef<std::path::Path>) -> File {
        unlocked().open(path).unwrap()
    }

    /// Opens `path` read-write.
    pub fn open_rw(path: impl AsRef<std::path::Path>) -> File {
        unlocked().open_rw(path).unwrap()
    }

    /// Creates (or truncates) `path`.
    pub fn create(path: impl AsRef<std::path::Path>) -> File {
        unlocked().create(path).unwrap()
    }
}

/// What a `ksph` process returned.
pub struct Run {
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

/// Runs the `ksph` binary; fails the test if it panicked. The reference-path note is removed
/// (see [`without_reference_note`]); [`Ksph`] keeps it.
pub fn ksph(args: &[&str]) -> Run {
    Ksph::new(args).run()
}

/// A `ksph` run with more control than [`ksph`] gives: the one place the binary is spawned.
/// (Stdin is always empty; a test that needs input or environment would add it here.)
pub struct Ksph {
    args: Vec<String>,
    keep_reference_note: bool,
}

impl Ksph {
    pub fn new(args: &[&str]) -> Ksph {
        Ksph {
            args: args.iter().map(|a| a.to_string()).collect(),
            keep_reference_note: false,
        }
    }

    /// Leaves the reference-path note on stderr, for the test of the note itself.
    pub fn keep_reference_note(mut self) -> Ksph {
        self.keep_reference_note = true;
        self
    }

    pub fn run(self) -> Run {
        let out = Command::new(env!("CARGO_BIN_EXE_ksph"))
            .args(&self.args)
            // A child spawned while another test thread holds an HDF5 file open inherits that
            // file's descriptor and its lock (HDF5 opens without close-on-exec), and a ksph run
            // on that file would then find it locked: the tests' children do not lock.
            .env("HDF5_USE_FILE_LOCKING", "FALSE")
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
            "ksph panicked on {:?}:\n{}",
            self.args,
            run.stderr
        );
        if self.keep_reference_note {
            run
        } else {
            without_reference_note(run)
        }
    }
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

/// `ksph approx` with `args`, which must succeed (exit 0): the output table and stderr.
pub fn approx_ok(args: &[&str]) -> (Table, String) {
    let mut all = vec!["approx"];
    all.extend_from_slice(args);
    let run = ksph(&all);
    assert_eq!(run.code, Some(0), "ksph {all:?} failed:\n{}", run.stderr);
    (Table::parse(&run.stdout), run.stderr)
}

// ---------------------------------------------------------------------------------------------
// CSV

/// The shortest round-trip form, as the CLI writes numbers.
pub fn fmt(v: f64) -> String {
    ryu::Buffer::new().format(v).to_string()
}

/// A CSV file: the header, then one line per row.
pub fn csv_text(header: &[&str], rows: &[Vec<f64>]) -> String {
    let mut s = header.join(",") + "\n";
    for r in rows {
        s += &r.iter().map(|&v| fmt(v)).collect::<Vec<_>>().join(",");
        s += "\n";
    }
    s
}

/// Output parsed by the csv crate (so quoting would be handled), cells kept as text.
pub struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// The table without the error-estimate columns (`…_err`) and `fit_ratio` (issue 22), which
    /// the tests of the other columns do not list; [`Table::parse_all`] keeps them.
    pub fn parse(text: &str) -> Table {
        let all = Table::parse_all(text);
        let keep: Vec<usize> = (0..all.header.len())
            .filter(|&i| !(all.header[i].ends_with("_err") || all.header[i] == "fit_ratio"))
            .collect();
        Table {
            header: keep.iter().map(|&i| all.header[i].clone()).collect(),
            rows: all
                .rows
                .iter()
                .map(|r| keep.iter().map(|&i| r[i].clone()).collect())
                .collect(),
        }
    }

    /// Every column, as written.
    pub fn parse_all(text: &str) -> Table {
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(text.as_bytes());
        let mut records = reader
            .records()
            .map(|r| r.unwrap().iter().map(str::to_string).collect::<Vec<_>>());
        let header = records.next().expect("a header line");
        let rows: Vec<Vec<String>> = records.collect();
        for r in &rows {
            assert_eq!(r.len(), header.len(), "row {r:?} against header {header:?}");
        }
        Table { header, rows }
    }

    pub fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {:?}", self.header))
    }

    pub fn cell(&self, row: usize, name: &str) -> &str {
        &self.rows[row][self.col(name)]
    }

    pub fn num(&self, row: usize, name: &str) -> f64 {
        let c = self.cell(row, name);
        c.parse()
            .unwrap_or_else(|_| panic!("row {row} column {name}: {c:?} is not a number"))
    }

    pub fn status(&self, row: usize) -> &str {
        self.cell(row, "status")
    }
}

// ---------------------------------------------------------------------------------------------
// Neighbourhoods for the bounds

/// The neighbourhood the library forms for target `x` with one smoothing length `h` for every
/// particle (fixed, or a target's adaptive `H`), found by brute force: the particles strictly
/// within `radius = R h`, offsets `x_j − x` in full precision, `H = h_j = h`. Its reference
/// assembly gives the `κ₁` of the bounds (`common::condition`).
pub fn brute_neighbourhood(
    pts: &[[f64; 3]],
    vol: &[f64],
    dim: usize,
    x: &[f64; 3],
    radius: f64,
    h: f64,
) -> Neighbourhood {
    let mut nb = Neighbourhood {
        dim,
        scale: h,
        ..Default::default()
    };
    for (j, (p, &v)) in pts.iter().zip(vol).enumerate() {
        let mut o = [0.0; 3];
        for i in 0..dim {
            o[i] = p[i] - x[i];
        }
        if ksph::kernel::norm(&o, dim) < radius {
            nb.index.push(j as u32);
            nb.offset.push(o);
            nb.h.push(h);
            nb.volume.push(v);
        }
    }
    nb
}

/// `max_j |f_j|` over a neighbourhood.
pub fn max_abs(nb: &Neighbourhood, f: &[f64]) -> f64 {
    nb.index.iter().map(|&j| f[j as usize].abs()).fold(0.0, f64::max)
}
