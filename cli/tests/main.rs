//! The `ksph` command line's tests, run as a user runs it (the built binary on files in a
//! temporary folder): one binary, a module per subcommand (`approx`, `demo`, `tradeoff`,
//! `audit`), `general` for what holds whatever the subcommand, `laplacian` for `--derivs laplacian`, `accuracy_helpers` for
//! `--refine` and `--fallback` with the library calls behind them, `periodic` for `--periodic
//! --box`, `vector` for `--vector` and the vector operators, and one process runner with
//! the shared CSV and neighbourhood helpers (`util`).

mod accuracy_helpers;
mod approx;
mod audit;
#[path = "../../tests/common/mod.rs"]
mod common;
mod demo;
mod general;
mod laplacian;
mod periodic;
mod tradeoff;
mod util;
mod vector;
