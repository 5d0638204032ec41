//! The yardstick of issue "ok must mean right": a weighted least-squares fit of the Taylor
//! polynomial on the same neighbours, solved by Householder QR with column pivoting (what
//! Compadre's GMLS does), independent of ksph's moment system.
//!
//! `min_c Σ_j w_j (f_j − Σ_α c_α y_j^α/α!)²` with `y_j = (x_j − x)/H` and Compadre's default
//! weight `w_j = ΔΩ_j (1 − r_j/ε)²` (its "power" weighting, p = 2, n = 1), `ε` the support radius
//! `R h` of the target: the neighbours are exactly those ksph sees. The result is in scaled
//! units, `ĉ_α = H^{|α|} D^α f(x)`.

use ksph::multi_index;
use ksph::neighbourhood::Neighbourhood;
use nalgebra::{DMatrix, DVector};

/// A least-squares fit and what its own rounding can be.
pub struct Fit {
    /// `ĉ`, in units of `H`.
    pub scaled: Vec<f64>,
    /// `κ₁(R) = ‖R‖₁ ‖R⁻¹‖₁` of the triangular factor solved with (`B P = Q R`, `B` the weighted
    /// monomial matrix), `R⁻¹` by back substitution.
    pub kappa: f64,
    /// `n` neighbours, `M` unknowns.
    pub n: usize,
    pub m: usize,
}

impl Fit {
    /// The fit's rounding floor relative to `max_j |f_j|`, `(n + 4M) ε κ₁` (the constant of
    /// docs/method.md §3: the sums over `n` neighbours, the factorisation and the triangular
    /// solve): an error below it says nothing about the fit but its rounding, so a yardstick
    /// `err / max(wls, floor)` never divides by a rounding accident.
    pub fn floor(&self) -> f64 {
        (self.n + 4 * self.m) as f64 * f64::EPSILON * self.kappa
    }
}

/// The fit, or `None` when the weighted monomial matrix has numerical rank below `M` (a pivot
/// below `n ε` times the first).
pub fn solve(nb: &Neighbourhood, order: u32, support: f64, values: &[f64]) -> Option<Fit> {
    let alphas = multi_index::up_to(nb.dim, order);
    let (n, m) = (nb.len(), alphas.len());
    if n < m {
        return None;
    }
    let mut b = DMatrix::zeros(n, m);
    let mut rhs = DVector::zeros(n);
    for j in 0..n {
        let r = ksph::kernel::norm(&nb.offset[j], nb.dim);
        let eps = support * nb.h[j];
        let w = nb.volume[j] * (1.0 - r / eps).max(0.0).powi(2);
        let s = w.sqrt();
        let y = nb.offset[j].map(|v| v / nb.scale);
        for (c, a) in alphas.iter().enumerate() {
            b[(j, c)] = s * a.monomial(&y) / a.factorial();
        }
        rhs[j] = s * values[j];
    }
    let qr = b.col_piv_qr();
    let r = qr.r();
    let first = r[(0, 0)].abs();
    let tolerance = n as f64 * f64::EPSILON * first;
    if (0..m).any(|i| r[(i, i)].abs().is_nan() || r[(i, i)].abs() <= tolerance) {
        return None;
    }
    let norm1 = |a: &DMatrix<f64>| a.column_iter().map(|c| c.abs().sum()).fold(0.0, f64::max);
    let mut inverse = DMatrix::identity(m, m);
    if !r.solve_upper_triangular_mut(&mut inverse) {
        return None;
    }
    let kappa = norm1(&r) * norm1(&inverse);
    qr.q_tr_mul(&mut rhs);
    let mut z = DVector::from_iterator(m, rhs.iter().take(m).copied());
    if !r.solve_upper_triangular_mut(&mut z) {
        return None;
    }
    qr.p().inv_permute_rows(&mut z);
    Some(Fit {
        scaled: z.iter().copied().collect(),
        kappa,
        n,
        m,
    })
}
