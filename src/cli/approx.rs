//! `ksph approx`: the thin layer between files and the library. It checks the flags, reads the
//! files, builds a `ParticleSet`, a `Config` and an `Approximator` (whose errors get the flag or
//! file they come from), evaluates, writes, and sums the statuses up on stderr.

use super::csv_input::{ParticleFile, read_targets};
use super::csv_output;
use super::progress::Progress;
use super::{ApproxArgs, Failure};
use ksph::approximator::MAX_ORDER;
use ksph::{Approximator, Config, Error, Evaluation, Kernel, KernelKind, Method, Smoothing};
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::process::ExitCode;

/// The checks that need no file, done first so that a typo costs no reading.
pub(super) fn check_flags(args: &ApproxArgs) -> Result<KernelKind, Failure> {
    let kernel: KernelKind = args
        .kernel
        .parse()
        .map_err(|e: Error| Failure(format!("--kernel: {e}")))?;
    if args.order > MAX_ORDER {
        let e = Error::OrderTooHigh {
            order: args.order,
            max: MAX_ORDER,
        };
        return Err(Failure(format!("--order {}: {e}", args.order)));
    }
    // Smoothness does not depend on the dimension: 1-D stands for any.
    Kernel::new(kernel, 1, args.order)
        .map_err(|e| Failure(format!("--order {} --kernel {}: {e}", args.order, args.kernel)))?;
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
    Ok(kernel)
}

/// The smoothing length from the flags and the file, and the note to print if a flag overrides
/// the file's `h` column.
pub(super) fn smoothing(args: &ApproxArgs, has_column: bool) -> Result<(Smoothing, Option<String>), Failure> {
    let file = args.particles.display();
    let note = |flag: &str| has_column.then(|| format!("ksph: note: {flag} overrides the h column of {file}"));
    match (args.h, args.neighbors) {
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
        Error::TooFewNeighborsRequested { requested, .. } => Failure(format!("--neighbors {requested}: {e}")),
        Error::BadThreshold { value } => Failure(format!("--rcond-min {value}: {e}")),
        Error::BadSmoothingLength { value } => Failure(format!("--h {value}: {e}")),
        Error::OrderAboveSmoothness { .. } | Error::OrderTooHigh { .. } => {
            Failure(format!("--order {} --kernel {}: {e}", args.order, args.kernel))
        }
        _ => Failure(e.to_string()),
    }
}

/// `ksph: 10000 targets: 9987 ok, 13 ill_conditioned` (ok always, other statuses when present).
fn summary(evaluation: &Evaluation) -> String {
    let parts: Vec<String> = evaluation
        .status_counts()
        .into_iter()
        .filter(|&(s, n)| s.is_ok() || n > 0)
        .map(|(s, n)| format!("{n} {}", s.name()))
        .collect();
    format!("ksph: {} targets: {}", evaluation.len(), parts.join(", "))
}

pub fn run(args: &ApproxArgs) -> Result<ExitCode, Failure> {
    let kernel = check_flags(args)?;
    let file = ParticleFile::read(&args.particles)?;
    let particles = file.particle_set()?;
    let (smoothing, note) = smoothing(args, file.has_smoothing_lengths())?;
    let method = if args.plain {
        Method::PlainSph
    } else {
        Method::Corrected
    };
    let mut config = Config::new(kernel, args.order, smoothing).method(method);
    if let Some(x) = args.rcond_min {
        config = config.rcond_min(x);
    }
    let approximator = Approximator::new(&particles, config).map_err(|e| config_failure(args, e))?;

    let header = csv_output::header(file.dim, &file.field_names, &approximator.derivatives());
    if let Some(name) = csv_output::repeated_name(&header) {
        return Err(Failure(format!(
            "{}, line {}: the output would have two columns named {name:?} (a field is named like a \
             coordinate, rcond, status or another field's derivative); rename the field",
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
            file.dim, args.order
        );
    }

    let fields: Vec<&[f64]> = file.fields.iter().map(Vec::as_slice).collect();
    let progress = Progress::new(targets.len() / file.dim);
    let evaluation = approximator
        .evaluate_with_progress(targets, &fields, &|done| progress.update(done))
        .map_err(|e| Failure(e.to_string()))?;
    progress.finish();

    match csv_output::write(&mut out, &header, file.dim, targets, &evaluation).and_then(|()| out.flush()) {
        Ok(()) => {}
        // The reader went away (`ksph approx … | head`): not an error of ours.
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => {}
        Err(e) => return Err(Failure(format!("cannot write {out_name}: {e}"))),
    }
    eprintln!("{}", summary(&evaluation));
    let all_ok = evaluation.status_counts().iter().all(|&(s, n)| s.is_ok() || n == 0);
    Ok(if args.strict && !all_ok {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
