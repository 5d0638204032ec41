//! The flags of `ksph approx` checked before any file is read, and the library's configuration
//! built from them.

use crate::failure::Failure;
use crate::flags::ApproxArgs;
use crate::flags::checks;
use crate::output::OutputFormat;
use ksph::fast_gauss::{self, Plan};
use ksph::{
    Backend, Column, Config, Error, Fallback, KernelKind, Method, Param, Refinement, Request, Smoothing, Status,
    Support, Vector, VectorColumn,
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
    let refine = match args.refine.as_deref() {
        None => Refinement::None,
        Some("data") => Refinement::Data,
        // clap admits only `system` and `data`; `--refine` alone is `system`.
        Some(_) => Refinement::Compensated,
    };
    let adaptive_support = args.support.as_deref() == Some("adaptive");
    let flags = Flags {
        kernel,
        order,
        request,
        refine,
        adaptive_support,
        fast_gauss: args.fast_gauss,
    };
    // The library's checks of everything the flags say, before any file is read (the smoothing
    // is the file's h column unless --h or --neighbors says otherwise).
    let failure = |e| checks::config_failure(&given, e);
    configure(args, &flags, checks::flag_smoothing(&args.kernel))
        .check()
        .map_err(failure)?;
    if args.periodic.periodic.is_some() {
        // The library refuses a periodic box with the particles; the flag is refused here, before
        // they are read.
        fast_gauss_in_a_box(&given)?;
    }
    if adaptive_support && args.kernel.h.is_none() && args.kernel.neighbours.is_none() {
        return Err(Failure(
            "--support adaptive grows one smoothing length per target: give --h H or --neighbors N \
             (the per-particle h column is not grown)"
                .into(),
        ));
    }
    if args.compress_npz {
        let npz = args.out.as_deref().filter(|p| OutputFormat::of(p) == OutputFormat::Npz);
        if npz.is_none() {
            let out = match args.out.as_deref() {
                Some(p) if p != std::path::Path::new("-") => format!("--out {}", p.display()),
                _ => "standard output (CSV)".into(),
            };
            return Err(Failure(format!(
                "--compress-npz compresses a .npz output, and the output is {out}; drop the flag or write .npz"
            )));
        }
    }
    Ok(flags)
}

/// The library's refusal of the fast Gauss transform in a periodic box, given before the box
/// reaches it (from `--periodic`, before reading; from a snapshot's header, before the support is
/// checked against the box), so that the box is named first.
pub fn fast_gauss_in_a_box(given: &checks::Given) -> Result<(), Failure> {
    match given.fast_gauss {
        Some(_) => Err(checks::config_failure(
            given,
            Error::FastGaussConflict {
                with: Param::PeriodicBox,
                what: "periodic boxes",
            },
        )),
        None => Ok(()),
    }
}

/// The transform's plan for `dim` (moments of degree up to `2k`), or the refusal when its rounding
/// cannot meet the tolerance at this order.
pub fn fast_gauss_plan(args: &ApproxArgs, tolerance: f64, dim: usize, order: u32) -> Result<Plan, Failure> {
    fast_gauss::plan_for_order(tolerance, dim, order).map_err(|e| {
        Failure(format!(
            "{} --fast-gauss {tolerance:e} ({dim}-D): {e}",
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

/// The configuration the flags make with `smoothing`, before the particles' dimension is known
/// (no derivatives, columns or vectors).
fn configure(args: &ApproxArgs, flags: &Flags, smoothing: Smoothing) -> Config {
    let method = if args.plain {
        Method::PlainSph
    } else {
        Method::Corrected
    };
    let mut config = Config::new(flags.kernel, flags.order, smoothing)
        .method(method)
        .refine(flags.refine);
    if let Some(x) = args.rcond_min {
        config = config.rcond_min(x);
    }
    if args.lambda {
        config = config.amplification(true);
    }
    if args.no_lambda {
        config = config.amplification(false);
    }
    if let Some(x) = args.fit_ratio_max {
        config = config.fit_ratio_max(x);
    }
    if let Some(x) = args.lambda_max {
        config = config.lambda_max(x);
    }
    if flags.adaptive_support {
        config = config.support(Support::adaptive());
    }
    if args.fallback.as_deref() == Some("lower-order") {
        config = config.fallback(Fallback::LowerOrder);
    }
    if let Some(tolerance) = flags.fast_gauss {
        config = config.backend(Backend::FastGauss { tolerance });
    }
    config
}

/// [`Setup`] for particles of dimension `dim`.
pub fn setup(
    args: &ApproxArgs,
    flags: &Flags,
    dim: usize,
    smoothing: Smoothing,
    vectors: &[Vector],
) -> Result<Setup, Failure> {
    let mut config = configure(args, flags, smoothing);
    // Only the requested rows are kept; `columns` says what is written per field.
    let mut vector_columns = Vec::new();
    let columns = match &flags.request {
        Some(request) => {
            let failure = |e| checks::config_failure(&args.given(), e);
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
    let fallback = args.fallback.as_deref() == Some("lower-order");
    Ok(Setup {
        config,
        columns,
        vector_columns,
        fallback,
    })
}
