//! `ksph approx`: the thin layer between files and the library. It checks the flags, reads the
//! files, builds a `ParticleSet`, a `Config` and an `Approximator` (whose errors get the flag or
//! file they come from), evaluates, writes, and sums the statuses up on stderr.

use super::csv_input::{ParticleFile, read_targets};
use super::csv_output::{self, VectorOutput};
use super::progress::Progress;
use super::{ApproxArgs, Failure};
use super::{box_flags, vector_flags};
use ksph::approximator::MAX_ORDER;
use ksph::{Approximator, Column, Config, Error, Evaluation, Fallback, Kernel, KernelKind, Method, Request, Smoothing};
use std::fs::File;
use std::io::{self, BufWriter, Write};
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
    let file = ParticleFile::read(&args.particles)?;
    let periodic = box_flags::parse(args, file.dim)?;
    let vectors = vector_flags::parse(args, &file)?;
    let particles = box_flags::apply(args, &file, file.particle_set()?, periodic)?;
    // The library's errors, with the flag or file line they come from.
    let failure_of = |e: Error| box_flags::support_failure(args, &file, &e).unwrap_or_else(|| config_failure(args, e));
    let (smoothing, note) = smoothing(args, file.has_smoothing_lengths())?;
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
            let derivatives = request.derivatives(file.dim).map_err(failure)?;
            let columns = request.columns(file.dim).map_err(failure)?;
            vector_columns = request.vector_columns(file.dim).map_err(failure)?;
            // The library checks the columns it is told of: an overflowing Laplacian (or
            // divergence, curl, …) is non_finite.
            config = config.derivatives(derivatives).columns(columns.clone());
            Some(columns)
        }
        None => None,
    };
    config = config.vectors(vectors.clone(), vector_columns.clone());
    if let Some(x) = args.rcond_min {
        config = config.rcond_min(x);
    }
    let fallback = args.fallback.as_deref() == Some("lower-order");
    if fallback {
        config = config.fallback(Fallback::LowerOrder);
    }
    let approximator = Approximator::new(&particles, config.refine(args.refine)).map_err(failure_of)?;

    let columns = columns.unwrap_or_else(|| approximator.derivatives().into_iter().map(Column::Derivative).collect());
    let vector_output = VectorOutput {
        vectors: &vectors,
        columns: &vector_columns,
    };
    let mut header = csv_output::header(file.dim, &file.field_names, &columns, &vector_output);
    if fallback {
        header.insert(header.len() - 1, "order_used".into());
    }
    if let Some(name) = csv_output::repeated_name(&header) {
        return Err(Failure(format!(
            "{}, line {}: the output would have two columns named {name:?} (a field or vector is named \
             like a coordinate, rcond, order_used, status or another field's derivative); rename it",
            args.particles.display(),
            file.header_line
        )));
    }
    let target_coords;
    let targets: &[f64] = match &args.targets {
        Some(path) => {
            target_coords = read_targets(path, file.dim, &args.particles)?;
            &target_coords
        }
        None => &file.coords,
    };
    // Opened before the work, so that an unwritable path fails at once.
    let (mut out, out_name): (Box<dyn Write>, String) = match &args.out {
        Some(path) => {
            let f = File::create(path).map_err(|e| Failure(format!("cannot write {}: {e}", path.display())))?;
            (Box::new(BufWriter::new(f)), path.display().to_string())
        }
        None => (Box::new(BufWriter::new(io::stdout().lock())), "to stdout".into()),
    };
    if let Some(note) = note {
        eprintln!("{note}");
    }
    if !approximator.uses_generated_code() {
        eprintln!(
            "note: (d={}, k={}) is not generated in this build; using the reference path (slower)",
            file.dim,
            approximator.config().order
        );
    }

    let fields: Vec<&[f64]> = file.fields.iter().map(Vec::as_slice).collect();
    let progress = Progress::new(targets.len() / file.dim);
    let evaluation = approximator
        .evaluate_with_progress(targets, &fields, &|done| progress.update(done))
        .map_err(failure_of)?;
    progress.finish();

    match csv_output::write(
        &mut out,
        &header,
        file.dim,
        &columns,
        &vector_output,
        targets,
        &evaluation,
        fallback,
    )
    .and_then(|()| out.flush())
    {
        Ok(()) => {}
        // The reader went away (`ksph approx … | head`): not an error of ours.
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => {}
        Err(e) => return Err(Failure(format!("cannot write {out_name}: {e}"))),
    }
    eprintln!("{}", summary(&evaluation, fallback));
    let all_ok = evaluation.status_counts().iter().all(|&(s, n)| s.is_ok() || n == 0);
    Ok(if args.strict && !all_ok {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
