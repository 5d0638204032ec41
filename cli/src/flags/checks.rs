//! What the flags of `approx` and `audit` name, and the library's errors turned back into the
//! flag they come from: the checks that need no file, so that a typo costs no reading.

use super::shared::KernelArgs;
use crate::failure::Failure;
use ksph::approximator::MAX_ORDER;
use ksph::{Error, Kernel, KernelKind, Smoothing};
use std::path::Path;

/// How the flags an error can be about were given, for messages: `--order 2` or
/// `--derivs gradient`, the `--derivs` list, the kernel's name.
pub struct Given<'a> {
    pub order: String,
    pub derivs: Option<&'a str>,
    pub kernel: &'a str,
}

/// `--kernel NAME` as a kernel.
pub fn kernel(args: &KernelArgs) -> Result<KernelKind, Failure> {
    args.name.parse().map_err(|e: Error| Failure(format!("--kernel: {e}")))
}

/// The order, the kernel's smoothness at it, the smoothing length and the thresholds, checked as
/// the library will check them.
pub fn order_and_thresholds(
    given: &Given,
    kernel: KernelKind,
    order: u32,
    h: Option<f64>,
    rcond_min: Option<f64>,
    lambda_max: Option<f64>,
) -> Result<(), Failure> {
    if order > MAX_ORDER {
        let e = Error::OrderTooHigh { order, max: MAX_ORDER };
        return Err(Failure(format!("{}: {e}", given.order)));
    }
    // Smoothness does not depend on the dimension: 1-D stands for any.
    Kernel::new(kernel, 1, order).map_err(|e| Failure(format!("{} --kernel {}: {e}", given.order, given.kernel)))?;
    if let Some(h) = h
        && !(h.is_finite() && h > 0.0)
    {
        return Err(Failure(format!("--h {h}: {}", Error::BadSmoothingLength { value: h })));
    }
    if let Some(x) = rcond_min
        && !(0.0..1.0).contains(&x)
    {
        return Err(Failure(format!(
            "--rcond-min {x}: {}",
            Error::BadThreshold { value: x }
        )));
    }
    if let Some(x) = lambda_max
        && (x.is_nan() || x <= 0.0)
    {
        return Err(Failure(format!(
            "--lambda-max {x}: {}",
            Error::BadLambdaThreshold { value: x }
        )));
    }
    Ok(())
}

/// The smoothing length from the flags and the file, and the note to print if a flag overrides
/// the file's `h` column.
pub fn smoothing(
    args: &KernelArgs,
    particles: &Path,
    has_column: bool,
) -> Result<(Smoothing, Option<String>), Failure> {
    let file = particles.display();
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
pub fn config_failure(given: &Given, e: Error) -> Failure {
    let derivs = given.derivs.unwrap_or_default();
    match e {
        Error::TooFewNeighboursRequested { requested, .. } => Failure(format!("--neighbors {requested}: {e}")),
        Error::BadThreshold { value } => Failure(format!("--rcond-min {value}: {e}")),
        Error::BadLambdaThreshold { value } => Failure(format!("--lambda-max {value}: {e}")),
        Error::BadSmoothingLength { value } => Failure(format!("--h {value}: {e}")),
        Error::BadDerivative { .. } | Error::CurlDimension { .. } => Failure(format!("--derivs {derivs}: {e}")),
        Error::NeedsVector { .. } => Failure(format!(
            "--derivs {derivs}: {e}; name the component columns of one with --vector U,V[,W]"
        )),
        Error::BadVector { .. } => Failure(format!("--vector: {e}")),
        Error::OrderAboveSmoothness { .. } | Error::OrderTooHigh { .. } => {
            Failure(format!("{} --kernel {}: {e}", given.order, given.kernel))
        }
        // `approx`'s fast-Gauss checks refuse these first, with the other flag named; kept so
        // that the library's refusal still names --fast-gauss.
        Error::BadTolerance { .. } => Failure(format!("--fast-gauss: {e}")),
        Error::FastGaussKernel { .. } => Failure(format!(
            "--kernel {} --fast-gauss: {e}; use --kernel gaussian-uncut",
            given.kernel
        )),
        Error::FastGaussOrder { .. } => Failure(format!("{} --fast-gauss: {e}", given.order)),
        Error::FastGaussUnsupported { .. } => Failure(format!("--fast-gauss: {e}")),
        _ => Failure(e.to_string()),
    }
}
