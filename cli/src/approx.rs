//! `ksph approx`: the thin layer between files and the library. It checks the flags, reads the
//! files (`snapshot`: CSV, .npz, HDF5), builds a `ParticleSet`, a `Config` and an `Approximator`
//! (whose errors get the flag or file they come from), evaluates at the targets (a file, a
//! `grid`, or the particles), writes (`output`, and `image` for a map), and sums the statuses up
//! on stderr.

use super::csv_output::{self, VectorOutput};
use super::grid::Grid;
use super::image;
use super::output::{Destination, Results, RunInfo};
use super::progress::Progress;
use super::snapshot::{self, HConvention};
use super::timings::Timings;
use super::{ApproxArgs, Failure};
use super::{box_flags, vector_flags};
use ksph::approximator::MAX_ORDER;
use ksph::fast_gauss::{self, Plan};
use ksph::{
    Approximator, Backend, Column, Config, Error, Evaluation, Fallback, Kernel, KernelKind, Method, Refinement,
    Request, Smoothing, Status, Support, Vector, VectorColumn,
};
use std::process::ExitCode;

/// What the flags ask for, checked before any file is read.
pub(super) struct Flags {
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

/// How the order was given, for messages: `--order 2` or `--derivs gradient`.
fn order_flag(args: &ApproxArgs) -> String {
    match (args.order, &args.derivs) {
        (Some(k), _) => format!("--order {k}"),
        (None, Some(list)) => format!("--derivs {list}"),
        // clap requires one of the two.
        (None, None) => "--order".into(),
    }
}

/// The checks that need no file, done first so that a typo costs no reading.
pub(super) fn check_flags(args: &ApproxArgs) -> Result<Flags, Failure> {
    let kernel: KernelKind = args
        .kernel
        .parse()
        .map_err(|e: Error| Failure(format!("--kernel: {e}")))?;
    let request = match &args.derivs {
        Some(list) => Some(
            list.parse::<Request>()
                .map_err(|e| Failure(format!("--derivs {list}: {e}")))?,
        ),
        None => None,
    };
    let order = match (&request, args.order) {
        (Some(r), given) => r.order_with(given).map_err(|e| {
            let list = args.derivs.as_deref().unwrap_or_default();
            Failure(format!("{} --derivs {list}: {e}", order_flag(args)))
        })?,
        (None, Some(k)) => k,
        (None, None) => return Err(Failure("give --order K or --derivs LIST".into())),
    };
    if order > MAX_ORDER {
        let e = Error::OrderTooHigh { order, max: MAX_ORDER };
        return Err(Failure(format!("{}: {e}", order_flag(args))));
    }
    // Smoothness does not depend on the dimension: 1-D stands for any.
    Kernel::new(kernel, 1, order)
        .map_err(|e| Failure(format!("{} --kernel {}: {e}", order_flag(args), args.kernel)))?;
    if let Some(h) = args.h
        && !(h.is_finite() && h > 0.0)
    {
        return Err(Failure(format!("--h {h}: {}", Error::BadSmoothingLength { value: h })));
    }
    if let Some(x) = args.rcond_min
        && !(0.0..1.0).contains(&x)
    {
        return Err(Failure(format!(
            "--rcond-min {x}: {}",
            Error::BadThreshold { value: x }
        )));
    }
    if let Some(x) = args.lambda_max
        && (x.is_nan() || x <= 0.0)
    {
        return Err(Failure(format!(
            "--lambda-max {x}: {}",
            Error::BadLambdaThreshold { value: x }
        )));
    }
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
    if adaptive_support && args.h.is_none() && args.neighbours.is_none() {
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
            args.kernel
        )));
    }
    fast_gauss::check_order(order, tolerance).map_err(|e| Failure(format!("{} {flag}: {e}", order_flag(args))))?;
    let refuse = |given: String, what: &'static str, then: &str| {
        Err(Failure(format!(
            "{given} {flag}: {}{then}",
            Error::FastGaussUnsupported { what }
        )))
    };
    const SMOOTHING: &str = fast_gauss::ONE_WIDTH_ONLY;
    if let Some(n) = args.neighbours {
        return refuse(format!("--neighbors {n}"), SMOOTHING, "; give one --h H");
    }
    if args.h.is_none() {
        // Without --h the smoothing lengths would be the particle file's h column, per particle.
        return Err(Failure(format!(
            "{flag} needs one smoothing length for every particle: give --h H (the fast Gauss transform expands \
             Gaussians of one width h; the per-particle h column of a particle file is not supported)"
        )));
    }
    if args.plain {
        return refuse("--plain".into(), "plain SPH (it serves the corrected method)", "");
    }
    if let Some(axes) = &args.periodic {
        let given = match (axes.as_str(), &args.periodic_box) {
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
pub(super) fn fast_gauss_plan(args: &ApproxArgs, tolerance: f64, dim: usize, order: u32) -> Result<Plan, Failure> {
    fast_gauss::plan_for_order(tolerance, dim, order).map_err(|e| {
        Failure(format!(
            "{} --fast-gauss {tolerance:e} ({dim}-D): {e}; lower the order or loosen the tolerance",
            order_flag(args)
        ))
    })
}

/// The note on stderr that says what the transform will do.
fn fast_gauss_note(plan: &Plan, order: u32) -> String {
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

/// The smoothing length from the flags and the file, and the note to print if a flag overrides
/// the file's `h` column.
pub(super) fn smoothing(args: &ApproxArgs, has_column: bool) -> Result<(Smoothing, Option<String>), Failure> {
    let file = args.particles.display();
    let note = |flag: &str| has_column.then(|| format!("ksph: note: {flag} overrides the h column of {file}"));
    match (args.h, args.neighbours) {
        (Some(h), None) => Ok((Smoothing::Fixed(h), note("--h"))),
        (None, Some(n)) => Ok((Smoothing::Adaptive { neighbours: n }, note("--neighbors"))),
        (None, None) if has_column => Ok((Smoothing::PerParticle, None)),
        (None, None) => Err(Failure(format!(
            "{file} has no h column: give one smoothing length with --h H or a neighbour count with --neighbors N"
        ))),
        // clap already refuses both; kept so that no combination goes unanswered.
        (Some(_), Some(_)) => Err(Failure("--h and --neighbors exclude each other".into())),
    }
}

/// An `Approximator::new` error, with the flag it is about.
pub(super) fn config_failure(args: &ApproxArgs, e: Error) -> Failure {
    match e {
        Error::TooFewNeighboursRequested { requested, .. } => Failure(format!("--neighbors {requested}: {e}")),
        Error::BadThreshold { value } => Failure(format!("--rcond-min {value}: {e}")),
        Error::BadLambdaThreshold { value } => Failure(format!("--lambda-max {value}: {e}")),
        Error::BadSmoothingLength { value } => Failure(format!("--h {value}: {e}")),
        Error::BadDerivative { .. } | Error::CurlDimension { .. } => {
            Failure(format!("--derivs {}: {e}", args.derivs.as_deref().unwrap_or_default()))
        }
        Error::NeedsVector { .. } => Failure(format!(
            "--derivs {}: {e}; name the component columns of one with --vector U,V[,W]",
            args.derivs.as_deref().unwrap_or_default()
        )),
        Error::BadVector { .. } => Failure(format!("--vector: {e}")),
        Error::OrderAboveSmoothness { .. } | Error::OrderTooHigh { .. } => {
            Failure(format!("{} --kernel {}: {e}", order_flag(args), args.kernel))
        }
        // `check_fast_gauss` and `fast_gauss_plan` refuse these first, with the other flag named;
        // kept so that the library's refusal still names --fast-gauss.
        Error::BadTolerance { .. } => Failure(format!("--fast-gauss: {e}")),
        Error::FastGaussKernel { .. } => Failure(format!(
            "--kernel {} --fast-gauss: {e}; use --kernel gaussian-uncut",
            args.kernel
        )),
        Error::FastGaussOrder { .. } => Failure(format!("{} --fast-gauss: {e}", order_flag(args))),
        Error::FastGaussUnsupported { .. } => Failure(format!("--fast-gauss: {e}")),
        _ => Failure(e.to_string()),
    }
}

/// `ksph: 10000 targets: 9987 ok, 13 ill_conditioned` (ok always, other statuses when present;
/// with the fallback, `9987 ok (12 at a lower order)`).
fn summary(evaluation: &Evaluation, fallback: bool) -> String {
    summary_of(
        &evaluation.status_counts(),
        evaluation.lower_order_count(),
        evaluation.len(),
        fallback,
    )
}

/// [`summary`] from the counts (summed over MPI ranks, `distributed.rs`).
pub(super) fn summary_of(counts: &[(Status, usize)], lower: usize, targets: usize, fallback: bool) -> String {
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
pub(super) struct Setup {
    pub config: Config,
    /// The requested columns (`--derivs`), or `None` for every derivative.
    pub columns: Option<Vec<Column>>,
    pub vector_columns: Vec<VectorColumn>,
    /// `--fallback lower-order`.
    pub fallback: bool,
}

/// [`Setup`] for particles of dimension `dim`.
pub(super) fn setup(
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

pub fn run(args: &ApproxArgs) -> Result<ExitCode, Failure> {
    let flags = check_flags(args)?;
    let mut timings = Timings::start();
    let mut input = snapshot::read(&args.particles, &args.input)?;
    for note in &input.notes {
        eprintln!("{note}");
    }
    let dim = input.dim;
    let plan = match flags.fast_gauss {
        Some(tolerance) => Some(fast_gauss_plan(args, tolerance, dim, flags.order)?),
        None => None,
    };
    let periodic = box_flags::parse(args, &input)?;
    if let (Some(choice), Some(tolerance)) = (&periodic, flags.fast_gauss) {
        // Only a snapshot's header gets here: `--periodic` was refused with the flags.
        return Err(Failure(format!(
            "--fast-gauss {tolerance:e} with {}: {}",
            choice.source,
            Error::FastGaussUnsupported { what: "periodic boxes" }
        )));
    }
    let vectors = vector_flags::parse(args, &input)?;
    let (smoothing, note) = smoothing(args, input.has_smoothing_lengths())?;
    let known_box = periodic.as_ref().map(|c| c.extent.as_slice());
    let grid = Grid::from_args(&args.grid, &input, known_box)?;
    let set = input.particle_set(flags.kernel, matches!(smoothing, Smoothing::PerParticle))?;
    // The box from the flags (`--periodic [--box]`) or the snapshot's header.
    let particles = box_flags::apply(&input, set, periodic.as_ref())?;
    // The library's errors, with the flag or file line they come from.
    let failure_of = |e: Error| {
        box_flags::support_failure(args, &input, periodic.as_ref(), &e).unwrap_or_else(|| config_failure(args, e))
    };
    let Setup {
        config,
        columns,
        vector_columns,
        fallback,
    } = setup(args, &flags, dim, smoothing, &vectors)?;
    let approximator = Approximator::new(&particles, config).map_err(failure_of)?;

    let columns = columns.unwrap_or_else(|| approximator.derivatives().into_iter().map(Column::Derivative).collect());
    let field_names = input.field_names();
    let vector_output = VectorOutput {
        vectors: &vectors,
        columns: &vector_columns,
    };
    let extra = csv_output::Extra {
        h_used: flags.adaptive_support,
        order_used: fallback,
    };
    let header = csv_output::header(dim, &field_names, &columns, &vector_output, extra);
    if let Some(name) = csv_output::repeated_name(&header) {
        let at = match input.header_line {
            Some(line) => format!("{}, line {line}", args.particles.display()),
            None => input.describe(),
        };
        return Err(Failure(format!(
            "{at}: the output would have two columns named {name:?} (a field or vector is named like a \
             coordinate, rcond, lambda, h_used, order_used, status or another field's derivative); rename it"
        )));
    }
    // Every output quantity, the vector operators' columns too (`--show vel_curl`, one `.npy`).
    let quantities: Vec<String> = field_names
        .iter()
        .flat_map(|f| columns.iter().map(move |c| c.name(f)))
        .chain(
            vectors
                .iter()
                .flat_map(|v| vector_columns.iter().map(move |c| c.name(v.name(), dim))),
        )
        .collect();
    let shown = image::quantity(&args.grid, grid.as_ref(), &quantities)?;
    let target_coords;
    let targets: &[f64] = match (&args.targets, &grid) {
        (Some(path), _) => {
            target_coords = snapshot::read_targets(path, dim, &args.particles)?;
            &target_coords
        }
        (None, Some(g)) => {
            target_coords = g.targets();
            &target_coords
        }
        (None, None) => &input.coords,
    };
    // Opened before the work, so that an unwritable path fails at once.
    let destination = Destination::open(args.out.as_deref(), grid.is_some())?;
    destination.check(&quantities)?;
    if let Some(note) = note {
        eprintln!("{note}");
    }
    if let Some(h) = &input.smoothing
        && matches!(approximator.config().smoothing, Smoothing::PerParticle)
        && h.convention != HConvention::Ksph
    {
        eprintln!(
            "ksph: note: {} of {}: {}",
            h.source,
            input.describe(),
            h.convention.describe(flags.kernel, dim)
        );
    }
    if let Some(plan) = &plan {
        // Neither the generated nor the reference path: the reference-path note does not apply.
        eprintln!("{}", fast_gauss_note(plan, flags.order));
    } else if !approximator.uses_generated_code() {
        eprintln!(
            "note: (d={}, k={}) is not generated in this build; using the reference path (slower)",
            dim,
            approximator.config().order
        );
    }

    timings.mark("read");
    let fields: Vec<&[f64]> = input.fields.iter().map(|f| f.values.as_slice()).collect();
    let progress = Progress::new(targets.len() / dim);
    let evaluation = approximator
        .evaluate_with_progress(targets, &fields, &|done| progress.update(done))
        .map_err(failure_of)?;
    progress.finish();
    timings.mark("evaluate");

    let summary = summary(&evaluation, fallback);
    let results = Results {
        dim,
        snapshot: &input,
        field_names: &field_names,
        columns: &columns,
        header: &header,
        targets,
        grid: grid.as_ref(),
        at_particles: args.targets.is_none() && grid.is_none(),
        evaluation: &evaluation,
        vectors: &vector_output,
        extra,
        info: RunInfo::new(args.plain, &input, periodic.as_ref(), approximator.config(), &summary),
    };
    if let (Some(path), Some(grid), Some(shown)) = (&args.grid.image, &grid, shown) {
        image::render_results(path, grid, &results, shown)?;
    }
    destination.write(&results)?;
    timings.mark("write");
    eprintln!("{summary}");
    timings.report();
    let all_ok = evaluation.status_counts().iter().all(|&(s, n)| s.is_ok() || n == 0);
    Ok(if args.strict && !all_ok {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
