//! The scale study of issue 12 (docs/formats.md, "Scale"): writes a 3-D SWIFT-layout snapshot of
//! N particles (default 10⁷; a jittered lattice with masses, densities, SWIFT smoothing lengths
//! and one field) and the same particles as a CSV, runs `ksph approx` at order 2 on each (every
//! derivative of the field at every particle, written back as HDF5 and CSV) with
//! `KSPH_TIMINGS=1`, and prints the read / evaluate / write split and the peak resident memory
//! against the budget: the input arrays (coordinates, m, ρ, h, the field: 56 B per particle),
//! the output arrays (10 derivatives, rcond, status: 89 B) and 200 B per particle. The process's
//! fixed memory (binary, HDF5 library, threads), measured on 10³ particles, is set aside.
//!
//! ```sh
//! cargo bench -p ksph-cli --bench snapshot_scale                 # N = 10⁷ (about 6 GB of files in /tmp)
//! cargo bench -p ksph-cli --bench snapshot_scale -- 100000 /tmp/s  # a quick check
//! ```
//!
//! Arguments: N, then the folder for the files (default `/tmp/ksph-scale`; the files are removed
//! at the end unless `KSPH_KEEP=1`). Timings from a loaded machine are not worth publishing.

use ksph::KernelKind;
use ksph::scene::SplitMix64;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::process::Command;
use std::time::Instant;

/// Input bytes per particle: coordinates (3 × 8), m, ρ, h, the field (4 × 8).
const INPUT_BYTES: f64 = 56.0;
/// Output bytes per particle at order 2 in 3-D: 10 derivatives × 8, rcond 8, status 1.
const OUTPUT_BYTES: f64 = 89.0;
/// The allowance per particle beyond the input and output arrays.
const ALLOWANCE: f64 = 200.0;

struct Particles {
    coords: Vec<f64>,
    masses: Vec<f64>,
    densities: Vec<f64>,
    h: Vec<f64>,
    field: Vec<f64>,
}

/// A jittered `m³` lattice in the unit cube (`m = round(N^{1/3})`), SWIFT smoothing lengths
/// giving ksph's h = 1.6 Δx for the Wendland C4 kernel.
fn particles(n: usize) -> Particles {
    let m = (n as f64).cbrt().round().max(2.0) as usize;
    let n = m * m * m;
    let dx = 1.0 / m as f64;
    let mut rng = SplitMix64::new(7);
    let mut coords = Vec::with_capacity(3 * n);
    for k in 0..m {
        for j in 0..m {
            for i in 0..m {
                for c in [i, j, k] {
                    coords.push((c as f64 + 0.5 + 0.3 * (rng.uniform() - 0.5)) * dx);
                }
            }
        }
    }
    let to_swift = 2.0 * ksph::audit::second_moment(KernelKind::WendlandC4, 3).unwrap().sqrt();
    let field = coords
        .chunks_exact(3)
        .map(|p| (3.0 * p[0]).sin() * (2.0 * p[1]).cos() + p[2] * p[2])
        .collect();
    Particles {
        masses: vec![dx * dx * dx; n],
        densities: vec![1.0; n],
        h: vec![1.6 * dx * to_swift; n],
        field,
        coords,
    }
}

fn write_hdf5(p: &Particles, path: &Path) {
    let f = hdf5::File::create(path).unwrap();
    let header = f.create_group("Header").unwrap();
    header
        .new_attr::<f64>()
        .shape(3)
        .create("BoxSize")
        .unwrap()
        .write_raw(&[1.0, 1.0, 1.0])
        .unwrap();
    header
        .new_attr::<f64>()
        .create("Dimension")
        .unwrap()
        .write_scalar(&3.0)
        .unwrap();
    let code: hdf5::types::VarLenUnicode = "SWIFT".parse().unwrap();
    header
        .new_attr::<hdf5::types::VarLenUnicode>()
        .create("Code")
        .unwrap()
        .write_scalar(&code)
        .unwrap();
    let g = f.create_group("PartType0").unwrap();
    let n = p.masses.len();
    let coords = ndarray::ArrayView2::from_shape((n, 3), &p.coords).unwrap();
    g.new_dataset_builder().with_data(coords).create("Coordinates").unwrap();
    for (name, v) in [
        ("Masses", &p.masses),
        ("Densities", &p.densities),
        ("SmoothingLengths", &p.h),
        ("Field", &p.field),
    ] {
        g.new_dataset_builder().with_data(v.as_slice()).create(name).unwrap();
    }
}

fn write_csv(p: &Particles, path: &Path, factor: f64) {
    let mut out = BufWriter::new(std::fs::File::create(path).unwrap());
    let mut b = ryu::Buffer::new();
    writeln!(out, "x,y,z,vol,h,Field").unwrap();
    for i in 0..p.masses.len() {
        let c = &p.coords[3 * i..3 * i + 3];
        let row = [
            c[0],
            c[1],
            c[2],
            p.masses[i] / p.densities[i],
            p.h[i] * factor,
            p.field[i],
        ];
        let text: Vec<String> = row.iter().map(|&v| b.format(v).to_string()).collect();
        writeln!(out, "{}", text.join(",")).unwrap();
    }
    out.flush().unwrap();
}

/// Runs ksph with timings on; returns its timings line and the wall time.
fn run(args: &[&str]) -> (String, f64) {
    let start = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_ksph"))
        .args(args)
        .env("KSPH_TIMINGS", "1")
        .output()
        .expect("ksph runs");
    let wall = start.elapsed().as_secs_f64();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "ksph {args:?} failed:\n{stderr}");
    let line = stderr
        .lines()
        .find(|l| l.starts_with("ksph: timings: "))
        .expect("a timings line")
        .trim_start_matches("ksph: timings: ")
        .to_string();
    (line, wall)
}

/// The peak memory in MB from a timings line.
fn peak(line: &str) -> f64 {
    let at = line.find("peak memory ").unwrap() + "peak memory ".len();
    line[at..].trim_end_matches(" MB").parse().unwrap()
}

/// Writes `n` particles to `folder`, runs ksph on the HDF5 and the CSV copy, and returns the
/// particle count and the two timings lines.
fn study(n: usize, folder: &Path, keep: bool) -> (usize, [(String, f64); 2]) {
    std::fs::create_dir_all(folder).unwrap();
    let t = Instant::now();
    let p = particles(n);
    let n = p.masses.len();
    let snap = folder.join("snap.hdf5");
    let csv = folder.join("snap.csv");
    write_hdf5(&p, &snap);
    let factor = 1.0 / (2.0 * ksph::audit::second_moment(KernelKind::WendlandC4, 3).unwrap().sqrt());
    write_csv(&p, &csv, factor);
    drop(p);
    println!(
        "{n} particles written to {} in {:.1} s",
        folder.display(),
        t.elapsed().as_secs_f64()
    );
    let common = ["--order", "2", "--kernel", "wendland-c4"];
    let out_h5 = folder.join("out.h5");
    let out_csv = folder.join("out.csv");
    let h5 = run(&[
        &[
            "approx",
            "--particles",
            snap.to_str().unwrap(),
            "--fields",
            "Field",
            "--out",
            out_h5.to_str().unwrap(),
        ][..],
        &common,
    ]
    .concat());
    let csv_run = run(&[
        &[
            "approx",
            "--particles",
            csv.to_str().unwrap(),
            "--out",
            out_csv.to_str().unwrap(),
        ][..],
        &common,
    ]
    .concat());
    if !keep {
        for f in [&snap, &csv, &out_h5, &out_csv] {
            let _ = std::fs::remove_file(f);
        }
    }
    (n, [h5, csv_run])
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| a != "--bench").collect();
    let n: usize = args.first().map_or(10_000_000, |a| a.parse().expect("N"));
    let folder = std::path::PathBuf::from(args.get(1).map_or("/tmp/ksph-scale", String::as_str));
    let keep = std::env::var_os("KSPH_KEEP").is_some();
    // The process's fixed memory (the binary, the HDF5 library, thread stacks) is not per
    // particle: it is measured on 10³ particles and set aside.
    let (n0, base) = study(1000, &folder.join("baseline"), false);
    let (n, big) = study(n, &folder, keep);
    println!(
        "budget per particle: input {INPUT_BYTES} B + output {OUTPUT_BYTES} B + {ALLOWANCE} B = {} B",
        INPUT_BYTES + OUTPUT_BYTES + ALLOWANCE
    );
    for (i, name) in ["HDF5", "CSV"].iter().enumerate() {
        let (line, wall) = &big[i];
        let (p0, p) = (peak(&base[i].0), peak(line));
        let per = (p - p0) * 1e6 / (n - n0) as f64;
        println!(
            "{name:<5} {line}; wall {wall:.3} s; fixed {p0:.1} MB at {n0} particles; {per:.1} B per particle beyond it: {}",
            if per <= INPUT_BYTES + OUTPUT_BYTES + ALLOWANCE {
                "within the budget"
            } else {
                "OVER the budget"
            }
        );
    }
}
