//! `ksph approx`: the thin layer between files and the library. It checks the flags, reads the
//! files, builds a `ParticleSet`, a `Config` and an `Approximator` (whose errors get the flag or
//! file they come from), evaluates, writes, and sums the statuses up on stderr.

use super::csv_input::read_targets;
use super::csv_output;
use super::grid::Grid;
use super::image;
use super::output::{Destination, Results, RunInfo};
use super::progress::Progress;
use super::snapshot::{self, HConvention, Snapshot};
use super::{ApproxArgs, Failure};
use ksph::approximator::MAX_ORDER;
use ksph::{Approximator, Column, Config, Error, Evaluation, Fallback, Kernel, KernelKind, Method, Request, Smoothing};
use std::process::ExitCode;

/// What the flags ask for, checked before any file is read.
pub(super) struct Flags {
    pub kernel: KernelKind,
    /// `--order`, or the least order that covers `--derivs`.
    pub order: u32,
    pub request: Option<Request>,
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
    Ok(Flags { kernel, order, request })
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
        Error::BadSmoothingLength { value } => Failure(format!("--h {value}: {e}")),
        Error::BadDerivative { .. } => Failure(format!("--derivs {}: {e}", args.derivs.as_deref().unwrap_or_default())),
        Error::OrderAboveSmoothness { .. } | Error::OrderTooHigh { .. } => {
            Failure(format!("{} --kernel {}: {e}", order_flag(args), args.kernel))
        }
        _ => Failure(e.to_string()),
    }
}

/// `ksph: 10000 targets: 9987 ok, 13 ill_conditioned` (ok always, other statuses when present;
/// with the fallback, `9987 ok (12 at a lower order)`).
fn summary(evaluation: &Evaluation, fallback: bool) -> String {
    let parts: Vec<String> = evaluation
        .status_counts()
        .into_iter()
        .filter(|&(s, n)| s.is_ok() || n > 0)
        .map(|(s, n)| match (s.is_ok(), fallback) {
            (true, true) => format!("{n} ok ({} at a lower order)", evaluation.lower_order_count()),
            _ => format!("{n} {}", s.name()),
        })
        .collect();
    format!("ksph: {} targets: {}", evaluation.len(), parts.join(", "))
}

pub fn run(args: &ApproxArgs) -> Result<ExitCode, Failure> {
    let flags = check_flags(args)?;
    let mut input = snapshot::read(&args.particles, &args.input)?;
    let (smoothing, note) = smoothing(args, input.has_smoothing_lengths())?;
    let grid = Grid::from_args(&args.grid, &input)?;
    let particles = input.particle_set(flags.kernel, matches!(smoothing, Smoothing::PerParticle))?;
    let dim = input.dim;
    let method = if args.plain {
        Method::PlainSph
    } else {
        Method::Corrected
    };
    let mut config = Config::new(flags.kernel, flags.order, smoothing).method(method);
    // Only the requested rows are kept; `columns` says what is written per field.
    let columns = match &flags.request {
        Some(request) => {
            let failure = |e| Failure(format!("--derivs {}: {e}", args.derivs.as_deref().unwrap_or_default()));
            let derivatives = request.derivatives(dim).map_err(failure)?;
            let columns = request.columns(dim).map_err(failure)?;
            // The library checks the columns it is told of: an overflowing Laplacian is non_finite.
            config = config.derivatives(derivatives).columns(columns.clone());
            Some(columns)
        }
        None => None,
    };
    if let Some(x) = args.rcond_min {
        config = config.rcond_min(x);
    }
    let fallback = args.fallback.as_deref() == Some("lower-order");
    if fallback {
        config = config.fallback(Fallback::LowerOrder);
    }
    let approximator =
        Approximator::new(&particles, config.refine(args.refine)).map_err(|e| config_failure(args, e))?;

    let columns = columns.unwrap_or_else(|| approximator.derivatives().into_iter().map(Column::Derivative).collect());
    let field_names = input.field_names();
    let mut header = csv_output::header(dim, &field_names, &columns);
    if fallback {
        header.insert(header.len() - 1, "order_used".into());
    }
    if let Some(name) = csv_output::repeated_name(&header) {
        let at = match input.header_line {
            Some(line) => format!("{}, line {line}", args.particles.display()),
            None => input.describe(),
        };
        return Err(Failure(format!(
            "{at}: the output would have two columns named {name:?} (a field is named like a \
             coordinate, rcond, order_used, status or another field's derivative); rename the field"
        )));
    }
    let quantities: Vec<String> = field_names
        .iter()
        .flat_map(|f| columns.iter().map(move |c| c.name(f)))
        .collect();
    let shown = image_quantity(args, grid.as_ref(), &quantities)?;
    let target_coords;
    let targets: &[f64] = match (&args.targets, &grid) {
        (Some(path), _) => {
            target_coords = read_target_file(path, dim, &args.particles)?;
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
    if !approximator.uses_generated_code() {
        eprintln!(
            "note: (d={}, k={}) is not generated in this build; using the reference path (slower)",
            dim,
            approximator.config().order
        );
    }

    let fields: Vec<&[f64]> = input.fields.iter().map(|f| f.values.as_slice()).collect();
    let progress = Progress::new(targets.len() / dim);
    let evaluation = approximator
        .evaluate_with_progress(targets, &fields, &|done| progress.update(done))
        .map_err(|e| Failure(e.to_string()))?;
    progress.finish();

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
        order_used: fallback,
        info: run_info(args, &input, &approximator, &summary),
    };
    if let (Some(path), Some(grid), Some(shown)) = (&args.grid.image, &grid, shown) {
        render_image(path, grid, &results, shown)?;
    }
    destination.write(&results)?;
    eprintln!("{summary}");
    let all_ok = evaluation.status_counts().iter().all(|&(s, n)| s.is_ok() || n == 0);
    Ok(if args.strict && !all_ok {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}

/// Target coordinates from `--targets`: `.npy`/`.npz` by extension, else CSV.
fn read_target_file(path: &std::path::Path, dim: usize, particles: &std::path::Path) -> Result<Vec<f64>, Failure> {
    let extension = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    match extension.as_deref() {
        Some("npy" | "npz") => snapshot::read_npy_targets(path, dim, particles),
        _ => read_targets(path, dim, particles),
    }
}

/// The quantity `--image` draws (checked before the work): `--show`, or the first output column.
/// `rcond` may be shown too.
fn image_quantity<'q>(
    args: &ApproxArgs,
    grid: Option<&Grid>,
    quantities: &'q [String],
) -> Result<Option<&'q str>, Failure> {
    let (Some(path), Some(grid)) = (&args.grid.image, grid) else {
        return Ok(None);
    };
    if grid.axes.len() != 2 {
        return Err(Failure(format!(
            "--image {}: a map needs a grid over two axes (this one has {}; slice a 3-D box with --slice)",
            path.display(),
            grid.axes.len()
        )));
    }
    const RCOND: &str = "rcond";
    match args.grid.show.as_deref() {
        None => Ok(quantities.first().map(String::as_str)),
        Some(RCOND) => Ok(Some(RCOND)),
        Some(name) => match quantities.iter().find(|q| *q == name) {
            Some(q) => Ok(Some(q.as_str())),
            None => Err(Failure(format!(
                "--show {name}: not an output column of this run (they are {}, and rcond)",
                quantities.join(", ")
            ))),
        },
    }
}

/// Draws the map of `shown` over the grid.
fn render_image(path: &std::path::Path, grid: &Grid, r: &Results, shown: &str) -> Result<(), Failure> {
    let values: Vec<f64> = if shown == "rcond" {
        (0..r.evaluation.len())
            .map(|t| r.evaluation.rcond(t).unwrap_or(f64::NAN))
            .collect()
    } else {
        r.data().find(|c| c.name == shown).map(|c| c.values).unwrap_or_default()
    };
    let axes = ["x", "y", "z"];
    let slice = grid.slice_text();
    let config = &r.info;
    let get = |k: &str| {
        config
            .pairs
            .iter()
            .find(|(n, _)| *n == k)
            .map(|(_, v)| v.as_str())
            .unwrap_or("")
    };
    let title = format!(
        "{shown} from {}{}{}  (order {}, {})",
        r.snapshot.describe(),
        if slice.is_empty() { "" } else { " at " },
        slice,
        get("order"),
        get("kernel"),
    );
    let map = image::Map {
        grid,
        values: &values,
        title,
        label: shown.to_string(),
        axis_labels: [axes[grid.axes[0]].to_string(), axes[grid.axes[1]].to_string()],
    };
    image::render(path, &map)
}

/// The run's attributes for the array formats.
fn run_info(args: &ApproxArgs, input: &Snapshot, approximator: &Approximator, summary: &str) -> RunInfo {
    let c = approximator.config();
    let mut pairs: Vec<(&'static str, String)> = vec![
        ("ksph_version", env!("CARGO_PKG_VERSION").to_string()),
        ("kernel", c.kernel.name().to_string()),
        ("order", c.order.to_string()),
        (
            "method",
            if args.plain {
                "plain SPH"
            } else {
                "corrected (docs/method.md §3)"
            }
            .to_string(),
        ),
        ("smoothing", describe_smoothing(c.smoothing)),
        (
            "h_convention",
            match (&input.smoothing, c.smoothing) {
                (Some(h), Smoothing::PerParticle) => {
                    format!("{}: {}", h.source, h.convention.describe(c.kernel, input.dim))
                }
                _ => "not used (one h, or a neighbour count, from the flags)".to_string(),
            },
        ),
        ("source", input.path.display().to_string()),
        ("source_format", input.format.name().to_string()),
        ("status_counts", summary.trim_start_matches("ksph: ").to_string()),
    ];
    if let Some(g) = &input.group {
        pairs.push(("particle_type", g.clone()));
    }
    if let Some(b) = &input.box_size {
        pairs.push((
            "box_size",
            b.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(", "),
        ));
    }
    pairs.push((
        "periodic",
        match input.periodic {
            Some(true) => "yes (the header says so; the evaluation treats the box as open)",
            Some(false) => "no",
            None => "not stated in the file",
        }
        .to_string(),
    ));
    if let Some(t) = input.time {
        pairs.push(("time", t.to_string()));
    }
    RunInfo { pairs }
}

fn describe_smoothing(s: Smoothing) -> String {
    match s {
        Smoothing::Fixed(h) => format!("one h = {h} for every particle and target"),
        Smoothing::PerParticle => "per particle (each particle's kernel uses its own h)".into(),
        Smoothing::Adaptive { neighbours } => format!("per target, the {neighbours} nearest particles"),
        _ => format!("{s:?}"),
    }
}
