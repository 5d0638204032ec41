//! The library's errors turned back into the flags they come from: ONE table from
//! [`ksph::Param`] to the flag that sets it ([`flag`]), used for every configuration error of
//! `approx`, `audit` and `tradeoff`, and the smoothing length the flags choose. The checks
//! themselves are the library's (`Config::check`, `Approximator::new`): no refusal is written
//! here.

use super::shared::KernelArgs;
use crate::failure::Failure;
use ksph::{Error, KernelKind, Param, Smoothing};
use std::path::Path;

/// The flags as given, for messages: what each parameter's flag says.
#[derive(Default)]
pub struct Given {
    /// `--order 2`, or `--derivs gradient` when it set the order.
    pub order: String,
    pub derivs: Option<String>,
    /// The kernel's flag and name: `--kernel gaussian`, `--kernels wendland-c4`.
    pub kernel: String,
    pub h: Option<f64>,
    pub neighbours: Option<usize>,
    pub rcond_min: Option<f64>,
    pub lambda_max: Option<f64>,
    pub fit_ratio_max: Option<f64>,
    pub refine: Option<String>,
    pub fallback: Option<String>,
    pub support: Option<String>,
    /// `--periodic x --box 0,0:1,1`, or where a snapshot's box came from.
    pub periodic: Option<String>,
    pub fast_gauss: Option<f64>,
    /// How to give one smoothing length in this subcommand (`give one --h H`), said when the
    /// fast Gauss transform refuses any other.
    pub one_width: &'static str,
}

impl Given {
    /// What the order, `--kernel`, `--h`, `--neighbors` and the thresholds say, shared by `approx`
    /// and `audit`.
    pub fn of(order: String, kernel: &KernelArgs, rcond_min: Option<f64>, lambda_max: Option<f64>) -> Given {
        Given {
            order,
            kernel: format!("--kernel {}", kernel.name),
            h: kernel.h,
            neighbours: kernel.neighbours,
            rcond_min,
            lambda_max,
            one_width: "give one --h H",
            ..Given::default()
        }
    }
}

/// The flag that sets `param`, as given; `None` for the inputs (their readers name the file,
/// line and column) and for a parameter no flag of this subcommand set.
pub fn flag(param: Param, given: &Given) -> Option<String> {
    Some(match param {
        Param::Kernel => given.kernel.clone(),
        Param::Order => given.order.clone(),
        Param::SmoothingLength => format!("--h {}", given.h?),
        Param::Neighbours => format!("--neighbors {}", given.neighbours?),
        Param::Method => "--plain".into(),
        Param::Backend => "--fast-gauss".into(),
        Param::RcondMin => format!("--rcond-min {}", given.rcond_min?),
        Param::LambdaMax => format!("--lambda-max {}", given.lambda_max?),
        Param::Amplification => "--lambda".into(),
        Param::FitRatioMax => format!("--fit-ratio-max {}", given.fit_ratio_max?),
        Param::Derivatives => format!("--derivs {}", given.derivs.as_deref()?),
        Param::Vectors => "--vector".into(),
        Param::Refine => format!("--refine {}", given.refine.as_deref()?),
        Param::Fallback => format!("--fallback {}", given.fallback.as_deref()?),
        Param::Support => format!("--support {}", given.support.as_deref()?),
        Param::SmoothingLengths => "the per-particle h column".into(),
        Param::PeriodicBox => given.periodic.clone()?,
        _ => return None,
    })
}

/// What to do instead, where the flag alone does not say.
fn hint(e: &Error, given: &Given) -> String {
    match e {
        Error::FastGaussKernel { .. } => "; use --kernel gaussian-uncut".into(),
        Error::FastGaussConflict {
            with: Param::Neighbours | Param::SmoothingLengths,
            ..
        } => format!("; {}", given.one_width),
        Error::NeedsVector { .. } => "; name the component columns of one with --vector U,V[,W]".into(),
        _ => String::new(),
    }
}

/// A configuration error (`Config::check`, `Approximator::new`), after the flag it is about:
/// `--rcond-min 2: …`; a refusal of the fast Gauss transform names both flags.
pub fn config_failure(given: &Given, e: Error) -> Failure {
    // Vector operators asked for without a vector: the culprit is the request.
    let param = match &e {
        Error::NeedsVector { .. } => Some(Param::Derivatives),
        // Inputs are named by their readers; the smoothing-length column only as a conflict.
        Error::FastGaussConflict { .. } => e.parameter(),
        _ => e
            .parameter()
            .filter(|&p| p != Param::SmoothingLengths && p != Param::PeriodicBox),
    };
    let Some(flag) = param.and_then(|p| flag(p, given)) else {
        return Failure(e.to_string());
    };
    let at = match (&e, given.fast_gauss) {
        // The kernel's smoothness bounds the order.
        (Error::OrderAboveSmoothness { .. } | Error::OrderTooHigh { .. }, _) => format!("{flag} {}", given.kernel),
        // A culprit that is not a flag (a header's box, the h column) follows the flag.
        (Error::FastGaussConflict { .. }, Some(t)) if !flag.starts_with("--") => {
            format!("--fast-gauss {t:e} with {flag}")
        }
        (Error::FastGaussConflict { .. } | Error::FastGaussKernel { .. } | Error::FastGaussOrder { .. }, Some(t)) => {
            format!("{flag} --fast-gauss {t:e}")
        }
        _ => flag,
    };
    Failure(format!("{at}: {e}{}", hint(&e, given)))
}

/// `--kernel NAME` as a kernel (the library's message names the valid ones).
pub fn kernel(args: &KernelArgs) -> Result<KernelKind, Failure> {
    args.name.parse().map_err(|e: Error| Failure(format!("--kernel: {e}")))
}

/// The smoothing the flags choose before the file is read: `--h`, `--neighbors`, or else the
/// file's `h` column (whether it has one is known once it is read: [`smoothing`]).
pub fn flag_smoothing(args: &KernelArgs) -> Smoothing {
    match (args.h, args.neighbours) {
        (Some(h), _) => Smoothing::Fixed(h),
        (None, Some(n)) => Smoothing::Adaptive { neighbours: n },
        (None, None) => Smoothing::PerParticle,
    }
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
