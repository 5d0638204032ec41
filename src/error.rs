//! Errors as typed values: each names the culprit (which particle, which component, which value).
//!
//! A leaf of the crate: it imports nothing from the layers above, so every layer can return it.
//! Where a message lists the valid choices (kernels, derivative names), the layer that knows
//! them fills the list in.

/// Everything that can be wrong with a request. No user input makes ksph panic.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    #[error("the particle set is empty")]
    EmptyParticleSet,
    #[error("dimension {dim} is not supported (ksph works in 1, 2 or 3 dimensions)")]
    Dimension { dim: usize },
    #[error("{what} has {found} values, expected {expected}")]
    Length {
        what: String,
        expected: usize,
        found: usize,
    },
    #[error("{what} of {item} {index} is {value}, which is not finite")]
    NonFinite {
        what: String,
        item: &'static str,
        index: usize,
        value: f64,
    },
    #[error("the volume of particle {index} is {value}; volumes must be > 0")]
    NonPositiveVolume { index: usize, value: f64 },
    #[error("the smoothing length of particle {index} is {value}; smoothing lengths must be > 0")]
    NonPositiveSmoothingLength { index: usize, value: f64 },
    #[error("the smoothing length {value} must be finite and > 0")]
    BadSmoothingLength { value: f64 },
    #[error("unknown kernel {name:?}; the known kernels are {known}")]
    UnknownKernel { name: String, known: String },
    #[error("order {order} is above the smoothness of the {kernel} kernel, which is smooth to order {smoothness}")]
    OrderAboveSmoothness {
        /// The kernel's name (`wendland-c2`, …), as `KernelKind::name` spells it.
        kernel: &'static str,
        order: u32,
        smoothness: u32,
    },
    #[error("order {order} is too high: ksph supports orders up to {max}")]
    OrderTooHigh { order: u32, max: u32 },
    #[error("{requested} neighbours per target are fewer than the {unknowns} needed at order {order} in {dim}-D")]
    TooFewNeighboursRequested {
        requested: usize,
        unknowns: usize,
        order: u32,
        dim: usize,
    },
    #[error("the targets are {found}-dimensional but the particles are {expected}-dimensional")]
    TargetDimension { expected: usize, found: usize },
    #[error("per-particle smoothing lengths were asked for, but the particle set has none")]
    MissingSmoothingLengths,
    #[error("unknown derivative {name:?} in {dim}-D (use letters among {})", &"xyz"[..(*dim).min(3)])]
    BadDerivative { name: String, dim: usize },
    #[error("unknown derivative name {name:?}; the valid names are {valid}")]
    UnknownQuantity { name: String, valid: &'static str },
    #[error("order {order} is below the order {needed} that {name} needs")]
    OrderBelowRequest { order: u32, needed: u32, name: String },
    #[error("the rcond threshold {value} must be in [0, 1)")]
    BadThreshold { value: f64 },
    #[error(
        "an adaptive support needs a growth factor above 1 and a finite limit at least as large, got growth {growth} and limit {max_factor}"
    )]
    BadSupportGrowth { growth: f64, max_factor: f64 },
    #[error("the amplification threshold (lambda_max) must be positive, got {value}")]
    BadLambdaThreshold { value: f64 },
    #[error("the fit-ratio threshold (fit_ratio_max) must be positive, got {value}")]
    BadFitRatioThreshold { value: f64 },
    #[error("the periodic box is invalid: {what}")]
    BadBox { what: String },
    #[error("particle {index} has {axis} = {value}, outside the periodic box [{lo}, {hi}] along {axis}")]
    /// A particle outside the closed box along a periodic axis (`PeriodicBox::wrap` moves data
    /// that drifted out back in).
    OutsideBox {
        index: usize,
        axis: char,
        value: f64,
        lo: f64,
        hi: f64,
    },
    #[error(
        "{what} h = {h} gives a kernel support R·h = {radius}, more than half the periodic box length along {axis} (L = {length}): a particle would be seen twice, directly and through the boundary (docs/method.md §11)"
    )]
    SupportExceedsBox {
        /// Which smoothing length: `the smoothing length`, `the smoothing length of particle 4`,
        /// `the adaptive smoothing length of target 7 (20 neighbours)`.
        what: String,
        /// The particle or target it belongs to (`("particle", 4)`), when there is one.
        item: Option<(&'static str, usize)>,
        h: f64,
        /// `R·h`.
        radius: f64,
        axis: char,
        length: f64,
    },
    #[error("vector {name}: {what}")]
    BadVector { name: String, what: String },
    #[error("{name} is an operator on vector fields, and no vector field was given")]
    /// A vector operator (`divergence`, `curl`, …) asked for with no `Vector` to apply it to.
    NeedsVector { name: String },
    #[error("the fast Gauss transform's tolerance must be in (0, 1), got {value}")]
    BadTolerance { value: f64 },
    #[error("the fast Gauss transform serves the kernel gaussian-uncut, not {kernel}{hint}")]
    FastGaussKernel { kernel: &'static str, hint: &'static str },
    #[error(
        "the fast Gauss transform cannot serve order {order} at tolerance {tolerance:e}: {why}; lower the order or loosen the tolerance"
    )]
    FastGaussOrder { order: u32, tolerance: f64, why: String },
    #[error("the fast Gauss transform does not support {what}")]
    /// A request the backend cannot serve whatever the configuration (stencils).
    FastGaussUnsupported { what: &'static str },
    #[error("the fast Gauss transform does not support {what}")]
    /// A configuration option the backend cannot serve: `with` names the option, `what` says
    /// what it asked for (`iterative refinement`, `adaptive support`, …).
    FastGaussConflict { with: Param, what: &'static str },
    #[error("the curl is not defined in {dim}-D (it is a scalar, the vorticity, in 2-D and a vector in 3-D)")]
    CurlDimension { dim: usize },
}

/// What an [`Error`] is about: a configuration field, a part of the request or an input. The
/// library's message is complete on its own; a front end prints it after its own name for the
/// parameter (`--rcond-min`, `rcond_min`), so that no refusal is written twice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Param {
    /// `Config::kernel`.
    Kernel,
    /// `Config::order`.
    Order,
    /// The one smoothing length of `Smoothing::Fixed(h)`.
    SmoothingLength,
    /// The neighbour count of `Smoothing::Adaptive`.
    Neighbours,
    /// `Config::method` (plain SPH or corrected).
    Method,
    /// `Config::backend`: the fast Gauss transform's tolerance, or a request it cannot serve.
    Backend,
    /// `Config::rcond_min`.
    RcondMin,
    /// `Config::lambda_max`.
    LambdaMax,
    /// `Config::amplification` (on without a `lambda_max`).
    Amplification,
    /// `Config::fit_ratio_max`.
    FitRatioMax,
    /// The derivatives and columns asked for: `Config::derivatives`, `columns`,
    /// `vector_columns`, a `Request`'s names.
    Derivatives,
    /// `Config::vectors`: the vector fields among the fields.
    Vectors,
    /// `Config::refine`.
    Refine,
    /// `Config::fallback`.
    Fallback,
    /// `Config::support` (its growth and limit).
    Support,
    /// The particles' coordinates (and their dimension).
    Positions,
    /// The particles' volumes.
    Volumes,
    /// The per-particle smoothing lengths (`Smoothing::PerParticle`).
    SmoothingLengths,
    /// The fields evaluated (one value per particle each).
    Fields,
    /// The targets' coordinates.
    Targets,
    /// The periodic box.
    PeriodicBox,
}

impl Param {
    /// Every parameter, for the tables that name them (each front end has one).
    pub const ALL: [Param; 21] = [
        Param::Kernel,
        Param::Order,
        Param::SmoothingLength,
        Param::Neighbours,
        Param::Method,
        Param::Backend,
        Param::RcondMin,
        Param::LambdaMax,
        Param::Amplification,
        Param::FitRatioMax,
        Param::Derivatives,
        Param::Vectors,
        Param::Refine,
        Param::Fallback,
        Param::Support,
        Param::Positions,
        Param::Volumes,
        Param::SmoothingLengths,
        Param::Fields,
        Param::Targets,
        Param::PeriodicBox,
    ];
}

impl Error {
    /// The parameter this error is about, where there is one (`None` for limits of the machinery,
    /// such as an MPI message too long). A refusal that involves two parameters names the one to
    /// change: a smoothing length too wide for the periodic box names the smoothing length.
    pub fn parameter(&self) -> Option<Param> {
        use Param as P;
        Some(match self {
            Error::EmptyParticleSet | Error::Dimension { .. } => P::Positions,
            Error::Length { what, .. } => return length_parameter(what),
            Error::NonFinite { what, item, .. } => match *item {
                "target" => P::Targets,
                "particle" if what.starts_with("coordinate") => P::Positions,
                "particle" if what.starts_with("volume") => P::Volumes,
                "particle" if what.starts_with("smoothing length") => P::SmoothingLengths,
                "particle" if what.starts_with("the value of field") => P::Fields,
                _ => return None,
            },
            Error::NonPositiveVolume { .. } => P::Volumes,
            Error::NonPositiveSmoothingLength { .. } | Error::MissingSmoothingLengths => P::SmoothingLengths,
            Error::BadSmoothingLength { .. } => P::SmoothingLength,
            Error::UnknownKernel { .. } | Error::FastGaussKernel { .. } => P::Kernel,
            Error::OrderAboveSmoothness { .. } | Error::OrderTooHigh { .. } | Error::FastGaussOrder { .. } => P::Order,
            Error::TooFewNeighboursRequested { .. } => P::Neighbours,
            Error::TargetDimension { .. } => P::Targets,
            Error::BadDerivative { .. }
            | Error::UnknownQuantity { .. }
            | Error::OrderBelowRequest { .. }
            | Error::CurlDimension { .. } => P::Derivatives,
            Error::BadThreshold { .. } => P::RcondMin,
            Error::BadSupportGrowth { .. } => P::Support,
            Error::BadLambdaThreshold { .. } => P::LambdaMax,
            Error::BadFitRatioThreshold { .. } => P::FitRatioMax,
            Error::BadBox { .. } | Error::OutsideBox { .. } => P::PeriodicBox,
            Error::SupportExceedsBox { item, .. } => match item {
                None => P::SmoothingLength,
                Some(("target", _)) => P::Neighbours,
                Some(_) => P::SmoothingLengths,
            },
            Error::BadVector { .. } | Error::NeedsVector { .. } => P::Vectors,
            Error::BadTolerance { .. } | Error::FastGaussUnsupported { .. } => P::Backend,
            Error::FastGaussConflict { with, .. } => *with,
        })
    }
}

/// Which input a length mismatch is about, from the `what` its layer wrote (`the volumes`,
/// `field 2`, `the particle coordinates (2 per particle)`, …).
fn length_parameter(what: &str) -> Option<Param> {
    const PREFIXES: [(&str, Param); 6] = [
        ("the particle ", Param::Positions),
        ("the target ", Param::Targets),
        ("the volumes", Param::Volumes),
        ("the smoothing lengths", Param::SmoothingLengths),
        ("field ", Param::Fields),
        ("the periodic box", Param::PeriodicBox),
    ];
    PREFIXES
        .iter()
        .find(|(p, _)| what.starts_with(p))
        .map(|&(_, param)| param)
}
