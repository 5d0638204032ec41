//! Helpers shared by the test modules.

pub mod highprec;

use ksph::kernel::{Kernel, KernelKind};
use ksph::multi_index;
use ksph::neighbourhood::Neighbourhood;
use ksph::reference;

/// Machine epsilon.
pub const EPS: f64 = f64::EPSILON;

/// The kernels smooth enough for order `k`.
pub fn kernels_for(k: u32) -> Vec<KernelKind> {
    KernelKind::ALL
        .into_iter()
        .filter(|kind| kind.smoothness().is_none_or(|s| s >= k))
        .collect()
}

/// `κ₁(Â)` of the neighbourhood's scaled system, from the reference assembly and an exact
/// inverse (the independent yardstick of METHOD.md §3's tolerance).
pub fn condition(nb: &Neighbourhood, kernel: &Kernel, order: u32) -> f64 {
    let (a, _, _) = reference::assemble(nb, kernel, order);
    1.0 / reference::reciprocal_condition(&a)
}

/// Every generated `(d, k)` pair.
pub fn generated_pairs() -> Vec<(usize, u32)> {
    ksph::generated::GENERATED_PAIRS.to_vec()
}

/// `M`.
pub fn unknowns(d: usize, k: u32) -> usize {
    multi_index::count(d, k)
}
