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

/// METHOD.md §3: `|c_α − D^α p| h^{|α|} ≤ C ε κ(Â) max_j |f_j|` with `C = n + 4M` for `n`
/// neighbours and `M` unknowns: the sums over neighbours carry a relative error up to `γ_n ≈ nε`,
/// the LU factorisation and solve a backward error up to `γ_{3M}`, and the test's own evaluation
/// of the polynomial one rounding per term (`≤ M`). The observed constants are far smaller (the
/// test prints them), as rounding errors rarely add up in the worst way.
pub fn c_reproduction(n: usize, m: usize) -> f64 {
    (n + 4 * m) as f64
}

/// `M`.
pub fn unknowns(d: usize, k: u32) -> usize {
    multi_index::count(d, k)
}
