//! The improved fast Gauss transform for the uncut Gaussian (docs/fast-gauss.md): the moments of
//! every target's system from truncated Taylor expansions about clusters of particles, whose cost
//! per target does not grow with `h/Δx` as the direct sums' does.
//!
//! [`GaussTransform`] is the transform itself (polynomial-weighted Gauss sums at any target, each
//! within `tolerance · Σ|weights|` of the direct sum); [`Plan`] the parameters its a priori bound
//! chose; `Backend::FastGauss` runs an [`crate::Approximator`] on it.

pub mod bound;
mod cluster;
pub(crate) mod solve;
mod transform;

pub use bound::{Level, Plan};
pub use transform::{BatchScratch, GaussTransform, Scratch};

/// The highest order the backend serves: the moments reach degree `2k`, whose expansion about a
/// cluster loses about `(R + r)^{2k}` to rounding (docs/fast-gauss.md, "Rounding").
pub const MAX_ORDER: u32 = 4;

/// Why the backend refuses `kind`, for the message of [`crate::Error::FastGaussKernel`].
pub fn kernel_hint(kind: crate::KernelKind) -> &'static str {
    if kind == crate::KernelKind::Gaussian {
        " (gaussian is cut at 3h, a jump no expansion reproduces; gaussian-uncut is the same exp(-q²) over all space)"
    } else {
        " (the transform expands the Gaussian)"
    }
}
