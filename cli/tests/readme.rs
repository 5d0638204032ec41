//! The README's command examples, run as a reader runs them: each ```sh block that runs `ksph`
//! is executed by `sh` in a fresh temporary folder (never the repository), with the built binary
//! first on `PATH`, and checked against what the README says it does:
//!
//! - followed by a ```text block: standard output must be that block, byte for byte;
//! - writing files (`--out`, `--image`, `--plot`, `--vtu`, no text block): it must succeed and
//!   create exactly those files, in the temporary folder, and nothing else anywhere (the tracked
//!   pictures in `docs/img/` are compared before and after);
//! - under `mpirun`: run as one process here (the README says the output is the same), and with
//!   the feature `mpi` also under `mpirun`, the two files compared byte for byte.
//!
//! An example that reads an HDF5 file (the extension `.hdf5`, `.h5` or `.he5`) needs the feature
//! `hdf5`: without it the test requires what the README promises instead, exit status 2 and a
//! message that names `--features hdf5`, and no output file. `path/to/ksph` (the README's name for
//! the reader's clone) is replaced by this repository. A block that runs `ksph` in a way this
//! file does not know how to check (another program, a pipe, no shown output and no output file)
//! fails the test, so no example can be added without being tested. The demo's table (what
//! `cargo run --release` prints) is compared column by column, the timings aside.

use super::util::Dir;
use std::path::{Path, PathBuf};
use std::process::Command;

const README: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md");
/// The README's name for the reader's clone of the repository.
const CLONE: &str = "path/to/ksph";
/// The flags whose value is a file `ksph` writes.
const OUTPUT_FLAGS: [&str; 4] = ["--out", "--image", "--plot", "--vtu"];

/// A fenced block of the README: its info string (`sh`, `text`, …), its lines and the line
/// number of its opening fence (1-based).
struct Block {
    info: String,
    text: String,
    line: usize,
}

fn blocks(readme: &str) -> Vec<Block> {
    let mut out = Vec::new();
    let mut open: Option<Block> = None;
    for (i, line) in readme.lines().enumerate() {
        match open.take() {
            None => {
                if let Some(info) = line.strip_prefix("```") {
                    open = Some(Block {
                        info: info.trim().to_string(),
                        text: String::new(),
                        line: i + 1,
                    });
                }
            }
            Some(mut b) => {
                if line.trim_end() == "```" {
                    out.push(b);
                } else {
                    b.text.push_str(line);
                    b.text.push('\n');
                    open = Some(b);
                }
            }
        }
    }
    assert!(open.is_none(), "README.md: a fenced block is not closed");
    out
}

/// Whether only blank lines separate the end of block `a` from the start of block `b` in the
/// README (`b` then shows what `a` prints).
fn adjacent(readme: &str, a: &Block, b: &Block) -> bool {
    let lines: Vec<&str> = readme.lines().collect();
    let end = a.line + a.text.lines().count(); // the closing fence, 0-based
    lines[end + 1..b.line - 1].iter().all(|l| l.trim().is_empty())
}

/// The shell words of one command line, quotes removed, or why the test cannot run it: only
/// plain commands with quoted arguments, a trailing comment and a `>` redirection.
fn words(line: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut word: Option<String> = None;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            ' ' | '\t' => {
                out.extend(word.take());
            }
            '#' if word.is_none() => break,
            '\'' => {
                let w = word.get_or_insert_with(String::new);
                loop {
                    match chars.next() {
                        Some('\'') => break,
                        Some(c) => w.push(c),
                        None => return Err("an unclosed quote".into()),
                    }
                }
            }
            '"' | '\\' | '$' | '`' | ';' | '&' | '|' | '<' | '(' | ')' | '*' | '?' => {
                return Err(format!("the shell syntax {c:?}"));
            }
            '>' => {
                out.extend(word.take());
                out.push(">".into());
            }
            c => word.get_or_insert_with(String::new).push(c),
        }
    }
    out.extend(word);
    Ok(out)
}

/// The program a command runs: its first word after any `NAME=value` assignments.
fn program(words: &[String]) -> Option<&str> {
    words
        .iter()
        .find(|w| !w.contains('=') || w.starts_with('-'))
        .map(String::as_str)
}

fn is_ksph(word: &str) -> bool {
    word == "ksph" || word.ends_with("/ksph")
}

/// Whether a command line runs the command line tool: a word before its comment is `ksph` (as
/// the program, or after `mpirun`, `time`, `env`, …), or it is `cargo run … -- ARGS` of the
/// binary. `cargo … -p ksph` names the library package and does not count. A line the word
/// splitter cannot read counts when a word is `ksph`, so that shell syntax cannot hide an
/// example from the checks.
fn runs_ksph(line: &str) -> bool {
    match words(line) {
        Ok(w) => {
            let Some(at) = w.iter().position(|x| Some(x.as_str()) == program(&w)) else {
                return false;
            };
            if w[at] == "cargo" {
                let rest = &w[at + 1..];
                let other_package = rest
                    .windows(2)
                    .any(|p| (p[0] == "-p" || p[0] == "--package") && p[1] != "ksph-cli");
                rest.first().map(String::as_str) == Some("run")
                    && rest.iter().any(|x| x == "--")
                    && !other_package
                    && !rest.iter().any(|x| x == "--example")
            } else {
                w.iter().any(|x| is_ksph(x))
            }
        }
        Err(_) => line
            .split(" #")
            .next()
            .unwrap_or_default()
            .split_whitespace()
            .any(is_ksph),
    }
}

fn is_mpi_launcher(word: &str) -> bool {
    word == "mpirun" || word == "mpiexec"
}

/// One command of an example: its text as `sh` runs it (the clone's path substituted) and its
/// words.
struct Line {
    text: String,
    words: Vec<String>,
}

#[derive(Debug, PartialEq)]
enum Kind {
    /// What standard output must be.
    Output(String),
    /// Only files are written.
    Files,
    /// Under an MPI launcher.
    Mpi,
}

struct Example {
    /// The README line of the opening fence.
    line: usize,
    /// `printf … > file` lines, `ksph` lines (and `mpirun … ksph` lines), in order; `cargo build`
    /// and `cargo install` lines stand for the binary under test and are not run.
    lines: Vec<Line>,
    /// Files the `printf` lines create.
    setup_files: Vec<String>,
    /// Files the `ksph` lines write (`--out` and the like).
    outputs: Vec<String>,
    /// It reads an HDF5 file.
    hdf5: bool,
    kind: Kind,
}

/// The repository root, as `sh` sees it.
fn root() -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    std::fs::canonicalize(root).unwrap().to_str().unwrap().to_string()
}

/// Every README example that runs `ksph`, classified; panics, naming the line, at a block that
/// runs `ksph` in a way this file cannot check.
fn examples(readme: &str) -> Vec<Example> {
    let blocks = blocks(readme);
    let root = root();
    let mut out = Vec::new();
    for (i, b) in blocks.iter().enumerate() {
        if b.info != "sh" {
            continue;
        }
        // Logical lines: continuations joined.
        let mut logical: Vec<String> = Vec::new();
        let mut pending = String::new();
        for l in b.text.lines() {
            if let Some(head) = l.strip_suffix('\\') {
                pending.push_str(head);
                pending.push(' ');
            } else {
                pending.push_str(l);
                logical.push(std::mem::take(&mut pending));
            }
        }
        assert!(
            pending.is_empty(),
            "README.md line {}: a continuation runs off the block",
            b.line
        );
        let runs_ksph = logical.iter().any(|l| runs_ksph(l));
        if !runs_ksph {
            continue;
        }
        let unknown = |l: &str, why: &str| -> ! {
            panic!(
                "README.md, the block at line {}: `{}`: {why}; the README test (cli/tests/readme.rs) \
                 does not know how to check it: make it a `printf … > file` or `ksph …` line, or \
                 teach the test",
                b.line,
                l.trim()
            )
        };
        let mut lines = Vec::new();
        let mut setup_files = Vec::new();
        let mut outputs = Vec::new();
        let mut hdf5 = false;
        let mut mpi = false;
        for l in &logical {
            let w = words(l).unwrap_or_else(|why| unknown(l, &why));
            let Some(prog) = program(&w) else { continue };
            let text = l.replace(CLONE, &root);
            let w: Vec<String> = w.iter().map(|x| x.replace(CLONE, &root)).collect();
            match prog {
                "cargo" if matches!(w.get(1).map(String::as_str), Some("build" | "install")) => continue,
                "printf" => {
                    let n = w.len();
                    if n < 3 || w[n - 2] != ">" || w[n - 1].contains('/') || w[..n - 2].iter().any(|x| x == ">") {
                        unknown(l, "a printf that does not write one file in the current folder");
                    }
                    setup_files.push(w[n - 1].clone());
                }
                p if is_ksph(p) || (is_mpi_launcher(p) && w.iter().any(|x| is_ksph(x))) => {
                    mpi |= is_mpi_launcher(p);
                    if w.iter().any(|x| x == ">") {
                        unknown(l, "a redirection of ksph's output");
                    }
                    for (j, x) in w.iter().enumerate() {
                        let value = OUTPUT_FLAGS.iter().find_map(|f| {
                            if x == f {
                                Some(w.get(j + 1).cloned().unwrap_or_default())
                            } else {
                                x.strip_prefix(&format!("{f}=")).map(str::to_string)
                            }
                        });
                        if let Some(v) = value {
                            if v.is_empty() || v.contains('/') || v == "-" {
                                unknown(l, &format!("{x} {v}: writes outside the current folder"));
                            }
                            outputs.push(v);
                        }
                        let lower = x.to_ascii_lowercase();
                        hdf5 |= [".hdf5", ".h5", ".he5"].iter().any(|e| lower.ends_with(e));
                    }
                }
                _ => unknown(l, "a program other than ksph and printf"),
            }
            lines.push(Line { text, words: w });
        }
        let shown = blocks
            .get(i + 1)
            .filter(|next| next.info == "text" && adjacent(readme, b, next));
        let kind = if mpi {
            Kind::Mpi
        } else if let Some(next) = shown {
            Kind::Output(next.text.clone())
        } else if !outputs.is_empty() {
            Kind::Files
        } else {
            unknown(
                logical.last().map_or("", String::as_str),
                "no ```text block shows what it prints, and it writes no --out/--image/--plot/--vtu file",
            )
        };
        out.push(Example {
            line: b.line,
            lines,
            setup_files,
            outputs,
            hdf5,
            kind,
        });
    }
    out
}

/// `PATH` with the built binary's folder first.
fn path_with_ksph() -> String {
    let bin = Path::new(env!("CARGO_BIN_EXE_ksph")).parent().unwrap();
    let old = std::env::var("PATH").unwrap_or_default();
    format!("{}:{old}", bin.display())
}

struct Ran {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

/// `sh -e -c SCRIPT` in `dir`.
fn sh(dir: &Path, script: &str) -> Ran {
    let out = Command::new("sh")
        .args(["-e", "-c", script])
        .current_dir(dir)
        .env("PATH", path_with_ksph())
        .env("HDF5_USE_FILE_LOCKING", "FALSE")
        .stdin(std::process::Stdio::null())
        .output()
        .expect("sh runs");
    let ran = Ran {
        code: out.status.code(),
        stdout: String::from_utf8(out.stdout).expect("stdout is UTF-8"),
        stderr: String::from_utf8(out.stderr).expect("stderr is UTF-8"),
    };
    assert!(!ran.stderr.contains("panicked"), "ksph panicked:\n{}", ran.stderr);
    ran
}

/// The names in `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_str().unwrap().to_string())
        .collect();
    names.sort();
    names
}

/// Every file of the repository's `docs/img/` with its bytes: the tracked pictures no example
/// may touch.
fn tracked_pictures() -> Vec<(PathBuf, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/img");
    let mut files: Vec<(PathBuf, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap();
            (p, bytes)
        })
        .collect();
    files.sort();
    files
}

/// A particle file for the MPI example, whose `P.csv` is the reader's own: a 100 × 100
/// cell-centred lattice on the unit square with one field.
fn lattice_csv() -> String {
    let n = 100;
    let mut s = String::from("x,y,f\n");
    for i in 0..n {
        for j in 0..n {
            let (x, y) = ((i as f64 + 0.5) / n as f64, (j as f64 + 0.5) / n as f64);
            s += &format!("{x},{y},{}\n", (3.0 * x).sin() + y * y);
        }
    }
    s
}

fn script(lines: &[Line]) -> String {
    lines.iter().map(|l| l.text.as_str()).collect::<Vec<_>>().join("\n")
}

/// Single quotes for `sh`.
fn quote(w: &str) -> String {
    format!("'{}'", w.replace('\'', r"'\''"))
}

/// The MPI example's lines with the launcher removed (`mpirun -np 4 ksph …` → `ksph …`), or put
/// under the launcher the tests use (`launcher` words, then the absolute binary).
fn mpi_lines(lines: &[Line], launcher: Option<&[&str]>) -> Vec<Line> {
    lines
        .iter()
        .map(|l| {
            let Some(p) = program(&l.words) else {
                return Line {
                    text: l.text.clone(),
                    words: l.words.clone(),
                };
            };
            if !is_mpi_launcher(p) {
                return Line {
                    text: l.text.clone(),
                    words: l.words.clone(),
                };
            }
            let at = l.words.iter().position(|w| is_ksph(w)).unwrap();
            let np = l.words.iter().position(|w| w == "-np" || w == "-n");
            let mut words: Vec<String> = Vec::new();
            if let Some(launcher) = launcher {
                words.extend(launcher.iter().map(|s| s.to_string()));
                if let Some(np) = np {
                    words.extend(l.words[np..np + 2].iter().cloned());
                }
                words.push(env!("CARGO_BIN_EXE_ksph").to_string());
            } else {
                words.push(l.words[at].clone());
            }
            words.extend(l.words[at + 1..].iter().cloned());
            Line {
                text: words.iter().map(|w| quote(w)).collect::<Vec<_>>().join(" "),
                words,
            }
        })
        .collect()
}

/// Runs one example and checks it; `Err` says what went wrong.
fn check(e: &Example) -> Result<(), String> {
    let at = format!("README.md, the example at line {}", e.line);
    let dir = Dir::new(&format!("readme-{}", e.line));
    if e.kind == Kind::Mpi {
        std::fs::write(dir.0.join("P.csv"), lattice_csv()).unwrap();
    }
    let before = tracked_pictures();
    // An MPI example runs as one process first (the others are unchanged by this).
    let ran = sh(&dir.0, &script(&mpi_lines(&e.lines, None)));
    let after = tracked_pictures();
    if before != after {
        return Err(format!("{at} changed a tracked file in docs/img/"));
    }
    let mut expected_files: Vec<String> = e.setup_files.clone();
    if e.kind == Kind::Mpi {
        expected_files.push("P.csv".into());
    }
    if e.hdf5 && !cfg!(feature = "hdf5") {
        // What the README promises a build without the feature does.
        if ran.code != Some(2) || !ran.stderr.contains("--features hdf5") {
            return Err(format!(
                "{at}: without the hdf5 feature, expected exit status 2 and a message naming \
                 `--features hdf5`; got {:?}:\n{}",
                ran.code, ran.stderr
            ));
        }
        expected_files.sort();
        expected_files.dedup();
        if listing(&dir.0) != expected_files {
            return Err(format!("{at}: a refused run left files: {:?}", listing(&dir.0)));
        }
        return Ok(());
    }
    if ran.code != Some(0) {
        return Err(format!("{at} failed (exit status {:?}):\n{}", ran.code, ran.stderr));
    }
    if let Kind::Output(want) = &e.kind
        && &ran.stdout != want
    {
        return Err(format!(
            "{at}: standard output differs from the README's text block.\n--- README\n{want}--- ksph\n{}",
            ran.stdout
        ));
    }
    expected_files.extend(e.outputs.iter().cloned());
    expected_files.sort();
    expected_files.dedup();
    if listing(&dir.0) != expected_files {
        return Err(format!(
            "{at}: the folder holds {:?}, expected exactly {expected_files:?}",
            listing(&dir.0)
        ));
    }
    for f in &e.outputs {
        let len = std::fs::metadata(dir.0.join(f)).unwrap().len();
        if len == 0 {
            return Err(format!("{at}: {f} is empty"));
        }
    }
    if e.kind == Kind::Mpi && cfg!(feature = "mpi") {
        // The README's claim: under mpirun, the same file byte for byte.
        let launched = Dir::new(&format!("readme-{}-mpirun", e.line));
        std::fs::write(launched.0.join("P.csv"), lattice_csv()).unwrap();
        let launcher = [
            "timeout",
            "120",
            "mpirun",
            "--allow-run-as-root",
            "--oversubscribe",
            "--bind-to",
            "none",
        ];
        let ran = sh(&launched.0, &script(&mpi_lines(&e.lines, Some(&launcher))));
        if ran.code != Some(0) {
            return Err(format!("{at} under mpirun failed ({:?}):\n{}", ran.code, ran.stderr));
        }
        for f in &e.outputs {
            if std::fs::read(dir.0.join(f)).unwrap() != std::fs::read(launched.0.join(f)).unwrap() {
                return Err(format!("{at}: {f} under mpirun differs from one process"));
            }
        }
    }
    Ok(())
}

#[test]
fn every_command_example_prints_or_writes_what_the_readme_says() {
    let readme = std::fs::read_to_string(README).unwrap();
    let examples = examples(&readme);
    // The parser must see the examples at all: the command-line example with its output, the
    // snapshot map, the MPI run.
    for kind in ["output", "files", "mpi"] {
        let n = examples
            .iter()
            .filter(|e| match e.kind {
                Kind::Output(_) => kind == "output",
                Kind::Files => kind == "files",
                Kind::Mpi => kind == "mpi",
            })
            .count();
        assert!(
            n > 0,
            "README.md: no {kind} example found; has the README or its parser changed?"
        );
    }
    assert!(
        examples.iter().any(|e| e.hdf5),
        "README.md: no HDF5 example found (the snapshot map)"
    );
    for e in &examples {
        let kind = match e.kind {
            Kind::Output(_) => "output shown",
            Kind::Files => "files",
            Kind::Mpi => "mpirun",
        };
        let hdf5 = match (e.hdf5, cfg!(feature = "hdf5")) {
            (false, _) => "",
            (true, true) => ", HDF5",
            (true, false) => ", HDF5: checked to be refused without the feature",
        };
        eprintln!("README.md line {}: {kind}{hdf5}, writes {:?}", e.line, e.outputs);
    }
    let failures: Vec<String> = examples.iter().filter_map(|e| check(e).err()).collect();
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

/// The demo table's rows: the method, then every cell but the timing (the last column; the
/// `|exact|` row has none).
fn demo_rows(table: &str) -> Vec<(String, Vec<String>)> {
    table
        .lines()
        .filter(|l| l.starts_with("|exact|") || l.starts_with("plain SPH") || l.starts_with("corrected k="))
        .map(|l| {
            let name_end = l.char_indices().nth(15).map_or(l.len(), |(i, _)| i);
            let (name, rest) = l.split_at(name_end);
            let mut cells: Vec<String> = rest.split_whitespace().map(str::to_string).collect();
            if cells.len() == 8 {
                cells.pop();
            }
            (name.trim().to_string(), cells)
        })
        .collect()
}

#[test]
fn the_demo_table_is_what_the_demo_prints() {
    let readme = std::fs::read_to_string(README).unwrap();
    let tables: Vec<Block> = blocks(&readme)
        .into_iter()
        .filter(|b| b.info == "text" && b.text.starts_with("method ") && b.text.contains("µs/target"))
        .collect();
    // The README may drop the table; if it shows it, it must be right.
    let Some(table) = tables.first() else { return };
    assert_eq!(tables.len(), 1, "README.md: one demo table");
    // `cargo run --release` runs the bare binary, which is the demo.
    let dir = Dir::new("readme-demo");
    let out = Command::new(env!("CARGO_BIN_EXE_ksph"))
        .current_dir(&dir.0)
        .stdin(std::process::Stdio::null())
        .output()
        .expect("ksph runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8(out.stdout).unwrap();
    let header = |s: &str| -> Vec<String> {
        let line = s.lines().find(|l| l.starts_with("method ")).unwrap_or_default();
        line.split_whitespace().map(str::to_string).collect()
    };
    assert_eq!(header(&table.text), header(&stdout), "the demo table's header");
    let (want, got) = (demo_rows(&table.text), demo_rows(&stdout));
    assert_eq!(
        want.len(),
        5,
        "README.md line {}: |exact| and the four methods",
        table.line
    );
    assert_eq!(
        want, got,
        "README.md line {}: the demo table (every column but µs/target) against `ksph`:\n{stdout}",
        table.line
    );
}
