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
}
