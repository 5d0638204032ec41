//! The `ksph` command line's tests, run as a user runs it (the built binary on files in a
//! temporary folder): one binary, a module per subcommand (`approx`, `demo`, `tradeoff`,
//! `audit`), `general` for what holds whatever the subcommand, `laplacian` for `--derivs laplacian`, `accuracy_helpers` for
//! `--refine` and `--fallback` with the library calls behind them, `trust` for the amplification
//! indicator, `--lambda-max`, `--support adaptive` and `--refine data` (issue 10) in every
//! subcommand, `snapshots` (HDF5 layouts written here, `.npz`, bad snapshots) and `real_snapshot`
//! (PySPH's output, `tests/data/`) with the `hdf5` feature, `grid` (grids, slices, arrays, maps),
//! `inputs` (`--fields`, `--type`), `npz_io` (`.npz` stored or `--compress-npz`, array orders), `content` (input formats by content, not name), `periodic` for `--periodic --box`, `fast_gauss` for
//! `--fast-gauss` in `approx` and `tradeoff` (issue 15), `mpi` for `mpirun -np P ksph
//! approx` (feature `mpi`), `vector`
//! for `--vector` and the vector operators, `output_safety` for where every output goes (files,
//! symlinks, devices, FIFOs, `-`, closed pipes, full and read-only disks: issue 20), and one process runner with the shared CSV and neighbourhood
//! helpers (`util`).

mod accuracy_helpers;
mod advice;
mod approx;
mod audit;
// The library's shared test helpers: this crate uses only some of them.
#[allow(dead_code)]
#[path = "../../tests/common/mod.rs"]
mod common;
mod content;
mod demo;
mod fast_gauss;
mod general;
mod grid;
mod inputs;
mod laplacian;
#[cfg(feature = "mpi")]
mod mpi;
mod mpi_identity;
mod npz_io;
mod output_safety;
mod periodic;
mod readme;
#[cfg(feature = "hdf5")]
mod real_snapshot;
#[cfg(feature = "hdf5")]
mod snapshots;
#[cfg(feature = "hdf5")]
mod taylor_green_trust;
mod tradeoff;
mod trust;
mod util;
mod vector;
