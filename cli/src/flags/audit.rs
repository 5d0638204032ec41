//! The options of `ksph audit`, and the long help after them.

use super::checks::Given;
use super::shared::KernelArgs;
use clap::Args;
use std::path::PathBuf;

/// The options of `ksph audit`.
#[derive(Args, Debug)]
pub struct AuditArgs {
    /// Particle CSV, as for `ksph approx` (coordinates, optional `vol` and `h`; fields are ignored).
    #[arg(long, value_name = "P.csv")]
    pub particles: PathBuf,
    /// Target CSV (default: the particles).
    #[arg(long, value_name = "T.csv")]
    pub targets: Option<PathBuf>,
    /// The order k whose consistency is audited.
    #[arg(long, value_name = "K")]
    pub order: u32,
    #[command(flatten)]
    pub kernel: KernelArgs,
    #[arg(long, value_name = "X", allow_hyphen_values = true, help = super::rcond_min_help())]
    pub rcond_min: Option<f64>,
    #[arg(long, value_name = "X", allow_hyphen_values = true, help = super::lambda_max_help("; the audit always computes Λ̂"))]
    pub lambda_max: Option<f64>,
    /// Also run monomials up to this degree; those above the order are not reproduced by design
    /// and are reported as the method's truncation constants, never as failures.
    #[arg(long, value_name = "D")]
    pub degree: Option<u32>,
    /// The constant C of the tolerance C·ε·κ₁(Â) (default n + 4M per target: n neighbours, M
    /// unknowns).
    #[arg(long, value_name = "C", allow_hyphen_values = true)]
    pub constant: Option<f64>,
    /// Print one JSON object instead of the text report.
    #[arg(long)]
    pub json: bool,
    /// Write the per-target figures as a VTK unstructured grid (.vtu). A file is replaced
    /// atomically (a symlink's target), a device or FIFO written through; `-` is refused (stdout
    /// has the report).
    #[arg(long, value_name = "out.vtu")]
    pub vtu: Option<PathBuf>,
    /// 2-D only: write an SVG map of the moment defects, rcond and Λ̂ (written as --vtu is).
    #[arg(long, value_name = "map.svg")]
    pub plot: Option<PathBuf>,
    /// Exit with status 1 also when some target is not ok.
    #[arg(long)]
    pub strict: bool,
    /// How many of the worst-conditioned targets, and of the targets with the largest Λ̂, to list.
    #[arg(long, value_name = "N", default_value_t = 5)]
    pub worst: usize,
}

pub const AFTER_HELP: &str = "\
For every monomial y^β of degree ≤ K in each target's scaled coordinates y = (x − x_t)/H, the
audit evaluates the value and every derivative up to order K, on both the evaluate path and the
stencil path, and measures the scaled error |H^|α| D^α − β! δ_αβ| / max_j |y_j^β|. A target that is
ok passes when every such error is at most C·ε·κ₁(Â) (docs/method.md §3). It also reports the
distribution of rcond = 1/κ₁(Â), the distribution of the amplification indicator
Λ̂ = max_α H^|α| Σ_j |φ_αj| (docs/method.md §10; min, median, 99th percentile by nearest rank, max,
over the targets whose weights were formed) with the targets of largest Λ̂, the statuses
(unstable_stencil: Λ̂ above --lambda-max or its default; unlike ksph approx, which computes Λ̂ only
with --lambda, the audit always computes and judges it), and the discrete moment defects of the
uncorrected kernel: |Σ K ΔΩ − 1|, |Σ (x_j − x) K ΔΩ| / h and max |m₂ − μ₂ I| / μ₂ with m₂ the
second moments in units of h² and μ₂ their continuum value. Targets are numbered from 0 in file
order.

The .vtu file has one vertex per target with the point data status (0 ok, 1 too_few_neighbors,
2 ill_conditioned, 3 unstable_stencil, 4 non_finite), rcond, lambda (0 where no weights were
formed), neighbours, scale, max_scaled_error, observed_constant (error / (ε κ)), failed (0 or 1),
moment0_defect, moment1_defect and moment2_defect.

Only a target whose status is ok can be checked: a target that is not ok has no numbers. The
verdict line says PASSED when every target is ok and passes; \"PASSED on N of T targets; U could
not be checked (statuses)\" when every ok target passes but some targets are not ok; \"FAILED at
F of N ok targets\" when reproduction fails at some ok target; and \"NOT CHECKED: checked 0 of T
targets\" when no target is ok, which never passes.

JSON keys: passed (some target was checked and none failed), verdict (passed, passed_partly,
failed or nothing_checked), targets, checked_targets (the ok targets), failed_targets (ok targets
that failed the check), not_ok_targets (those that could not be checked), statuses,
max_scaled_error, max_observed_constant, tolerance, rcond {min, median, max, worst}, lambda {min,
median, p99, max, threshold, worst}, per_monomial, moments, failures, and the request (dim, kernel,
order, degree, unknowns, smoothing).

Exit status: 0 when every ok target passes and at least one target is ok (PASSED, or PASSED on
N of T targets); 1 when reproduction fails at some ok target, when no target is ok (NOT CHECKED:
nothing was verified), or, with --strict, when any target is not ok; 2 for bad input or usage.";

impl AuditArgs {
    /// The flags the library's errors can be about, as given.
    pub fn given(&self) -> Given {
        Given::of(
            format!("--order {}", self.order),
            &self.kernel,
            self.rcond_min,
            self.lambda_max,
        )
    }
}
