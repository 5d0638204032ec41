//! The scratch space of the generated path, reused from target to target.

use crate::solve::batch::Batch;
use crate::solve::conditioning::FieldScale;

/// Scratch space reused from target to target (one per thread).
#[derive(Default)]
pub struct Workspace {
    pub(crate) batch: Batch,
    /// Kernel-derivative rows `W` (stencils and plain SPH).
    pub(crate) w: Vec<f64>,
    /// Right-hand sides, `M` per field.
    pub(crate) b: Vec<f64>,
    /// Residuals at the neighbours (refinement against the data).
    pub(crate) r: Vec<f64>,
    /// Lane accumulators of the right-hand-side moments.
    pub(crate) t: Vec<[f64; crate::simd::LANES]>,
    pub(crate) scales: Vec<FieldScale>,
    /// Kernel-derivative rows of the neighbours the amplification indicator runs over.
    pub(crate) w_seen: Vec<f64>,
    /// The order-`(k−1)` solutions, `M` per field (docs/method.md §12).
    pub(crate) low: Vec<f64>,
    /// The error estimate of the last solve, laid out like its derivatives.
    pub(crate) est: Vec<f64>,
}

impl Workspace {
    /// The error estimate of the last [`solve`](crate::solve::system::solve) through this
    /// workspace (docs/method.md §12), laid out like its `out`: `|ĉ_α − ĉ'_α|` in the data's units
    /// for `|α| < k` (`ĉ'` the order-`(k−1)` solution on the same neighbours), `Λ̂_α max_j |r_j|`
    /// for `|α| = k` (the order-`k` residuals at the neighbours); NaN where there is none
    /// (the target failed, plain SPH, `Λ̂` off for `|α| = k`).
    pub fn error_estimate(&self) -> &[f64] {
        &self.est
    }
}
