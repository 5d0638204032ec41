//! `mpirun -np P ksph approx` (feature `mpi`, docs/distributed.md): the output file is byte for
//! byte the single-process one, for fixed h, per-particle h and `--neighbors`, open and periodic
//! boxes, 2-D and 3-D; and a rank that fails (bad input on one rank, a panic, a killed process)
//! ends the job non-zero with one message and no output file.
//!
//! The rank counts come from `KSPH_MPI_RANKS` (default `1,2,3,4`; `.ci/run` uses `2,4`). Every
//! `mpirun` runs under `timeout`: a rank that hangs would otherwise hang the test. The runs are
//! serialised (each already oversubscribes the machine).

use super::util::{Dir, fmt};
use std::process::Command;
use std::sync::Mutex;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn ranks() -> Vec<usize> {
    std::env::var("KSPH_MPI_RANKS")
        .unwrap_or_else(|_| "1,2,3,4".into())
        .split(',')
        .map(|s| s.trim().parse().expect("KSPH_MPI_RANKS: comma-separated rank counts"))
        .collect()
}

struct MpiRun {
    code: Option<i32>,
    stderr: String,
}

/// `timeout 120 mpirun -np P ksph approx ARGS` with the timings report on.
fn mpirun(p: usize, args: &[&str], env: &[(&str, &str)]) -> MpiRun {
    let mut command = Command::new("timeout");
    command
        .args([
            "120",
            "mpirun",
            "--allow-run-as-root",
            "--oversubscribe",
            "--bind-to",
            "none",
            "-np",
        ])
        .arg(p.to_string())
        .arg(env!("CARGO_BIN_EXE_ksph"))
        .arg("approx")
        .args(args)
        .env("KSPH_TIMINGS", "1")
        .stdin(std::process::Stdio::null());
    for (k, v) in env {
        command.env(k, v);
    }
    let out = command.output().expect("timeout and mpirun run (OpenMPI installed)");
    MpiRun {
        code: out.status.code(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// The single-process run (no launcher variables: `ksph` does not initialise MPI).
fn single(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ksph"))
        .arg("approx")
        .args(args)
        .stdin(std::process::Stdio::null())
        .output()
        .expect("ksph runs")
}

/// `(owned, ghosts)` per rank from the timings report.
fn per_rank(stderr: &str) -> Vec<(usize, usize)> {
    stderr
        .lines()
        .filter_map(|l| l.strip_prefix("ksph: rank "))
        .map(|l| {
            let words: Vec<&str> = l.split_whitespace().collect();
            (words[1].parse().unwrap(), words[3].parse().unwrap())
        })
        .collect()
}

/// Uniform pseudo-random points in the unit box (a fixed LCG: the same scene every run), with
/// two fields and, if `with_h`, smoothing lengths between `h` and `1.5 h`.
pub(crate) fn scene(dim: usize, n: usize, with_h: Option<f64>, seed: u64) -> String {
    let mut state = seed;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut header: Vec<&str> = ["x", "y", "z"][..dim].to_vec();
    if with_h.is_some() {
        header.push("h");
    }
    header.extend(["f", "g"]);
    let mut text = header.join(",") + "\n";
    for _ in 0..n {
        let p: Vec<f64> = (0..dim).map(|_| next()).collect();
        let mut row: Vec<String> = p.iter().map(|&v| fmt(v)).collect();
        if let Some(h) = with_h {
            row.push(fmt(h * (1.0 + 0.5 * next())));
        }
        row.push(fmt((3.0 * p[0]).sin() + p.iter().sum::<f64>()));
        row.push(fmt(p[0] * p[dim - 1] * p[dim - 1]));
        text += &(row.join(",") + "\n");
    }
    text
}

/// Runs `args` as one process and under `mpirun` at every rank count, and requires the same
/// bytes; for more than one rank, every rank must own particles and hold ghosts (a run that left
/// everything on one rank would be identical trivially).
pub(crate) fn same_bytes(name: &str, csv: &str, args: &[&str]) {
    let dir = Dir::new(name);
    let particles = dir.write("p.csv", csv);
    same_output(name, &dir, &particles, args);
}

/// [`same_bytes`] on a particle file already written.
fn same_output(name: &str, dir: &Dir, particles: &str, args: &[&str]) {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let particles = particles.to_string();
    let want_path = dir.path("single.csv");
    let mut full: Vec<&str> = vec!["--particles", &particles, "--out", &want_path];
    full.extend(args);
    if !args.contains(&"--kernel") {
        full.extend(["--kernel", "wendland-c4"]);
    }
    let out = single(&full);
    assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
    let want = std::fs::read(&want_path).unwrap();
    for p in ranks() {
        let got_path = dir.path(&format!("mpi{p}.csv"));
        let mut full: Vec<&str> = vec!["--particles", &particles, "--out", &got_path];
        full.extend(args);
        if !args.contains(&"--kernel") {
            full.extend(["--kernel", "wendland-c4"]);
        }
        let run = mpirun(p, &full, &[]);
        assert_eq!(run.code, Some(0), "{name}, {p} ranks:\n{}", run.stderr);
        let got = std::fs::read(&got_path).unwrap();
        if got != want {
            let first = got
                .iter()
                .zip(&want)
                .position(|(a, b)| a != b)
                .unwrap_or(got.len().min(want.len()));
            let line = want[..first].iter().filter(|&&c| c == b'\n').count() + 1;
            panic!("{name}, {p} ranks: the output differs from one process's, first at line {line}");
        }
        let stats = per_rank(&run.stderr);
        assert_eq!(
            stats.len(),
            p,
            "{name}, {p} ranks: one report per rank:\n{}",
            run.stderr
        );
        if p > 1 {
            assert!(
                stats.iter().all(|&(owned, ghosts)| owned > 0 && ghosts > 0),
                "{name}, {p} ranks: every rank owns particles and holds ghosts: {stats:?}"
            );
        }
    }
}

const ORDER: [&str; 2] = ["--order", "2"];

#[test]
fn fixed_h_2d_open_and_periodic() {
    let csv = scene(2, 1500, None, 1);
    same_bytes("fixed2", &csv, &[&ORDER[..], &["--h", "0.06"]].concat());
    same_bytes(
        "fixed2p",
        &csv,
        &[&ORDER[..], &["--h", "0.06", "--periodic", "--box", "0,0:1,1"]].concat(),
    );
}

#[test]
fn fixed_h_3d_open_and_periodic() {
    let csv = scene(3, 2000, None, 2);
    same_bytes("fixed3", &csv, &[&ORDER[..], &["--h", "0.13"]].concat());
    same_bytes(
        "fixed3p",
        &csv,
        &[&ORDER[..], &["--h", "0.13", "--periodic", "--box", "0,0,0:1,1,1"]].concat(),
    );
}

#[test]
fn per_particle_h_2d_and_3d_open_and_periodic() {
    let csv = scene(2, 1500, Some(0.045), 3);
    same_bytes("pp2", &csv, &ORDER);
    same_bytes(
        "pp2p",
        &csv,
        &[&ORDER[..], &["--periodic", "--box", "0,0:1,1"]].concat(),
    );
    let csv = scene(3, 2000, Some(0.1), 4);
    same_bytes("pp3", &csv, &ORDER);
    same_bytes(
        "pp3p",
        &csv,
        &[&ORDER[..], &["--periodic", "--box", "0,0,0:1,1,1"]].concat(),
    );
}

#[test]
fn neighbour_count_2d_and_3d_open_and_periodic() {
    let csv = scene(2, 1500, None, 5);
    same_bytes("nb2", &csv, &[&ORDER[..], &["--neighbors", "24"]].concat());
    same_bytes(
        "nb2p",
        &csv,
        &[&ORDER[..], &["--neighbors", "24", "--periodic", "--box", "0,0:1,1"]].concat(),
    );
    let csv = scene(3, 2000, None, 6);
    same_bytes("nb3", &csv, &[&ORDER[..], &["--neighbors", "40"]].concat());
    same_bytes(
        "nb3p",
        &csv,
        &[&ORDER[..], &["--neighbors", "40", "--periodic", "--box", "0,0,0:1,1,1"]].concat(),
    );
}

/// The derivative subsets, the fallback and the lambda column go through the same path.
#[test]
fn requests_fallback_and_lambda() {
    let csv = scene(2, 1500, None, 7);
    same_bytes(
        "req",
        &csv,
        &[
            "--derivs",
            "gradient,laplacian",
            "--h",
            "0.05",
            "--lambda",
            "--fallback",
            "lower-order",
        ],
    );
}

/// An HDF5 snapshot (PySPH's Taylor–Green vortex, per-particle h) read as hyperslabs of rows.
#[cfg(feature = "hdf5")]
#[test]
fn hdf5_snapshot_read_as_hyperslabs() {
    let dir = Dir::new("hdf5");
    let file = format!("{}/tests/data/taylor_green_nx30.hdf5", env!("CARGO_MANIFEST_DIR"));
    same_output(
        "tg30",
        &dir,
        &file,
        &["--fields", "u,v", "--order", "2", "--kernel", "quintic-spline"],
    );
}

/// More ranks than rows: ranks with an empty share, or owning nothing, still take part (fixed h,
/// per-particle h, and a neighbour count that takes every particle).
#[test]
fn ranks_without_particles() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = Dir::new("empty");
    let p = dir.write("p.csv", scene(2, 3, Some(0.5), 10));
    let cases: [&[&str]; 3] = [&["--h", "0.7"], &[], &["--neighbors", "2"]];
    for (k, extra) in cases.iter().enumerate() {
        let want_path = dir.path(&format!("single{k}.csv"));
        let mut args = vec![
            "--particles",
            &p,
            "--kernel",
            "wendland-c4",
            "--order",
            "0",
            "--out",
            &want_path,
        ];
        args.extend(*extra);
        let out = single(&args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let got_path = dir.path(&format!("mpi{k}.csv"));
        let mut args = vec![
            "--particles",
            &p,
            "--kernel",
            "wendland-c4",
            "--order",
            "0",
            "--out",
            &got_path,
        ];
        args.extend(*extra);
        let run = mpirun(4, &args, &[]);
        assert_eq!(run.code, Some(0), "{extra:?}:\n{}", run.stderr);
        assert_eq!(
            std::fs::read(&got_path).unwrap(),
            std::fs::read(&want_path).unwrap(),
            "{extra:?}"
        );
        let stats = per_rank(&run.stderr);
        assert!(
            stats.iter().any(|&(owned, _)| owned == 0),
            "{extra:?}: a rank without particles: {stats:?}"
        );
    }
}

/// How the last rank's bad cell, a panic and a killed rank end: non-zero, the message once, no
/// output file (only, after a kill, rank 0's hidden `.NAME.*.part` temporary may remain).
#[test]
fn a_failing_rank_ends_the_job_without_output() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = Dir::new("faults");
    let mut csv = scene(2, 600, None, 8);
    // A bad cell on the last line: the last rank's share.
    let lines = csv.lines().count();
    csv += "0.5,zero,1,1\n";
    let bad = dir.write("bad.csv", &csv);
    let out = dir.path("out.csv");
    let args = [
        "--particles",
        &bad,
        "--kernel",
        "wendland-c4",
        "--order",
        "2",
        "--h",
        "0.08",
        "--out",
        &out,
    ];
    let run = mpirun(3, &args, &[]);
    assert_eq!(run.code, Some(2), "{}", run.stderr);
    let needle = format!("line {}, column 2 (y)", lines + 1);
    assert_eq!(run.stderr.matches("ksph: error:").count(), 1, "{}", run.stderr);
    assert!(
        run.stderr.contains(&needle) && run.stderr.contains("\"zero\" is not a number"),
        "{}",
        run.stderr
    );
    assert!(!std::path::Path::new(&out).exists());

    let good = dir.write("good.csv", scene(2, 600, None, 8));
    let args = [
        "--particles",
        &good,
        "--kernel",
        "wendland-c4",
        "--order",
        "2",
        "--h",
        "0.08",
        "--out",
        &out,
    ];
    for fault in ["panic@1", "kill@1"] {
        let run = mpirun(2, &args, &[("KSPH_MPI_FAULT", fault)]);
        assert!(
            run.code.is_some_and(|c| c != 0 && c != 124),
            "{fault}: exit {:?}\n{}",
            run.code,
            run.stderr
        );
        assert!(!std::path::Path::new(&out).exists(), "{fault}: an output file was left");
        if fault.starts_with("panic") {
            assert!(run.stderr.contains("rank 1 panicked"), "{}", run.stderr);
        }
    }
    // And the same file without a fault is written.
    let run = mpirun(2, &args, &[]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    assert!(std::path::Path::new(&out).exists());
}

/// What the distributed run does not take yet is refused by name, on every rank alike.
#[test]
fn unsupported_flags_are_refused() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = Dir::new("unsupported");
    let p = dir.write("p.csv", scene(2, 50, None, 9));
    let run = mpirun(
        2,
        &[
            "--particles",
            &p,
            "--kernel",
            "wendland-c4",
            "--order",
            "1",
            "--h",
            "0.2",
        ],
        &[],
    );
    assert_eq!(run.code, Some(2));
    assert!(run.stderr.contains("give --out O.csv"), "{}", run.stderr);
    assert_eq!(run.stderr.matches("ksph: error:").count(), 1, "{}", run.stderr);
    // The fast Gauss transform does not run distributed: refused by name, no output.
    let out = dir.path("o.csv");
    refused(
        &[
            "--particles",
            &p,
            "--kernel",
            "gaussian-uncut",
            "--order",
            "1",
            "--h",
            "0.2",
            "--fast-gauss",
            "1e-8",
            "--out",
            &out,
        ],
        "--fast-gauss 1e-8 is not supported under MPI yet",
        &[&out],
    );
    // The map is drawn from every target at once: refused by name, nothing written.
    let map = dir.path("m.png");
    refused(
        &[
            "--particles",
            &p,
            "--kernel",
            "wendland-c4",
            "--order",
            "1",
            "--h",
            "0.2",
            "--grid",
            "8x8",
            "--image",
            &map,
            "--out",
            &out,
        ],
        "--image is not supported under MPI yet",
        &[&out, &map],
    );
}

/// `args` on 2 ranks fail with one message that contains `needle`, and write none of `outputs`.
fn refused(args: &[&str], needle: &str, outputs: &[&str]) {
    let run = mpirun(2, args, &[]);
    assert_eq!(run.code, Some(2), "{}", run.stderr);
    assert!(run.stderr.contains(needle), "{needle:?} missing from:\n{}", run.stderr);
    assert_eq!(run.stderr.matches("ksph: error:").count(), 1, "{}", run.stderr);
    for out in outputs {
        assert!(!std::path::Path::new(out).exists(), "{out} was written");
    }
}

/// `--targets`: each rank evaluates its rows of the targets file (points inside, on the edge of
/// and outside the particles' box, in no particular order), and the output is one process's,
/// byte for byte.
#[test]
fn targets_file_2d_and_3d() {
    for (dim, n, h) in [(2usize, 1500usize, "0.06"), (3, 2000, "0.12")] {
        let name = format!("targets{dim}");
        let dir = Dir::new(&name);
        let particles = dir.write("p.csv", scene(dim, n, None, 21 + dim as u64));
        let axes = ["x", "y", "z"];
        let mut text = axes[..dim].join(",") + "\n";
        let mut state = 7u64 + dim as u64;
        for _ in 0..777 {
            let row: Vec<String> = (0..dim)
                .map(|_| {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    // [-0.1, 1.1): some targets lie outside the particles' box.
                    fmt(-0.1 + 1.2 * (state >> 11) as f64 / (1u64 << 53) as f64)
                })
                .collect();
            text += &(row.join(",") + "\n");
        }
        let targets = dir.write("t.csv", text);
        same_output(
            &name,
            &dir,
            &particles,
            &["--order", "2", "--h", h, "--targets", &targets],
        );
        same_output(
            &format!("{name}p"),
            &dir,
            &particles,
            &[
                "--order",
                "1",
                "--h",
                h,
                "--targets",
                &targets,
                "--periodic",
                "--box",
                &format!("{}:{}", vec!["0"; dim].join(","), vec!["1"; dim].join(",")),
            ],
        );
    }
}

/// `--grid`: each rank evaluates its part of the grid's points, the grid spanning every rank's
/// particles (their global bounding box, or --extent, or the box), byte for byte one process's.
#[test]
fn grid_2d_and_sliced_3d() {
    let csv = scene(2, 1500, None, 31);
    same_bytes("grid2", &csv, &["--order", "2", "--h", "0.06", "--grid", "37x23"]);
    same_bytes(
        "grid2e",
        &csv,
        &[
            "--order",
            "1",
            "--h",
            "0.06",
            "--grid",
            "16x16",
            "--extent",
            "-0.2:1.2,0.1:0.9",
        ],
    );
    same_bytes(
        "grid2p",
        &csv,
        &[
            "--order",
            "2",
            "--h",
            "0.06",
            "--grid",
            "20x20",
            "--periodic",
            "--box",
            "0,0:1,1",
        ],
    );
    let csv = scene(3, 2000, None, 32);
    same_bytes(
        "grid3s",
        &csv,
        &["--order", "2", "--h", "0.12", "--grid", "15x17", "--slice", "z=0.5"],
    );
}
