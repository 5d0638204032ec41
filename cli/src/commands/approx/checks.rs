//! The flags of `ksph approx` checked before any file is read, and the library's configuration
//! built from them.

use crate::failure::Failure;
use crate::flags::ApproxArgs;
use crate::flags::checks;
use ksph::fast_gauss::{self, Plan};
use ksph::{
    Backend, Column, Config, Error, Fallback, KernelKind, Method, Refinement, Request, Smoothing, Status, Support,
    Vector, VectorColumn,
};

/// What the flags ask for, checked before any file is read.
pub struct Flags {
    pub kernel: KernelKind,
    /// `--order`, or the least order that covers `--derivs`.
    pub order: u32,
    pub request: Option<Request>,
    pub refine: Refinement,
    /// `--support adaptive`.
    pub adaptive_support: bool,
    /// `--fast-gauss TOL`, checked against every other flag.
    pub fast_gauss: Option<f64>,
}

/// The checks that need no file, done first so that a typo costs no reading.
pub fn check_flags(args: &ApproxArgs) -> Result<Flags, Failure> {
    let given = args.given();
    let kernel = checks::kernel(&args.kernel)?;
    let request = match &args.derivs {
        Some(list) => Some(
            list.parse::<Request>()
                .map_err(|e| Failure(format!("--derivs {list}: {e}")))?,
        ),
        None => None,
    };
    let order = match (&request, args.order) {
        (Some(r), given_order) => r.order_with(given_order).map_err(|e| {
            let list = args.derivs.as_deref().unwrap_or_default();
            Failure(format!("{} --derivs {list}: {e}", given.order))
        })?,
        (None, Some(k)) => k,
        (None, None) => return Err(Failure("give --order K or --derivs LIST".into())),
    };
    checks::order_and_thresholds(&given, kernel, order, args.kernel.h, args.rcond_min, args.lambda_max)?;
    let refine = match args.refine.as_deref() {
        None => Refinement::None,
        Some("data") => Refinement::Data,
        // clap admits only `system` and `data`; `--refine` alone is `system`.
        Some(_) => Refinement::Compensated,
    };
    let adaptive_support = args.support.as_deref() == Some("adaptive");
    if let Some(tolerance) = args.fast_gauss {
        check_fast_gauss(args, kernel, order, tolerance)?;
    }
    if adaptive_support && args.kernel.h.is_none() && args.kernel.neighbours.is_none() {
        return Err(Failure(
            "--support adaptive grows one smoothing length per target: give --h H or --neighbors N \
             (the per-particle h column is not grown)"
                .into(),
        ));
    }
    Ok(Flags {
        kernel,
        order,
        request,
        refine,
        adaptive_support,
        fast_gauss: args.fast_gauss,
    })
}

/// What `Backend::FastGauss` refuses (`Approximator::new` does the same checks), checked on the
/// flags alone so that each refusal names its flag and costs no reading. The order's plan needs
/// the dimension: [`fast_gauss_plan`].
fn check_fast_gauss(args: &ApproxArgs, kernel: KernelKind, order: u32, tolerance: f64) -> Result<(), Failure> {
    fast_gauss::check_tolerance(tolerance).map_err(|e| Failure(format!("--fast-gauss: {e}")))?;
    let flag = format!("--fast-gauss {tolerance:e}");
    if kernel != KernelKind::GaussianUncut {
        let e = Error::FastGaussKernel {
            kernel: kernel.name(),
            hint: fast_gauss::kernel_hint(kernel),
        };
        return Err(Failure(format!(
            "--kernel {} {flag}: {e}; use --kernel gaussian-uncut",
            args.kernel.name
        )));
    }
    fast_gauss::check_order(order, tolerance).map_err(|e| Failure(format!("{} {flag}: {e}", args.order_flag())))?;
    let refuse = |given: String, what: &'static str, then: &str| {
        Err(Failure(format!(
            "{given} {flag}: {}{then}",
            Error::FastGaussUnsupported { what }
        )))
    };
    const SMOOTHING: &str = fast_gauss::ONE_WIDTH_ONLY;
    if let Some(n) = args.kernel.neighbours {
        return refuse(format!("--neighbors {n}"), SMOOTHING, "; give one --h H");
    }
    if args.kernel.h.is_none() {
        // Without --h the smoothing lengths would be the particle file's h column, per particle.
        return Err(Failure(format!(
            "{flag} needs one smoothing length for every particle: give --h H (the fast Gauss transform expands \
             Gaussians of one width h; the per-particle h column of a particle file is not supported)"
        )));
    }
    if args.plain {
        return refuse("--plain".into(), "plain SPH (it serves the corrected method)", "");
    }
    if let Some(axes) = &args.periodic.periodic {
        let given = match (axes.as_str(), &args.periodic.periodic_box) {
            ("all", None) => "--periodic".to_string(),
            ("all", Some(b)) => format!("--periodic --box {b}"),
            (a, None) => format!("--periodic {a}"),
            (a, Some(b)) => format!("--periodic {a} --box {b}"),
        };
        return refuse(given, "periodic boxes", "");
    }
    const AMPLIFICATION: &str = "the amplification indicator (it forms no per-neighbour weights)";
    if args.lambda {
        return refuse("--lambda".into(), AMPLIFICATION, "");
    }
    if let Some(x) = args.lambda_max {
        return refuse(format!("--lambda-max {x}"), AMPLIFICATION, "");
    }
    if let Some(mode) = &args.refine {
        return refuse(format!("--refine {mode}"), "iterative refinement", "");
    }
    if args.fallback.as_deref() == Some("lower-order") {
        return refuse("--fallback lower-order".into(), "the lower-order fallback", "");
    }
    if args.support.as_deref() == Some("adaptive") {
        return refuse("--support adaptive".into(), "adaptive support", "");
    }
    Ok(())
}

/// The transform's plan for `dim` (moments of degree up to `2k`), or the refusal when its rounding
/// cannot meet the tolerance at this order.
pub fn fast_gauss_plan(args: &ApproxArgs, tolerance: f64, dim: usize, order: u32) -> Result<Plan, Failure> {
    fast_gauss::plan_for_order(tolerance, dim, order).map_err(|e| {
        Failure(format!(
            "{} --fast-gauss {tolerance:e} ({dim}-D): {e}; lower the order or loosen the tolerance",
            args.order_flag()
        ))
    })
}

/// The note on stderr that says what the transform will do.
pub fn fast_gauss_note(plan: &Plan, order: u32) -> String {
    format!(
        "ksph: note: fast Gauss transform at tolerance {:e} (moments of degree ≤ {} for order {order}): \
         clusters of radius ≤ {:.2} h, Taylor expansions truncated below degree {}, each cluster serving the \
         targets within its cut-off of {:.2} h (sources beyond {:.2} h of a target dropped)",
        plan.tolerance,
        plan.degree,
        plan.cluster_radius,
        plan.max_order(),
        plan.max_cutoff(),
        plan.reach,
    )
}

/// `ksph: 10000 targets: 9987 ok, 13 ill_conditioned` (ok always, other statuses when present;
/// with the fallback, `9987 ok (12 at a lower order)`), from the counts (summed over processes).
pub fn summary_of(counts: &[(Status, usize)], lower: usize, targets: usize, fallback: bool) -> String {
    let parts: Vec<String> = counts
        .iter()
        .copied()
        .filter(|&(s, n)| s.is_ok() || n > 0)
        .map(|(s, n)| match (s.is_ok(), fallback) {
            (true, true) => format!("{n} ok ({lower} at a lower order)"),
            _ => format!("{n} {}", s.name()),
        })
        .collect();
    format!("ksph: {targets} targets: {}", parts.join(", "))
}

/// The library's configuration from the flags, and what the output gets from them.
pub struct Setup {
    pub config: Config,
    /// The requested columns (`--derivs`), or `None` for every derivative.
    pub columns: Option<Vec<Column>>,
    pub vector_columns: Vec<VectorColumn>,
    /// `--fallback lower-order`.
    pub fallback: bool,
}

/// [`Setup`] for particles of dimension `dim`.
pub fn setup(
    args: &ApproxArgs,
    flags: &Flags,
    dim: usize,
    smoothing: Smoothing,
    vectors: &[Vector],
) -> Result<Setup, Failure> {
    let method = if args.plain {
        Method::PlainSph
    } else {
        Method::Corrected
    };
    let mut config = Config::new(flags.kernel, flags.order, smoothing).method(method);
    // Only the requested rows are kept; `columns` says what is written per field.
    let mut vector_columns = Vec::new();
    let columns = match &flags.request {
        Some(request) => {
            let failure = |e| Failure(format!("--derivs {}: {e}", args.derivs.as_deref().unwrap_or_default()));
            let derivatives = request.derivatives(dim).map_err(failure)?;
            let columns = request.columns(dim).map_err(failure)?;
            vector_columns = request.vector_columns(dim).map_err(failure)?;
            // The library checks the columns it is told of: an overflowing Laplacian (or
            // divergence, curl, …) is non_finite.
            config = config.derivatives(derivatives).columns(columns.clone());
            Some(columns)
        }
        None => None,
    };
    config = config.vectors(vectors.to_vec(), vector_columns.clone());
    if let Some(x) = args.rcond_min {
        config = config.rcond_min(x);
    }
    if args.lambda {
        config = config.amplification(true);
    }
    if let Some(x) = args.lambda_max {
        config = config.lambda_max(x);
    }
    if flags.adaptive_support {
        config = config.support(Support::adaptive());
    }
    let fallback = args.fallback.as_deref() == Some("lower-order");
    if fallback {
        config = config.fallback(Fallback::LowerOrder);
    }
    if let Some(tolerance) = flags.fast_gauss {
        config = config.backend(Backend::FastGauss { tolerance });
    }
    Ok(Setup {
        config: config.refine(flags.refine),
        columns,
        vector_columns,
        fallback,
    })
}
