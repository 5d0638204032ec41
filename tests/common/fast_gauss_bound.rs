//! The factors of the fast-Gauss backend's reproduction bound (docs/fast-gauss.md,
//! "Reproduction"), built from the public derivative tables, not from the backend's assembly.
//! Shared by `tests/fast_gauss.rs` and `cli/tests/fast_gauss.rs`.

use ksph::kernel::derivatives;
use ksph::multi_index;

/// `max_r Σ_α Σ_β |Q_{r,β}| / α!` and `max_r Σ_β |Q_{r,β}|`, with `Q_r = Σ_m (−2)^m P_{r,m}`:
/// how far moment errors of one unit move a row of `Â` and an entry of `b̂`
/// (src/fast_gauss/solve.rs).
pub fn moment_sensitivity(dim: usize, k: u32) -> (f64, f64) {
    let alphas = multi_index::up_to(dim, k);
    let inv_fact: f64 = alphas.iter().map(|a| 1.0 / a.factorial()).sum();
    let mut rows = 0.0f64;
    let mut rhs = 0.0f64;
    for entry in derivatives::table(dim, k) {
        let q: f64 = entry
            .terms
            .iter()
            .enumerate()
            .map(|(m, p)| 2f64.powi(m as i32) * p.iter().map(|t| t.1.abs()).sum::<f64>())
            .sum();
        rows = rows.max(q * inv_fact);
        rhs = rhs.max(q);
    }
    (rows, rhs)
}

/// `‖A⁻¹‖∞` from an explicit inverse.
pub fn inverse_norm(a: &nalgebra::DMatrix<f64>) -> f64 {
    let inv = a.clone().try_inverse().expect("invertible");
    inv.row_iter()
        .map(|r| r.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}
