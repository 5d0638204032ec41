//! `mpirun -np P ksph approx` against one process, byte for byte, for the options `mpi.rs` does
//! not cover: `--support adaptive` (fixed h and a neighbour count), `--refine data` (fixed and
//! per-particle h) and vector fields (`--vector` with `divergence` and `curl`, 2-D and 3-D,
//! open and periodic). The rank counts and the runner are `mpi.rs`'s (`KSPH_MPI_RANKS`, every
//! `mpirun` under `timeout`, every rank owning particles and holding ghosts). Feature `mpi`.
#![cfg(feature = "mpi")]

use super::mpi::{same_bytes, scene};

/// `mpi.rs`'s scene with a third field `w` (for a 3-D vector `f,g,w`).
fn with_w(csv: &str, dim: usize) -> String {
    let mut lines = csv.lines();
    let mut out = format!("{},w\n", lines.next().expect("a header"));
    for line in lines {
        let p: Vec<f64> = line.split(',').take(dim).map(|c| c.parse().unwrap()).collect();
        out += &format!("{line},{}\n", super::util::fmt(p[1] * p[dim - 1] - (2.0 * p[0]).cos()));
    }
    out
}

#[test]
fn adaptive_support_fixed_h_and_neighbour_count() {
    // A small h at order 2 (0.85 spacings): most targets fail and are grown.
    let csv = scene(2, 1500, None, 11);
    same_bytes(
        "adaptive2",
        &csv,
        &["--order", "2", "--h", "0.022", "--support", "adaptive"],
    );
    let csv = scene(3, 2000, None, 12);
    same_bytes(
        "adaptive3nb",
        &csv,
        &["--order", "2", "--neighbors", "14", "--support", "adaptive"],
    );
    same_bytes(
        "adaptive3p",
        &csv,
        &[
            "--order",
            "1",
            "--h",
            "0.09",
            "--support",
            "adaptive",
            "--periodic",
            "--box",
            "0,0,0:1,1,1",
        ],
    );
}

#[test]
fn refinement_against_the_data() {
    let csv = scene(2, 1500, None, 13);
    same_bytes("refine2", &csv, &["--order", "2", "--h", "0.06", "--refine", "data"]);
    let csv = scene(3, 2000, Some(0.1), 14);
    same_bytes("refine3pp", &csv, &["--order", "2", "--refine", "data"]);
    same_bytes(
        "refine2nb",
        &scene(2, 1500, None, 15),
        &[
            "--order",
            "2",
            "--neighbors",
            "20",
            "--refine",
            "data",
            "--periodic",
            "--box",
            "0,0:1,1",
        ],
    );
}

#[test]
fn vector_fields_divergence_and_curl() {
    let csv = scene(2, 1500, None, 16);
    let ops = ["--derivs", "value,divergence,curl"];
    same_bytes(
        "vector2",
        &csv,
        &[&["--order", "1", "--h", "0.06", "--vector", "vel=f,g"][..], &ops].concat(),
    );
    same_bytes(
        "vector2p",
        &csv,
        &[
            &[
                "--order",
                "2",
                "--h",
                "0.06",
                "--vector",
                "vel=f,g",
                "--periodic",
                "--box",
                "0,0:1,1",
            ][..],
            &ops,
        ]
        .concat(),
    );
    let csv = with_w(&scene(3, 2000, Some(0.1), 17), 3);
    same_bytes(
        "vector3pp",
        &csv,
        &[&["--order", "1", "--vector", "vel=f,g,w"][..], &ops].concat(),
    );
    let csv = with_w(&scene(3, 2000, None, 18), 3);
    same_bytes(
        "vector3nb",
        &csv,
        &[
            &["--order", "1", "--neighbors", "30", "--vector", "vel=f,g,w"][..],
            &ops,
        ]
        .concat(),
    );
}
