//! Errors as typed values: each names the culprit (which particle, which component, which value).

use crate::kernel::KernelKind;

/// Everything that can be wrong with a request. No user input makes ksph panic.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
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
    #[error("unknown kernel {name:?}; the known kernels are {}", KernelKind::names().join(", "))]
    UnknownKernel { name: String },
    #[error("order {order} is above the smoothness of the {kernel} kernel, which is smooth to order {smoothness}")]
    OrderAboveSmoothness {
        kernel: KernelKind,
        order: u32,
        smoothness: u32,
    },
    #[error("order {order} is too high: ksph supports orders up to {max}")]
    OrderTooHigh { order: u32, max: u32 },
    #[error("{requested} neighbours per target are fewer than the {unknowns} needed at order {order} in {dim}-D")]
    TooFewNeighborsRequested {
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
    #[error(
        "unknown derivative name {name:?}; the valid names are {}",
        crate::request::VALID_NAMES
    )]
    UnknownQuantity { name: String },
    #[error("order {order} is below the order {needed} that {name} needs")]
    OrderBelowRequest { order: u32, needed: u32, name: String },
    #[error("the rcond threshold {value} must be in [0, 1)")]
    BadThreshold { value: f64 },
}
