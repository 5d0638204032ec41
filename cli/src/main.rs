//! The `ksph` command-line tool, so that the library can be used on CSV files without writing
//! Rust: `ksph approx` evaluates fields and their derivatives, `ksph demo` (also `ksph` alone)
//! shows the method on a built-in scene, `ksph tradeoff` measures what each order and kernel
//! costs and buys, `ksph audit` checks a layout's polynomial reproduction.
//!
//! This file parses and dispatches. The rooms, each importing only those listed before it:
//! `failure` (the one error type), `flags` (clap's argument groups and what they name),
//! `input` (particle files, snapshots, targets, grids, the box), `tradeoff_model` (what `ksph
//! tradeoff` measures, shared by the command and its writers), `output` (every writer: stdout,
//! files, figures, tables), `commands` (one module per subcommand). It is a crate of its own so
//! that the library carries none of its dependencies.

mod commands;
mod failure;
mod flags;
mod input;
mod output;
mod tradeoff_model;

use clap::{Parser, Subcommand};
use commands::{approx, audit, demo, tradeoff};
use failure::{EXIT_BAD_INPUT, Failure};
use flags::{ApproxArgs, AuditArgs, TradeoffArgs};
use std::process::ExitCode;

/// Corrected SPH: fields and every derivative up to order k on scattered particles.
#[derive(Parser, Debug)]
#[command(name = "ksph", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Evaluate the fields of a particle file and their derivatives at targets.
    ///
    /// P.csv has a header with coordinate columns x (1-D), x,y (2-D) or x,y,z (3-D), an optional
    /// `vol` (volumes, default 1) and `h` (per-particle smoothing lengths); every other column is
    /// a field. A .npz holds the same arrays; an HDF5 snapshot of SWIFT, GADGET or PySPH gives
    /// volumes m/ρ, its smoothing lengths converted to ksph's h, and the --fields datasets
    /// (docs/formats.md). The output has the target coordinates, for each field F the columns F,
    /// F_x, F_y, F_xx, F_xy, … (docs/method.md §6), or only those --derivs names, then `rcond`,
    /// `lambda`, `h_used` (only with --support adaptive), `order_used` (only with --fallback
    /// lower-order) and `status`.
    #[command(after_long_help = flags::approx::AFTER_HELP)]
    Approx(Box<ApproxArgs>),
    /// Run Franke's function on 10⁴ Halton points through plain and corrected SPH and print the
    /// errors and timings (the default when no subcommand is given).
    Demo,
    /// Measure what plain SPH and each order cost and buy, per kernel, on a synthetic scene.
    ///
    /// Plain SPH and orders 0..K per kernel: time per target (search, assembly + solve, apply)
    /// and errors of f, ∇f, the Hessian and the Laplacian in the interior and the boundary band,
    /// convergence rates over a resolution sequence, and the cheapest configuration that meets a
    /// tolerance (--want).
    #[command(after_long_help = flags::tradeoff::AFTER_HELP)]
    Tradeoff(TradeoffArgs),
    /// Audit whether a particle layout reproduces polynomials to the order asked for.
    ///
    /// Per monomial, the scaled reproduction errors of the value and every derivative; the
    /// distribution of rcond; the statuses; the moment defects of the uncorrected kernel.
    #[command(after_long_help = flags::audit::AFTER_HELP)]
    Audit(AuditArgs),
}

/// Parses the command line and runs the subcommand.
fn main() -> ExitCode {
    // `exit` prints clap's message and exits 2 for usage errors, 0 for --help and --version.
    let cli = Cli::try_parse().unwrap_or_else(|e| e.exit());
    let result = match cli.command {
        Some(Command::Approx(args)) => approx::run(&args),
        Some(Command::Demo) | None => demo::run(),
        Some(Command::Tradeoff(args)) => tradeoff::run(&args),
        Some(Command::Audit(args)) => audit::run(&args),
    };
    match result {
        Ok(code) => code,
        Err(Failure(message)) => {
            eprintln!("ksph: error: {message}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}
