//! The `ksph` command line's tests, run as a user runs it (the built binary on files in a
//! temporary folder): one binary, a module per subcommand, one process runner (`util`).

mod accuracy_helpers;
mod approx;
mod audit;
#[path = "../../tests/common/mod.rs"]
mod common;
mod laplacian;
mod tradeoff;
mod util;
