//! The options of `ksph approx`, and the long help after them.

use super::checks::Given;
use super::grid::GridArgs;
use super::input::InputArgs;
use super::shared::{BoxArgs, KernelArgs, VectorArgs};
use clap::Args;
use std::path::PathBuf;

pub const AFTER_HELP: &str = "\
--derivs keeps only the rows of each system that the listed derivatives need (docs/method.md §5):
`--derivs gradient --order 2` writes F_x, F_y equal to those of a full order-2 run (with --lambda,
lambda and its default threshold are taken over the derivatives kept, so a target near the
threshold can be unstable_stencil in one run and not in the other); without --order the order is
the highest one listed (1 for the gradient), which solves smaller systems but is less accurate
(error O(h^(k+1-|α|))). --derivs laplacian writes one column F_laplacian.

Vector fields (docs/method.md §11): `--vector vel=u,v --derivs divergence,curl` writes
vel_divergence (u_x + v_y) and vel_curl (v_x − u_y; in 3-D vel_curl_x, vel_curl_y, vel_curl_z);
gradient-tensor writes vel_grad_xx, vel_grad_xy (∂u/∂y), …, strain-rate vel_strain_xx,
vel_strain_xy ((u_y + v_x)/2), … for i ≤ j. A target where such a sum overflows is non_finite.

Periodic boxes (docs/method.md §11): `--periodic --box 0,0:1,1` makes the unit square periodic;
every particle must lie in the box (a particle outside is an error naming its line), targets may
lie anywhere (each stands for its image in the box). The kernel's support R·h must be at most
half the box length along every periodic axis, else the run is refused. A snapshot whose header
says its box is periodic (SWIFT, GADGET) is wrapped around [0, BoxSize] without a flag;
`--periodic` alone takes the header's box too, and `--no-periodic` treats it as open.

A target that is not ok (too_few_neighbors, ill_conditioned, unstable_stencil, non_finite) has
empty derivative cells; its rcond is still given (0 where no system was formed). Numbers are
written in shortest round-trip form; nan and inf are never written. (In .npz, .npy, HDF5 and .vti
output, whose arrays have no empty cells, a target that is not ok holds NaN, the arrays' no-data
value, and its status says why.) A one-line summary of the statuses goes to stderr.

lambda is the amplification indicator Λ̂ = max_α H^|α| Σ_j |φ_αj| of the target's stencil over
the written derivatives (docs/method.md §10), computed by default for the corrected method
(--no-lambda turns it off; --lambda is accepted and changes nothing): how much the weights can
amplify errors in the data and the truncation error, about 1-10 for a healthy value stencil and
growing like 10^m for m-th derivatives. A target whose Λ̂ is above the threshold (--lambda-max,
default 10^(m+1) for a highest written order m) is unstable_stencil: its system was solved (rcond
and lambda are given) but its numbers are not trusted. The column is empty where no weights were
formed (too_few_neighbors, ill_conditioned), with --no-lambda, with --plain and with --fast-gauss
(which forms no weights). ksph audit always computes Λ̂; ksph tradeoff reports it
without judging it.

Every written column F_α has an error estimate F_α_err (docs/method.md §12, docs/stability.md, The
error estimate), in F_α's units: for derivatives below the top order k, |F_α(order k) − F_α(order
k−1)| on the same neighbours, kernel and h (one more small solve; an estimate of the lower order's
error, pessimistic for order k where the data are smooth); for the derivatives of order k, which
have no lower-order twin, Λ̂_α·max_j|r_j|/h^|α| (the row's amplification times the largest
residual of the order-k fit at the neighbours). A sum (F_laplacian, a vector column) gets the sum
of its parts' estimates (times |coefficient|). Empty where the target is not ok, at order k
without Λ̂ (--no-lambda, --plain, --fast-gauss) and at order 0 below the top order (there is
none). fit_ratio (after lambda) is the kernel-weighted RMS residual of the order-k fit at the
neighbours over that of the order-(k−1) fit, the largest over the fields: below 1 where the higher
order fits its own data better; above --fit-ratio-max (default: never) the target is
unstable_stencil. Empty at order 0, with --plain and --fast-gauss.

With --support adaptive, a target that is too_few_neighbors, ill_conditioned or (with --lambda)
unstable_stencil is solved again with larger smoothing lengths (the steps are in --support's help)
and keeps the first that is ok; a column h_used (after lambda) gives the h each target's numbers,
status, rcond and lambda come from. A wider support costs accuracy (the truncation error grows like
h^(k+1-|α|)), which is why it is opt-in.

--refine (or --refine system) refines the solve of each target's assembled system (the residual in
twice the working precision); --refine data refines the fit to the data instead (the residual of
the fit at the neighbours, projected like the data), which also corrects the rounding of the
assembly and brings minimal stencils to the accuracy of a QR solve of the same fit.

With --fast-gauss TOL (kernel gaussian-uncut, one --h), the moments of each target's system come
from the fast Gauss transform (truncated Taylor expansions about clusters of particles), each
within TOL·Σ|weights| of the direct sum, and the system is solved as on the direct path; the cost
per target does not grow with h/Δx. The options that need per-neighbour weights or more than one h
are refused (--neighbors, an h column, --plain, --periodic or a periodic snapshot box, --lambda,
--lambda-max, --refine, --fallback lower-order, --support adaptive), as are orders above 4 and
tolerances the expansion's rounding cannot meet. A note on stderr gives the transform's plan.

With --fallback lower-order, a column order_used (just before status) gives the order each
target was solved at; a target rescued at a lower order is ok, with its rcond at that order and
empty cells for the derivatives above it, and the summary says how many were. A target that
fails at every order keeps its status, rcond and order_used at --order.

Exit status: 0 when the run completed (even if some targets are not ok), 1 with --strict when
any target is not ok (targets rescued by --fallback or --support adaptive count as ok), 2 for bad input or usage (one message on stderr, nothing on stdout).";

fn support_help() -> String {
    let (growth, max_factor) = match ksph::Support::adaptive() {
        ksph::Support::Adaptive { growth, max_factor } => (growth, max_factor),
        // `Support` may grow (it is non-exhaustive); `adaptive()` is documented as this variant.
        _ => (f64::NAN, f64::NAN),
    };
    format!(
        "fixed (default): one h per target, as --h, --neighbors or the h column give it. adaptive: retry \
         too_few_neighbors, ill_conditioned and (with --lambda) unstable_stencil targets with h grown by {growth} per step up to \
         {max_factor} times its own (needs --h or --neighbors); adds an h_used column"
    )
}

/// The options of `ksph approx`.
#[derive(Args, Debug)]
pub struct ApproxArgs {
    /// Particles: a CSV (coordinates, optional `vol` and `h`, fields), a .npz of the same arrays,
    /// or an HDF5 snapshot of SWIFT, GADGET or PySPH (volumes m/ρ, smoothing lengths converted to
    /// ksph's h: docs/formats.md).
    #[arg(long, value_name = "P.csv")]
    pub particles: PathBuf,
    /// Targets: a CSV (its coordinate columns are read, other columns ignored), a .npy of n × d
    /// coordinates, or a .npz with `x[,y[,z]]` or coords (default: the particles).
    #[arg(long, value_name = "T.csv")]
    pub targets: Option<PathBuf>,
    #[command(flatten)]
    pub input: InputArgs,
    #[command(flatten)]
    pub grid: GridArgs,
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
    #[command(flatten)]
    pub kernel: KernelArgs,
    /// Write the output here instead of stdout, in the format of its extension: .csv, .npz,
    /// .npy (one quantity), .h5/.hdf5, .vti (with --grid). A file is written under a temporary
    /// name and renamed when complete (a symlink's target, the link kept); a device or FIFO
    /// (/dev/null, /dev/stdout) is written through; `-` is stdout (CSV).
    #[arg(long, value_name = "O.csv")]
    pub out: Option<PathBuf>,
    /// Deflate-compress the arrays of a .npz --out, as numpy.savez_compressed does: a smaller
    /// file, but deflate writes tens of MB/s, slower than the evaluation itself on large runs.
    /// Without it a .npz is stored uncompressed, as numpy.savez writes it. Only with a .npz
    /// --out.
    #[arg(long)]
    pub compress_npz: bool,
    /// Plain (uncorrected) SPH sums instead of the corrected method.
    #[arg(long)]
    pub plain: bool,
    // The default is the library's, so the help text is built from it.
    #[arg(long, value_name = "X", allow_hyphen_values = true, help = super::rcond_min_help())]
    pub rcond_min: Option<f64>,
    /// Compute the amplification indicator Λ̂ (the lambda column) and judge every target by it,
    /// with the default threshold 10^(m+1) unless --lambda-max says otherwise. On by default
    /// for the corrected method (this flag is kept for old command lines); refused with
    /// --fast-gauss, which forms no weights. Its cost: docs/performance.md.
    #[arg(long, conflicts_with = "plain")]
    pub lambda: bool,
    /// Do not compute the amplification indicator Λ̂: no target is judged by it, the lambda
    /// column and the top-order error estimates are empty.
    #[arg(long, conflicts_with_all = ["lambda", "lambda_max"])]
    pub no_lambda: bool,
    /// Targets whose fit_ratio is above X are unstable_stencil (X > 0; default: inf, never).
    #[arg(long, value_name = "X", allow_hyphen_values = true, conflicts_with = "plain")]
    pub fit_ratio_max: Option<f64>,
    // Values starting with '-' reach the "must be > 0" check; "inf" is a number to clap and Rust.
    #[arg(long, value_name = "X", allow_hyphen_values = true, conflicts_with = "plain", help = super::lambda_max_help("; computes Λ̂ as --lambda does"))]
    pub lambda_max: Option<f64>,
    /// Exit with status 1 when any target is not ok (too_few_neighbors, ill_conditioned,
    /// unstable_stencil, non_finite).
    #[arg(long)]
    pub strict: bool,
    /// One step of iterative refinement per target. system (also --refine alone): the residual
    /// b̂ − Âĉ of the assembled system in twice the working precision, solved with the same LU
    /// factors, added to the solution. data: the residual of the fit at the neighbours,
    /// f_j − Σ_α ĉ_α y_j^α/α!, projected like the data; on minimal stencils it reaches the
    /// accuracy of a QR solve of the same fit.
    #[arg(
        long,
        value_name = "MODE",
        num_args = 0..=1,
        default_missing_value = "system",
        conflicts_with = "plain",
        value_parser = ["system", "data"]
    )]
    pub refine: Option<String>,
    // The steps are the library's, so the help text is built from them.
    #[arg(long, value_name = "MODE", conflicts_with = "plain", value_parser = ["fixed", "adaptive"], help = support_help())]
    pub support: Option<String>,
    /// none (default): report failed targets. lower-order: retry ill_conditioned and
    /// too_few_neighbors targets at orders K−1, …, 0; adds an order_used column.
    #[arg(long, value_name = "MODE", conflicts_with = "plain", value_parser = ["none", "lower-order"])]
    pub fallback: Option<String>,
    #[command(flatten)]
    pub periodic: BoxArgs,
    /// Evaluate on the fast Gauss transform with this tolerance in (0, 1): every moment of every
    /// target's system within TOL·Σ|weights| of the direct sum (docs/fast-gauss.md). Needs
    /// --kernel gaussian-uncut, one --h, order ≤ 4; not with --neighbors, an h column, --plain,
    /// --periodic, --lambda, --lambda-max, --refine, --fallback lower-order, --support adaptive.
    // Values starting with '-' reach the "(0, 1)" check instead of being read as a flag.
    #[arg(long, value_name = "TOL", allow_hyphen_values = true)]
    pub fast_gauss: Option<f64>,
    #[command(flatten)]
    pub vectors: VectorArgs,
}

impl ApproxArgs {
    /// How the order was given, for messages: `--order 2` or `--derivs gradient`.
    pub fn order_flag(&self) -> String {
        match (self.order, &self.derivs) {
            (Some(k), _) => format!("--order {k}"),
            (None, Some(list)) => format!("--derivs {list}"),
            // clap requires one of the two.
            (None, None) => "--order".into(),
        }
    }

    /// The flags the library's errors can be about, as given.
    pub fn given(&self) -> Given {
        let periodic = self.periodic.periodic.as_ref().map(|axes| {
            let axes = if axes == "all" {
                String::new()
            } else {
                format!(" {axes}")
            };
            match &self.periodic.periodic_box {
                Some(b) => format!("--periodic{axes} --box {b}"),
                None => format!("--periodic{axes}"),
            }
        });
        Given {
            derivs: self.derivs.clone(),
            refine: self.refine.clone(),
            fallback: self.fallback.clone(),
            support: self.support.clone(),
            periodic,
            fast_gauss: self.fast_gauss,
            fit_ratio_max: self.fit_ratio_max,
            ..Given::of(self.order_flag(), &self.kernel, self.rcond_min, self.lambda_max)
        }
    }
}
