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
/// cluster loses more to rounding as `k` grows (docs/fast-gauss.md, "Rounding").
pub const MAX_ORDER: u32 = 4;

/// What [`crate::Error::FastGaussUnsupported`] says of smoothing lengths other than one fixed `h`.
pub const ONE_WIDTH_ONLY: &str = "adaptive or per-particle smoothing lengths (it expands Gaussians of one width h)";

/// A tolerance the transform takes: in (0, 1).
pub fn check_tolerance(tolerance: f64) -> Result<(), crate::Error> {
    if tolerance > 0.0 && tolerance < 1.0 {
        Ok(())
    } else {
        Err(crate::Error::BadTolerance { value: tolerance })
    }
}

/// Whether the backend serves `order` at all (up to [`MAX_ORDER`]); whether it serves it at a
/// given tolerance also depends on the dimension: [`plan_for_order`].
pub fn check_order(order: u32, tolerance: f64) -> Result<(), crate::Error> {
    if order > MAX_ORDER {
        return Err(crate::Error::FastGaussOrder {
            order,
            tolerance,
            why: format!("it serves orders up to {MAX_ORDER}"),
        });
    }
    Ok(())
}

/// The plan of the backend at `order` (moments of degree up to `2k`) in `dim` dimensions, or why
/// it cannot serve that order at `tolerance`: above [`MAX_ORDER`], or a rounding floor above it.
pub fn plan_for_order(tolerance: f64, dim: usize, order: u32) -> Result<Plan, crate::Error> {
    check_order(order, tolerance)?;
    Plan::new(tolerance, dim, 2 * order).map_err(|why| crate::Error::FastGaussOrder { order, tolerance, why })
}

/// Why the backend refuses `kind`, for the message of [`crate::Error::FastGaussKernel`].
pub fn kernel_hint(kind: crate::KernelKind) -> &'static str {
    if kind == crate::KernelKind::Gaussian {
        " (gaussian is cut at 3h, a jump no expansion reproduces; gaussian-uncut is the same exp(-q²) over all space)"
    } else {
        " (the transform expands the Gaussian)"
    }
}
