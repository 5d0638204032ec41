//! The command line's arguments: one clap struct per subcommand, the groups they share
//! (`shared`), and the help texts built from the library's defaults. Nothing here reads a file.

pub mod approx;
pub mod audit;
pub mod checks;
pub mod grid;
pub mod input;
pub mod shared;
pub mod tradeoff;

pub use approx::ApproxArgs;
pub use audit::AuditArgs;
pub use tradeoff::TradeoffArgs;

/// The help of `--lambda-max`, shared by `approx` and `audit`; `then` ends it (what the flag
/// does besides, in that subcommand).
pub fn lambda_max_help(then: &str) -> String {
    format!(
        "Targets whose amplification indicator Λ̂ (the lambda column) is above X are unstable_stencil \
         (X > 0, inf: never; corrected method only; default 10^(m+1) with m the highest derivative order computed: {} at order 1, {} at order 2){then}",
        ksph::system::default_lambda_max(1),
        ksph::system::default_lambda_max(2)
    )
}

pub fn rcond_min_help() -> String {
    format!(
        "Targets whose reciprocal condition number is below X are ill_conditioned (X in [0, 1); default {:e})",
        ksph::system::DEFAULT_RCOND_MIN
    )
}
