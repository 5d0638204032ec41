//! The `ksph` command-line tool, so that the library can be used on CSV files without writing
//! Rust: `ksph approx` evaluates fields and their derivatives, `ksph demo` (also `ksph` alone)
//! shows the method on a built-in scene, `ksph tradeoff` measures what each order and kernel
//! costs and buys, `ksph audit` checks a layout's polynomial reproduction.
//!
//! This file holds the clap definitions, the dispatch to the subcommands, and the one way a bad
//! request is reported (`ksph: error: …` on stderr, exit status 2), so that every subcommand
//! fails alike. It is a crate of its own so that the library carries none of its dependencies.

mod approx;
mod audit;
mod box_flags;
mod csv_input;
mod csv_output;
mod demo;
mod plot;
mod progress;
mod table;
mod tradeoff;
mod vector_flags;

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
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
    /// Evaluate the fields of a particle CSV and their derivatives at targets.
    ///
    /// P.csv has a header with coordinate columns x (1-D), x,y (2-D) or x,y,z (3-D), an optional
    /// `vol` (volumes, default 1) and `h` (per-particle smoothing lengths); every other column is
    /// a field. The output has the target coordinates, for each field F the columns F, F_x, F_y,
    /// F_xx, F_xy, … (docs/method.md §6), or only those --derivs names, then `rcond`, `order_used`
    /// (only with --fallback lower-order) and `status`.
    #[command(after_long_help = APPROX_AFTER_HELP)]
    Approx(ApproxArgs),
    /// Run Franke's function on 10⁴ Halton points through plain and corrected SPH and print the
    /// errors and timings (the default when no subcommand is given).
    Demo,
    /// Measure what plain SPH and each order cost and buy, per kernel, on a synthetic scene.
    ///
    /// Plain SPH and orders 0..K per kernel: time per target (search, assembly + solve, apply)
    /// and errors of f, ∇f, the Hessian and the Laplacian in the interior and the boundary band,
    /// convergence rates over a resolution sequence, and the cheapest configuration that meets a
    /// tolerance (--want).
    #[command(after_long_help = tradeoff::AFTER_HELP)]
    Tradeoff(tradeoff::TradeoffArgs),
    /// Audit whether a particle layout reproduces polynomials to the order asked for.
    ///
    /// Per monomial, the scaled reproduction errors of the value and every derivative; the
    /// distribution of rcond; the statuses; the moment defects of the uncorrected kernel.
    #[command(after_long_help = audit::AFTER_HELP)]
    Audit(audit::AuditArgs),
}

const APPROX_AFTER_HELP: &str = "\
--derivs keeps only the rows of each system that the listed derivatives need (docs/method.md §5):
`--derivs gradient --order 2` writes F_x, F_y equal to those of a full order-2 run; without
--order the order is the highest one listed (1 for the gradient), which solves smaller systems
but is less accurate (error O(h^(k+1-|α|))). --derivs laplacian writes one column F_laplacian.

Vector fields (docs/method.md §11): `--vector vel=u,v --derivs divergence,curl` writes
vel_divergence (u_x + v_y) and vel_curl (v_x − u_y; in 3-D vel_curl_x, vel_curl_y, vel_curl_z);
gradient-tensor writes vel_grad_xx, vel_grad_xy (∂u/∂y), …, strain-rate vel_strain_xx,
vel_strain_xy ((u_y + v_x)/2), … for i ≤ j. A target where such a sum overflows is non_finite.

Periodic boxes (docs/method.md §11): `--periodic --box 0,0:1,1` makes the unit square periodic;
every particle must lie in the box (a particle outside is an error naming its line), targets may
lie anywhere (each stands for its image in the box). The kernel's support R·h must be at most
half the box length along every periodic axis, else the run is refused.

A target that is not ok (too_few_neighbors, ill_conditioned, non_finite) has empty derivative
cells; its rcond is still given (0 where no system was formed). Numbers are written in shortest
round-trip form; nan and inf are never written. A one-line summary of the statuses goes to stderr.

With --fallback lower-order, a column order_used (between rcond and status) gives the order each
target was solved at; a target rescued at a lower order is ok, with its rcond at that order and
empty cells for the derivatives above it, and the summary says how many were. A target that
fails at every order keeps its status, rcond and order_used at --order.

Exit status: 0 when the run completed (even if some targets are not ok), 1 with --strict when
any target is not ok (targets rescued by --fallback count as ok), 2 for bad input or usage (one message on stderr, nothing on stdout).";

fn rcond_min_help() -> String {
    format!(
        "Targets whose reciprocal condition number is below X are ill_conditioned (X in [0, 1); default {:e})",
        ksph::system::DEFAULT_RCOND_MIN
    )
}

/// The options of `ksph approx`.
#[derive(Args, Debug)]
pub struct ApproxArgs {
    /// Particle CSV: coordinates, optional `vol` and `h`, fields.
    #[arg(long, value_name = "P.csv")]
    pub particles: PathBuf,
    /// Target CSV: its coordinate columns are read, other columns ignored (default: the particles).
    #[arg(long, value_name = "T.csv")]
    pub targets: Option<PathBuf>,
    /// Highest derivative order k (optional with --derivs, which sets the least order that
    /// covers the requested derivatives; a higher K buys accuracy, a lower one is an error).
    #[arg(long, value_name = "K", required_unless_present = "derivs")]
    pub order: Option<u32>,
    /// Compute and write only these derivatives of every field, comma-separated: value (or f),
    /// gradient, hessian, laplacian, or a derivative's letters without the field name (x, y,
    /// xy, xxz; f_x, f_xy are accepted too). Columns in docs/method.md §6 order, each once, then
    /// F_laplacian (F_xx + F_yy + F_zz) if asked for. For the fields grouped by --vector:
    /// divergence, curl (or vorticity; a scalar in 2-D), gradient-tensor (∂u_i/∂x_j),
    /// strain-rate (its symmetric part), written per vector after every field's columns.
    #[arg(long, value_name = "LIST")]
    pub derivs: Option<String>,
    /// Kernel: gaussian, cubic-spline, quintic-spline, wendland-c2, wendland-c4, wendland-c6.
    // A string, not a clap enum, so that an unknown name gets the library's own message.
    #[arg(long, value_name = "NAME")]
    pub kernel: String,
    /// One smoothing length for every particle and target.
    // Values starting with '-' (`-1`, `-1e-3`) are taken as values so that they reach the
    // library's "must be > 0" check instead of being read as an unknown flag.
    #[arg(
        long = "h",
        value_name = "H",
        allow_hyphen_values = true,
        conflicts_with = "neighbours"
    )]
    pub h: Option<f64>,
    /// A per-target smoothing length that takes the N nearest particles.
    #[arg(long = "neighbors", value_name = "N", visible_alias = "neighbours")]
    pub neighbours: Option<usize>,
    /// Write the output here instead of stdout.
    #[arg(long, value_name = "O.csv")]
    pub out: Option<PathBuf>,
    /// Plain (uncorrected) SPH sums instead of the corrected method.
    #[arg(long)]
    pub plain: bool,
    // The default is the library's, so the help text is built from it.
    #[arg(long, value_name = "X", allow_hyphen_values = true, help = rcond_min_help())]
    pub rcond_min: Option<f64>,
    /// Exit with status 1 when any target is not ok.
    #[arg(long)]
    pub strict: bool,
    /// One step of iterative refinement per target: the residual b̂ − Âĉ in twice the working
    /// precision, solved with the same LU factors, added to the solution.
    #[arg(long, conflicts_with = "plain")]
    pub refine: bool,
    /// none (default): report failed targets. lower-order: retry ill_conditioned and
    /// too_few_neighbors targets at orders K−1, …, 0; adds an order_used column.
    #[arg(long, value_name = "MODE", conflicts_with = "plain", value_parser = ["none", "lower-order"])]
    pub fallback: Option<String>,
    /// The particles live in a periodic box (given by --box): searches wrap around it and
    /// offsets are nearest images (docs/method.md §11). Alone, every axis is periodic; a list
    /// names the periodic axes (`--periodic x` for a channel periodic along x only).
    #[arg(long, value_name = "AXES", num_args = 0..=1, default_missing_value = "all", require_equals = false)]
    pub periodic: Option<String>,
    /// The periodic box as its lower and upper corners, one coordinate per axis:
    /// `--box 0,0:1,1` is the unit square, `--box 0,0,0:2,1,1` a 3-D box twice as long along x.
    #[arg(
        long = "box",
        value_name = "LO:HI",
        requires = "periodic",
        allow_hyphen_values = true
    )]
    pub periodic_box: Option<String>,
    /// A vector field: its component columns in axis order, optionally named (`--vector u,v`,
    /// `--vector vel=vx,vy,vz`; default name: the component names joined, `uv`). Repeatable.
    /// Its operators are asked for in --derivs (divergence, curl, gradient-tensor, strain-rate);
    /// the components also get the per-field columns like any field.
    #[arg(long = "vector", value_name = "[NAME=]U,V[,W]")]
    pub vectors: Vec<String>,
}

/// A request that cannot be carried out: bad input, a bad flag, an unwritable output. The
/// message is complete (it names the file, line and column where there is one).
#[derive(Debug)]
pub struct Failure(pub String);

/// Exit status for bad input, the same as clap's for usage errors.
const EXIT_BAD_INPUT: u8 = 2;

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
