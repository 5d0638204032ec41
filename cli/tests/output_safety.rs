//! Output that keeps what it is pointed at (issue 20, point 2), for every output flag of every
//! subcommand (`approx --out` in every format, `--image`, `tradeoff --out/--plot`,
//! `audit --vtu/--plot`): a regular file replaced atomically (permissions kept, its folder
//! synced), symlinks and chains followed to the file they name, device nodes and FIFOs written
//! through and never replaced, `-` as standard output or refused by name, a closed pipe ending
//! the program quietly with status 141, and a full disk or a read-only folder (private mount
//! namespaces, `unshare -m`) failing with one message, the old file intact and no temporary.
//!
//! The tests that need root (`mknod`, `mount` in a private namespace) or `strace` are
//! `#[ignore]`d, so that `cargo test --workspace` passes for any user; `.ci/run` runs as root,
//! installs strace and runs them with `--include-ignored`. The device nodes are made here, never
//! the system's own /dev/null, which a defect would replace with a regular file.

use super::util::{Dir, csv_text};
use ksph::scene::{self, Layout};
use std::fs::{self, File, OpenOptions};
use std::io::Read;
use std::os::unix::fs::{FileTypeExt, MetadataExt, PermissionsExt, symlink};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const KSPH: &str = env!("CARGO_BIN_EXE_ksph");

// ---------------------------------------------------------------------------------------------
// The outputs and what a complete one looks like

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Csv,
    Npz,
    Npy,
    Vti,
    #[cfg(feature = "hdf5")]
    H5,
    Png,
    Svg,
    TradeoffCsv,
    Json,
    Vtu,
}

/// One output flag of one subcommand.
#[derive(Clone, Copy, Debug)]
struct Case {
    name: &'static str,
    /// The file name's extension (the format is chosen by it).
    ext: &'static str,
    /// The subcommand and its arguments before the output flag; `P` is the particle file.
    args: &'static [&'static str],
    flag: &'static str,
    kind: Kind,
}

/// `approx` on 1600 particles (40 × 40), `audit` on 324: every output is above 4 KiB, the space
/// the full disk has left.
const APPROX: &[&str] = &[
    "approx",
    "--particles",
    "P",
    "--order",
    "1",
    "--kernel",
    "wendland-c2",
    "--h",
    "0.06",
];
const APPROX_GRID: &[&str] = &[
    "approx",
    "--particles",
    "P",
    "--order",
    "1",
    "--kernel",
    "wendland-c2",
    "--h",
    "0.06",
    "--grid",
    "40x40",
];
const APPROX_NPY: &[&str] = &[
    "approx",
    "--particles",
    "P",
    "--order",
    "1",
    "--kernel",
    "wendland-c2",
    "--h",
    "0.06",
    "--grid",
    "40x40",
    "--derivs",
    "value",
];
const TRADEOFF: &[&str] = &[
    "tradeoff",
    "--n",
    "100",
    "--kernels",
    "wendland-c4,gaussian",
    "--max-order",
    "2",
];
const AUDIT: &[&str] = &[
    "audit",
    "--particles",
    "A",
    "--order",
    "1",
    "--kernel",
    "wendland-c2",
    "--h",
    "0.13",
];

fn cases() -> Vec<Case> {
    let case = |name, ext, args, flag, kind| Case {
        name,
        ext,
        args,
        flag,
        kind,
    };
    vec![
        case("approx csv", "csv", APPROX, "--out", Kind::Csv),
        case("approx npz", "npz", APPROX, "--out", Kind::Npz),
        case("approx npy", "npy", APPROX_NPY, "--out", Kind::Npy),
        case("approx vti", "vti", APPROX_GRID, "--out", Kind::Vti),
        #[cfg(feature = "hdf5")]
        case("approx h5", "h5", APPROX, "--out", Kind::H5),
        case("approx --image png", "png", APPROX_GRID, "--image", Kind::Png),
        case("approx --image svg", "svg", APPROX_GRID, "--image", Kind::Svg),
        case("tradeoff --out csv", "csv", TRADEOFF, "--out", Kind::TradeoffCsv),
        case("tradeoff --out json", "json", TRADEOFF, "--out", Kind::Json),
        case("tradeoff --plot", "svg", TRADEOFF, "--plot", Kind::Svg),
        case("audit --vtu", "vtu", AUDIT, "--vtu", Kind::Vtu),
        case("audit --plot", "svg", AUDIT, "--plot", Kind::Svg),
    ]
}

/// Whether `bytes` is a complete output of `kind`: its first and last bytes, or the whole.
fn check(kind: Kind, bytes: &[u8]) -> Result<(), String> {
    let text = || String::from_utf8_lossy(bytes);
    let ok = match kind {
        Kind::Csv => {
            let t = text();
            t.starts_with("x,y,f,f_x,f_y,f_err,f_x_err,f_y_err,rcond,lambda,fit_ratio,status\n")
                && t.ends_with("ok\n")
                && t.lines().count() == 1601
        }
        Kind::Npz => {
            bytes.starts_with(b"PK\x03\x04") && bytes.len() > 22 && bytes[bytes.len() - 22..].starts_with(b"PK\x05\x06")
        }
        Kind::Npy => {
            // Version 1: magic, version, a 2-byte header length, the header, 1600 f64s.
            bytes.starts_with(b"\x93NUMPY\x01\x00")
                && bytes.len() > 10
                && bytes.len() == 10 + u16::from_le_bytes([bytes[8], bytes[9]]) as usize + 1600 * 8
        }
        Kind::Vti | Kind::Vtu => {
            let t = text();
            t.starts_with("<?xml") && t.trim_end().ends_with("</VTKFile>")
        }
        #[cfg(feature = "hdf5")]
        Kind::H5 => bytes.starts_with(b"\x89HDF\r\n\x1a\n") && h5_has_f(bytes),
        Kind::Png => bytes.starts_with(b"\x89PNG\r\n\x1a\n") && bytes.ends_with(b"IEND\xaeB`\x82"),
        Kind::Svg => {
            let t = text();
            t.contains("<svg") && t.trim_end().ends_with("</svg>")
        }
        Kind::TradeoffCsv => {
            let t = text();
            t.starts_with("label,kernel,method,") && t.ends_with('\n') && t.lines().count() > 2
        }
        Kind::Json => serde_json::from_slice::<serde_json::Value>(bytes).is_ok_and(|v| v.is_object()),
    };
    if ok {
        Ok(())
    } else {
        let head: String = text().chars().take(120).collect();
        Err(format!(
            "not a complete {kind:?} output ({} bytes): {head:?}",
            bytes.len()
        ))
    }
}

/// The bytes, as a file, open in HDF5 with the dataset `Particles/f`.
#[cfg(feature = "hdf5")]
fn h5_has_f(bytes: &[u8]) -> bool {
    let dir = Dir::new("h5check");
    let path = dir.write("check.h5", bytes);
    super::util::h5::open(&path).dataset("Particles/f").is_ok()
}

#[track_caller]
fn assert_complete(case: &Case, bytes: &[u8]) {
    if let Err(e) = check(case.kind, bytes) {
        panic!("{}: {e}", case.name);
    }
}

// ---------------------------------------------------------------------------------------------
// The scene and the runs

/// A folder with the particle files of [`APPROX`] and [`AUDIT`] and a private `TMPDIR`.
struct Scene {
    dir: Dir,
    approx: String,
    audit: String,
}

impl Scene {
    fn new(name: &str) -> Scene {
        let dir = Dir::new(name);
        let particles = |n: usize| {
            let (pts, _) = scene::layout(Layout::Jittered, 2, n, 3);
            let rows: Vec<Vec<f64>> = pts.iter().map(|p| vec![p[0], p[1], p[0] * p[0] + p[1]]).collect();
            csv_text(&["x", "y", "f"], &rows)
        };
        let approx = dir.write("p.csv", particles(1600));
        let audit = dir.write("a.csv", particles(324));
        fs::create_dir(dir.0.join("tmp")).unwrap();
        Scene { dir, approx, audit }
    }

    fn path(&self, name: &str) -> String {
        self.dir.path(name)
    }

    /// The arguments of `case` writing to `dest`.
    fn args(&self, case: &Case, dest: &str) -> Vec<String> {
        let mut all: Vec<String> = case
            .args
            .iter()
            .map(|a| match *a {
                "P" => self.approx.clone(),
                "A" => self.audit.clone(),
                a => a.to_string(),
            })
            .collect();
        all.extend([case.flag.to_string(), dest.to_string()]);
        all
    }

    /// `ksph` with `args`, `TMPDIR` the scene's own (so that a temporary left there is seen).
    fn command(&self, args: &[String]) -> Command {
        let mut c = Command::new(KSPH);
        c.args(args)
            .env("TMPDIR", self.dir.0.join("tmp"))
            .env("HDF5_USE_FILE_LOCKING", "FALSE")
            .current_dir(&self.dir.0)
            .stdin(Stdio::null());
        c
    }

    fn run(&self, args: &[String]) -> Done {
        run(self.command(args), args)
    }

    /// The private `TMPDIR` is empty: no staging file was left.
    #[track_caller]
    fn assert_tmp_empty(&self, what: &str) {
        assert_eq!(
            listing(&self.dir.0.join("tmp")),
            Vec::<String>::new(),
            "{what}: a temporary was left"
        );
    }
}

/// What a `ksph` process returned.
struct Done {
    code: Option<i32>,
    stdout: Vec<u8>,
    stderr: String,
}

/// Runs `command` (stdout captured); fails the test if ksph panicked.
fn run(mut command: Command, args: &[String]) -> Done {
    let out = command.output().expect("the ksph binary runs");
    let done = Done {
        code: out.status.code(),
        stdout: out.stdout,
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    };
    assert!(
        !done.stderr.contains("panicked"),
        "ksph panicked on {args:?}:\n{}",
        done.stderr
    );
    done
}

#[track_caller]
fn assert_ok(case: &Case, done: &Done) {
    assert_eq!(
        done.code,
        Some(0),
        "{}: exit status; stderr:\n{}",
        case.name,
        done.stderr
    );
}

/// Exit status 2 and exactly one line on stderr, `line`.
#[track_caller]
fn assert_one_error(what: &str, done: &Done, line: &str) {
    assert_eq!(done.code, Some(2), "{what}: exit status; stderr:\n{}", done.stderr);
    assert_eq!(done.stderr, format!("{line}\n"), "{what}: the one message");
}

/// The names in `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// No temporary (`.NAME.*.part`) in `dir`.
#[track_caller]
fn assert_no_part(what: &str, dir: &Path) {
    let names = listing(dir);
    assert!(
        !names.iter().any(|n| n.ends_with(".part")),
        "{what}: a temporary is left in {}: {names:?}",
        dir.display()
    );
}

fn sh(program: &str, args: &[&str]) {
    let out = Command::new(program)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{program}: {e}"));
    assert!(
        out.status.success(),
        "{program} {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

const PREVIOUS: &str = "previous\n";

// ---------------------------------------------------------------------------------------------
// 1. A regular file, or a name that does not exist yet

#[test]
fn a_regular_file_is_replaced_atomically_keeping_its_permissions() {
    let s = Scene::new("regular");
    for case in cases() {
        let dest = s.path(&format!("old.{}", case.ext));
        fs::write(&dest, PREVIOUS).unwrap();
        fs::set_permissions(&dest, fs::Permissions::from_mode(0o640)).unwrap();
        let inode = fs::metadata(&dest).unwrap().ino();
        let done = s.run(&s.args(&case, &dest));
        assert_ok(&case, &done);
        assert_complete(&case, &fs::read(&dest).unwrap());
        let meta = fs::symlink_metadata(&dest).unwrap();
        assert!(meta.is_file(), "{}", case.name);
        // Renamed over, not rewritten in place: a reader of the old file never sees a half.
        assert_ne!(meta.ino(), inode, "{}: the file was rewritten in place", case.name);
        assert_eq!(
            meta.permissions().mode() & 0o777,
            0o640,
            "{}: the old file's mode",
            case.name
        );

        let new = s.path(&format!("new.{}", case.ext));
        let done = s.run(&s.args(&case, &new));
        assert_ok(&case, &done);
        assert_complete(&case, &fs::read(&new).unwrap());
        fs::remove_file(&new).unwrap();
        fs::remove_file(&dest).unwrap();
        assert_no_part(case.name, &s.dir.0);
    }
}

/// The order of the system calls: the temporary is synced before the rename, and its folder
/// after it (strace, which this test needs).
#[test]
#[ignore = "needs strace; .ci/run installs it and runs this (--include-ignored)"]
fn the_folder_is_synced_after_the_rename() {
    let s = Scene::new("fsync");
    let sub = s.dir.0.join("sub");
    fs::create_dir(&sub).unwrap();
    let dest = sub.join("o.csv");
    let trace = s.path("trace.txt");
    let case = cases()[0];
    let mut args = vec![
        "-f".to_string(),
        "-qq".into(),
        "-e".into(),
        "trace=openat,fsync,fdatasync,rename,renameat,renameat2".into(),
        "-o".into(),
        trace.clone(),
        KSPH.into(),
    ];
    args.extend(s.args(&case, dest.to_str().unwrap()));
    let out = Command::new("strace")
        .args(&args)
        .env("TMPDIR", s.dir.0.join("tmp"))
        .stdin(Stdio::null())
        .output()
        .expect("strace is needed for this test (apt-get install strace)");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let trace = fs::read_to_string(&trace).unwrap();
    // `PID call(args) = result`, one call a line.
    let calls: Vec<&str> = trace
        .lines()
        .map(|l| l.split_once(' ').map_or(l, |(_, c)| c.trim_start()))
        .collect();
    let returned = |l: &str| {
        l.rsplit_once("= ")
            .and_then(|(_, r)| r.split(' ').next()?.parse::<i32>().ok())
    };
    let temp_fd = calls
        .iter()
        .find(|l| l.starts_with("openat(") && l.contains("/.o.csv.") && l.contains(".part\""))
        .and_then(|l| returned(l))
        .unwrap_or_else(|| panic!("no temporary opened in sub/:\n{trace}"));
    let rename = calls
        .iter()
        .position(|l| l.starts_with("rename") && l.contains(".part\"") && l.contains("/sub/o.csv\""))
        .unwrap_or_else(|| panic!("no rename onto sub/o.csv:\n{trace}"));
    let synced_before = calls[..rename]
        .iter()
        .any(|l| l.starts_with(&format!("fsync({temp_fd})")) || l.starts_with(&format!("fdatasync({temp_fd})")));
    assert!(synced_before, "the temporary is synced before the rename:\n{trace}");
    let folder = format!("\"{}\"", sub.display());
    let folder_fd = calls[rename..]
        .iter()
        .find(|l| l.starts_with("openat(") && l.contains(&folder))
        .and_then(|l| returned(l))
        .unwrap_or_else(|| panic!("the folder is not opened after the rename:\n{trace}"));
    assert!(
        calls[rename..]
            .iter()
            .any(|l| l.starts_with(&format!("fsync({folder_fd})"))),
        "the folder is synced after the rename:\n{trace}"
    );
}

// ---------------------------------------------------------------------------------------------
// 2. Symlinks and chains of them

#[test]
fn a_symlink_chain_is_followed_and_the_links_stay_links() {
    let s = Scene::new("links");
    let real = s.dir.0.join("real");
    let links = s.dir.0.join("links");
    fs::create_dir(&real).unwrap();
    fs::create_dir(&links).unwrap();
    for case in cases() {
        let ext = case.ext;
        // first (absolute) -> links/second (relative, another folder) -> real/target
        let target = real.join(format!("target.{ext}"));
        let second = links.join(format!("second.{ext}"));
        let first = s.dir.0.join(format!("first.{ext}"));
        fs::write(&target, PREVIOUS).unwrap();
        symlink(format!("../real/target.{ext}"), &second).unwrap();
        symlink(&second, &first).unwrap();
        let done = s.run(&s.args(&case, first.to_str().unwrap()));
        assert_ok(&case, &done);
        for (link, to) in [
            (&first, second.clone()),
            (&second, PathBuf::from(format!("../real/target.{ext}"))),
        ] {
            assert!(
                fs::symlink_metadata(link).unwrap().file_type().is_symlink(),
                "{}: {} is a link",
                case.name,
                link.display()
            );
            assert_eq!(fs::read_link(link).unwrap(), to, "{}: the link is unchanged", case.name);
        }
        assert!(fs::symlink_metadata(&target).unwrap().is_file());
        assert_complete(&case, &fs::read(&first).unwrap());

        // A link to a name that does not exist yet: the file is made where the link points.
        let dangling = s.dir.0.join(format!("dangling.{ext}"));
        let fresh = real.join(format!("fresh.{ext}"));
        symlink(&fresh, &dangling).unwrap();
        let done = s.run(&s.args(&case, dangling.to_str().unwrap()));
        assert_ok(&case, &done);
        assert!(
            fs::symlink_metadata(&dangling).unwrap().file_type().is_symlink(),
            "{}",
            case.name
        );
        assert_complete(&case, &fs::read(&fresh).unwrap());

        for dir in [&s.dir.0, &real, &links] {
            assert_no_part(case.name, dir);
        }
        for p in [&target, &second, &first, &dangling, &fresh] {
            fs::remove_file(p).unwrap();
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 3. Device nodes and FIFOs

#[test]
#[ignore = "needs root (mknod, mount namespaces); .ci/run runs it (--include-ignored)"]
fn device_nodes_are_written_through_and_never_replaced() {
    let s = Scene::new("devices");
    for case in cases() {
        // /dev/null (1, 3) takes everything; /dev/full (1, 7) fails every write with ENOSPC.
        let null = s.path(&format!("null.{}", case.ext));
        let full = s.path(&format!("full.{}", case.ext));
        sh("mknod", &[&null, "c", "1", "3"]);
        sh("mknod", &[&full, "c", "1", "7"]);
        let rdev = |p: &str| {
            let m = fs::symlink_metadata(p).unwrap();
            assert!(
                m.file_type().is_char_device(),
                "{}: {p} is no longer a device",
                case.name
            );
            m.rdev()
        };
        let (null_dev, full_dev) = (rdev(&null), rdev(&full));

        let done = s.run(&s.args(&case, &null));
        assert_ok(&case, &done);
        assert_eq!(rdev(&null), null_dev, "{}", case.name);

        let done = s.run(&s.args(&case, &full));
        assert_one_error(
            case.name,
            &done,
            &format!("ksph: error: cannot write {full}: No space left on device (os error 28)"),
        );
        assert_eq!(rdev(&full), full_dev, "{}", case.name);

        assert_no_part(case.name, &s.dir.0);
        s.assert_tmp_empty(case.name);
        fs::remove_file(&null).unwrap();
        fs::remove_file(&full).unwrap();
    }
}

/// Runs `command` while a thread reads the FIFO `fifo`; returns the run and what was read.
fn run_with_reader(command: Command, args: &[String], fifo: &Path) -> (Done, Vec<u8>) {
    // A descriptor of our own for reading and writing (Linux opens it at once): opening the read
    // end does not wait for ksph, and the reader sees the end only once this one is closed, after
    // ksph exited, whether it wrote, failed, or replaced the FIFO.
    let keeper = OpenOptions::new().read(true).write(true).open(fifo).unwrap();
    let mut read_end = File::open(fifo).unwrap();
    let reader = std::thread::spawn(move || {
        let mut bytes = Vec::new();
        read_end.read_to_end(&mut bytes).map(|_| bytes)
    });
    let done = run(command, args);
    drop(keeper);
    (done, reader.join().unwrap().unwrap())
}

#[test]
fn a_fifo_is_written_through_while_it_is_read() {
    let s = Scene::new("fifo");
    for case in cases() {
        let fifo = s.dir.0.join(format!("pipe.{}", case.ext));
        sh("mkfifo", &[fifo.to_str().unwrap()]);
        let args = s.args(&case, fifo.to_str().unwrap());
        let (done, bytes) = run_with_reader(s.command(&args), &args, &fifo);
        assert_ok(&case, &done);
        assert_complete(&case, &bytes);
        assert!(
            fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo(),
            "{}: still a FIFO",
            case.name
        );
        assert_no_part(case.name, &s.dir.0);
        s.assert_tmp_empty(case.name);
        fs::remove_file(&fifo).unwrap();
    }
}

// ---------------------------------------------------------------------------------------------
// 4. `-` and /dev/stdout

#[test]
fn dash_is_standard_output_for_approx_and_refused_by_name_elsewhere() {
    let s = Scene::new("dash");
    let csv = cases()[0];
    let file = s.path("o.csv");
    assert_ok(&csv, &s.run(&s.args(&csv, &file)));
    let want = fs::read(&file).unwrap();
    let done = s.run(&s.args(&csv, "-"));
    assert_ok(&csv, &done);
    assert_eq!(done.stdout, want, "--out - writes the CSV to stdout");
    // Without --out, as before.
    let mut bare = s.args(&csv, "-");
    bare.truncate(bare.len() - 2);
    assert_eq!(s.run(&bare).stdout, want);
    // `-` has no extension: CSV, whatever else the run asks for.
    let done = s.run(&s.args(&cases()[3], "-"));
    assert_ok(&csv, &done);
    assert!(
        String::from_utf8_lossy(&done.stdout).starts_with("x,y,f,"),
        "--grid --out - is CSV"
    );

    for case in cases().iter().filter(|c| !(c.args[0] == "approx" && c.flag == "--out")) {
        let done = s.run(&s.args(case, "-"));
        assert_eq!(done.code, Some(2), "{}: {}", case.name, done.stderr);
        let line = done.stderr.lines().next().unwrap_or_default();
        assert!(
            done.stderr.lines().count() == 1 && line.starts_with(&format!("ksph: error: {} -: ", case.flag)),
            "{}: one message naming the flag: {}",
            case.name,
            done.stderr
        );
        assert!(done.stdout.is_empty(), "{}: refused before any output", case.name);
    }
    assert!(!s.dir.0.join("-").exists(), "a file named - was written");
}

#[test]
fn dev_stdout_writes_through_to_whatever_stdout_is() {
    let s = Scene::new("devstdout");
    for case in cases() {
        // A link named for the format, through /dev/stdout to this process's descriptor 1.
        let link = s.dir.0.join(format!("so.{}", case.ext));
        symlink("/dev/stdout", &link).unwrap();
        let args = s.args(&case, link.to_str().unwrap());

        // A pipe.
        let done = s.run(&args);
        assert_ok(&case, &done);
        let mut bytes = done.stdout;
        if case.kind == Kind::Csv || case.flag == "--image" {
            // approx --image without --out also writes its CSV to stdout, after the map.
            bytes.truncate(bytes.len() - if case.flag == "--image" { csv_len(&s) } else { 0 });
        } else if case.args[0] != "approx" {
            // tradeoff and audit print their report first.
            bytes = tail_from(&bytes, case.kind);
        }
        assert_complete(&case, &bytes);

        // A file opened for appending (`>>`): the old bytes stay, the output follows them.
        let out = s.dir.0.join(format!("appended.{}", case.ext));
        fs::write(&out, PREVIOUS).unwrap();
        let inode = fs::metadata(&out).unwrap().ino();
        let mut command = s.command(&args);
        command.stdout(OpenOptions::new().append(true).open(&out).unwrap());
        let done = run(command, &args);
        assert_ok(&case, &done);
        let written = fs::read(&out).unwrap();
        assert!(
            written.starts_with(PREVIOUS.as_bytes()),
            "{}: the appended-to file's old bytes",
            case.name
        );
        assert_eq!(
            fs::metadata(&out).unwrap().ino(),
            inode,
            "{}: stdout's file was replaced",
            case.name
        );
        if case.args[0] == "approx" && case.flag == "--out" {
            assert_complete(&case, &written[PREVIOUS.len()..]);
        }
        fs::remove_file(&out).unwrap();
        fs::remove_file(&link).unwrap();
        s.assert_tmp_empty(case.name);
    }
}

/// The length of the CSV `approx --grid 40x40` writes to stdout.
fn csv_len(s: &Scene) -> usize {
    let case = cases()[3];
    let mut args = s.args(&case, "-");
    args.truncate(args.len() - 2);
    s.run(&args).stdout.len()
}

/// The output at the end of a report: from the start of its format's first bytes.
fn tail_from(bytes: &[u8], kind: Kind) -> Vec<u8> {
    let start: &[u8] = match kind {
        Kind::TradeoffCsv => b"label,kernel,",
        Kind::Json => b"\n{",
        Kind::Svg => b"<svg",
        Kind::Vtu => b"<?xml",
        _ => b"",
    };
    let at = bytes.windows(start.len()).position(|w| w == start).unwrap_or(0);
    let at = if kind == Kind::Json { at + 1 } else { at };
    bytes[at..].to_vec()
}

// ---------------------------------------------------------------------------------------------
// 5. A reader that went away

/// Runs ksph with stdout a pipe whose reading end is already closed: status 141, nothing on
/// stderr, no temporary left in the scene's folders.
#[track_caller]
fn assert_quiet_on_closed_pipe(s: &Scene, args: &[String]) {
    let mut command = s.command(args);
    command.stdout(Stdio::piped()).stderr(Stdio::piped());
    let mut child = command.spawn().expect("the ksph binary runs");
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(141), "{args:?}: exit status; stderr:\n{stderr}");
    assert_eq!(stderr, "", "{args:?}: nothing on stderr");
    assert_no_part(&format!("{args:?}"), &s.dir.0);
    s.assert_tmp_empty(&format!("{args:?}"));
}

#[test]
fn a_closed_pipe_ends_every_subcommand_quietly_with_status_141() {
    let s = Scene::new("pipe");
    let strings = |a: &[&str]| a.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    assert_quiet_on_closed_pipe(&s, &strings(&["demo"]));
    assert_quiet_on_closed_pipe(&s, &[]);
    let csv = cases()[0];
    let mut bare = s.args(&csv, "-");
    bare.truncate(bare.len() - 2);
    assert_quiet_on_closed_pipe(&s, &bare);
    assert_quiet_on_closed_pipe(&s, &s.args(&csv, "-"));
    assert_quiet_on_closed_pipe(&s, &s.args(&csv, "/dev/stdout"));
    // Formats copied through from a temporary at the end: the temporary goes too.
    for case in cases().iter().filter(|c| c.args[0] == "approx" && c.kind != Kind::Csv) {
        let link = s.dir.0.join(format!("so.{}", case.ext));
        symlink("/dev/stdout", &link).unwrap();
        assert_quiet_on_closed_pipe(&s, &s.args(case, link.to_str().unwrap()));
        fs::remove_file(&link).unwrap();
    }
    // The reports on stdout; the files opened before them are not left half-made.
    let tradeoff = cases().into_iter().find(|c| c.name == "tradeoff --out csv").unwrap();
    let mut args = s.args(&tradeoff, &s.path("t.csv"));
    args.extend(["--plot".into(), s.path("t.svg")]);
    assert_quiet_on_closed_pipe(&s, &args);
    let audit = cases().into_iter().find(|c| c.name == "audit --vtu").unwrap();
    let mut args = s.args(&audit, &s.path("a.vtu"));
    assert_quiet_on_closed_pipe(&s, &args);
    args.push("--json".into());
    assert_quiet_on_closed_pipe(&s, &args);
    for name in ["t.csv", "t.svg", "a.vtu"] {
        assert!(
            !s.dir.0.join(name).exists(),
            "{name} was written although the run ended early"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 6. A full disk and a read-only folder, in private mount namespaces

/// Mounts a 64 KiB tmpfs on `$1` in a private mount namespace, writes the previous file `$2`,
/// then (`$4`) fills all but one 4 KiB page (`full`) or remounts it read-only (`ro`), runs the
/// command after the fourth argument and records what happened in `$3`.
const SCRIPT: &str = r#"set -e
m=$1; name=$2; res=$3; mode=$4; shift 4
mount -t tmpfs -o size=64k ksph-test "$m"
printf 'previous\n' > "$m/$name"
if [ "$mode" = full ]; then
    dd if=/dev/zero of="$m/fill" bs=4096 count=14 2>/dev/null
else
    mount -o remount,ro "$m"
fi
touch "$res/ready"
set +e
"$@" >/dev/null 2>"$res/stderr"
echo $? > "$res/code"
ls -A "$m" > "$res/listing"
cat "$m/$name" > "$res/previous"
"#;

/// What became of a run on a bad disk.
struct BadDisk {
    done: Done,
    /// The names on the mount afterwards.
    listing: Vec<String>,
    /// The previous file's content afterwards.
    previous: String,
}

/// Runs `case` in a private mount namespace with a full (`full`) or read-only (`ro`) tmpfs,
/// writing to `o.EXT` on it, or (`dest`) elsewhere with the tmpfs as `TMPDIR`.
fn on_a_bad_disk(s: &Scene, case: &Case, mode: &str, dest: Option<&str>) -> BadDisk {
    let mount = s.dir.0.join("m");
    let res = s.dir.0.join(format!("res-{mode}"));
    let _ = fs::remove_dir_all(&res);
    fs::create_dir_all(&mount).unwrap();
    fs::create_dir_all(&res).unwrap();
    let name = format!("o.{}", case.ext);
    let on_mount = mount.join(&name);
    let (dest, tmp) = match dest {
        Some(d) => (d.to_string(), mount.clone()),
        None => (on_mount.to_str().unwrap().to_string(), s.dir.0.join("tmp")),
    };
    let out = Command::new("unshare")
        .args(["-m", "sh", "-c", SCRIPT, "sh"])
        .arg(&mount)
        .arg(&name)
        .arg(&res)
        .arg(mode)
        .arg(KSPH)
        .args(s.args(case, &dest))
        .env("TMPDIR", tmp)
        .env("HDF5_USE_FILE_LOCKING", "FALSE")
        .current_dir(&s.dir.0)
        .stdin(Stdio::null())
        .output()
        .expect("unshare runs");
    assert!(
        res.join("ready").exists(),
        "unshare -m / mount failed (these tests need root and mount namespaces): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Lossy: a defect may have put a binary file where the previous text was.
    let read = |f: &str| String::from_utf8_lossy(&fs::read(res.join(f)).unwrap()).into_owned();
    let done = Done {
        code: read("code").trim().parse().ok(),
        stdout: Vec::new(),
        stderr: read("stderr"),
    };
    assert!(
        !done.stderr.contains("panicked"),
        "{}: ksph panicked:\n{}",
        case.name,
        done.stderr
    );
    BadDisk {
        done,
        listing: read("listing").lines().map(String::from).collect(),
        previous: read("previous"),
    }
}

#[test]
#[ignore = "needs root (mknod, mount namespaces); .ci/run runs it (--include-ignored)"]
fn a_full_disk_fails_with_one_message_and_leaves_the_old_file() {
    let s = Scene::new("full");
    for case in cases() {
        let bad = on_a_bad_disk(&s, &case, "full", None);
        let dest = s.dir.0.join("m").join(format!("o.{}", case.ext));
        assert_one_error(
            case.name,
            &bad.done,
            &format!(
                "ksph: error: cannot write {}: No space left on device (os error 28)",
                dest.display()
            ),
        );
        assert_eq!(bad.previous, PREVIOUS, "{}: the old file is intact", case.name);
        assert_eq!(
            bad.listing,
            ["fill".to_string(), format!("o.{}", case.ext)],
            "{}: no temporary",
            case.name
        );
        s.assert_tmp_empty(case.name);
    }
}

#[test]
#[ignore = "needs root (mknod, mount namespaces); .ci/run runs it (--include-ignored)"]
fn a_full_temporary_folder_fails_a_copied_through_output_with_one_message() {
    // Formats that need a real file go to a device through a temporary in TMPDIR: here a full
    // disk. The device is left as it was, and so is TMPDIR.
    let s = Scene::new("fulltmp");
    for case in cases().iter().filter(|c| matches!(c.ext, "npz" | "npy" | "h5")) {
        let null = s.path(&format!("null.{}", case.ext));
        sh("mknod", &[&null, "c", "1", "3"]);
        let bad = on_a_bad_disk(&s, case, "full", Some(&null));
        assert_one_error(
            case.name,
            &bad.done,
            &format!("ksph: error: cannot write {null}: No space left on device (os error 28)"),
        );
        assert_eq!(
            bad.listing,
            ["fill".to_string(), format!("o.{}", case.ext)],
            "{}: a temporary left",
            case.name
        );
        assert!(
            fs::symlink_metadata(&null).unwrap().file_type().is_char_device(),
            "{}",
            case.name
        );
        fs::remove_file(&null).unwrap();
    }
}

#[test]
#[ignore = "needs root (mknod, mount namespaces); .ci/run runs it (--include-ignored)"]
fn a_read_only_folder_fails_with_one_message_and_leaves_the_old_file() {
    let s = Scene::new("readonly");
    for case in cases() {
        let bad = on_a_bad_disk(&s, &case, "ro", None);
        let dest = s.dir.0.join("m").join(format!("o.{}", case.ext));
        assert_one_error(
            case.name,
            &bad.done,
            &format!(
                "ksph: error: cannot write {}: Read-only file system (os error 30)",
                dest.display()
            ),
        );
        assert_eq!(bad.previous, PREVIOUS, "{}: the old file is intact", case.name);
        assert_eq!(bad.listing, [format!("o.{}", case.ext)], "{}: no temporary", case.name);
    }
}
