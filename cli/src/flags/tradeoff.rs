//! The options of `ksph tradeoff`, and the long help after them.

use clap::Args;
use std::path::PathBuf;

/// The options of `ksph tradeoff`.
#[derive(Args, Debug)]
pub struct TradeoffArgs {
    /// Dimension of the scene, the unit cube [0, 1]^d: 1, 2 or 3.
    #[arg(long, value_name = "D", default_value_t = 2)]
    pub dim: usize,
    /// Particle layout: lattice, jittered, halton, random, clustered.
    #[arg(long, value_name = "NAME", default_value = "halton")]
    pub layout: String,
    /// Test function: franke, sine (a phase-shifted sine product), exp.
    #[arg(long, value_name = "NAME", default_value = "franke")]
    pub function: String,
    /// Particle counts, one scene each (comma-separated): a resolution sequence gives convergence
    /// rates. Lattices round each count to side^d.
    #[arg(long, value_name = "N,…", value_delimiter = ',', default_value = "2500,10000")]
    pub n: Vec<usize>,
    /// Kernels to compare (comma-separated).
    #[arg(
        long,
        value_name = "NAME,…",
        value_delimiter = ',',
        default_value = "gaussian,wendland-c4"
    )]
    pub kernels: Vec<String>,
    /// Corrected orders 0..=K are measured (each kernel up to its smoothness), with plain SPH.
    #[arg(long, value_name = "K", default_value_t = 3)]
    pub max_order: u32,
    /// Also measure the fast Gauss transform at these tolerances, each in (0, 1) (comma-separated):
    /// rows `gaussian-uncut fast-gauss TOL k=K` for every order up to --max-order that it serves,
    /// at the h gaussian gets, timed as one evaluation (no search, apply or Λ̂). Needs a fixed h.
    #[arg(long, value_name = "TOL,…", value_delimiter = ',', allow_hyphen_values = true)]
    pub fast_gauss: Vec<f64>,
    /// Fixed h = X·Δx for every kernel.
    #[arg(long, value_name = "X", allow_hyphen_values = true, conflicts_with_all = ["support_over_dx", "neighbours"])]
    pub h_over_dx: Option<f64>,
    /// Fixed h with the support radius R·h = S·Δx for each kernel (default S = 4; gaussian-uncut
    /// takes gaussian's R = 3).
    #[arg(long, value_name = "S", allow_hyphen_values = true, conflicts_with = "neighbours")]
    pub support_over_dx: Option<f64>,
    /// Adaptive h: each target's support takes its N nearest particles.
    #[arg(long = "neighbors", value_name = "N", visible_alias = "neighbours")]
    pub neighbours: Option<usize>,
    /// Seed of the jittered, random and clustered layouts.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Timed passes per configuration; each phase keeps its median.
    #[arg(long, value_name = "R", default_value_t = 1)]
    pub repeat: usize,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "T")]
    pub threads: Option<usize>,
    /// Write every number here: CSV (.csv) or JSON (.json). A file is replaced atomically (a
    /// symlink's target), a device or FIFO written through; `-` is refused (stdout has the tables).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Write the figures here as SVG: error against time per target with the Pareto front, and
    /// error against h (log-log) with the fitted rates. Written as --out is; `-` is refused.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
    /// A tolerance on the maximum error over the whole scene, e.g. f_x=1e-4 (any derivative
    /// name f, f_x, f_xy, … or gradient, laplacian, hessian); prints the cheapest configuration
    /// that met it. Repeatable.
    #[arg(long, value_name = "NAME=TOL")]
    pub want: Vec<String>,
}

pub const AFTER_HELP: &str = "\
Targets are the particles; volumes are 1/N. Errors are absolute, over the targets that are ok; a
target that is not ok counts as failed. ∇f is the Euclidean norm of the gradient's error, H the
Frobenius norm of the Hessian's, Δf the Laplacian's absolute error. The boundary band holds the
targets closer to the boundary of the unit cube than their support radius R·h; the others are the
interior. Times are wall-clock microseconds per target with all worker threads.

gaussian-uncut is exp(-q²) like gaussian, cut only at 6.5h where it is below rounding: for
--support-over-dx and the boundary band it takes gaussian's R = 3, so that both get the same h.
--fast-gauss TOL,… adds rows `gaussian-uncut fast-gauss TOL k=K` (orders up to --max-order and 4
that the transform serves at TOL; the others are skipped with a note) at that same h. They form
no stencils: the time of one Approximator::evaluate of every target is their assembly column,
search and apply are —, Λ̂ is absent, nbrs counts the sources in the clusters used. The direct rows'
times are those of stencils + apply, several times an evaluation's (docs/performance.md), which
favours the fast-Gauss rows in the figure and in --want.

Λ̂ med and Λ̂ max are the median and the maximum over the targets of the amplification indicator
Λ̂ = max_α H^|α| Σ_j |φ_αj| of each target's stencil (docs/method.md §10), over the targets whose
weights were formed. Λ̂ is reported, not judged: no target is unstable_stencil here, so the errors
cover the same targets as without Λ̂ (ksph approx --lambda judges it, by default against 10^(m+1)
with m the order). Under each timing table, the configurations with targets that are not ok list
them by status; the CSV has one column per status (the statuses other than ok) and lambda_median,
lambda_max, the JSON keys statuses and lambda.

--want is met by a configuration whose maximum error over all targets is within the tolerance and
whose every target is ok; the cheapest is the one with the least total time (per-target time ×
targets), so that a coarser resolution that suffices wins.

Exit status: 0, or 1 when some --want was met by no configuration, 2 for bad input or usage.";
