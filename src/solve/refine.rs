//! One step of iterative refinement of a solved system `Â ĉ = b̂` (issue 3, "accuracy helpers"):
//! the residual `r = b̂ − Â ĉ`, a second solve `Â δ = r` with the same LU factors, `ĉ += δ`.
//!
//! What a step buys depends on how the residual is accumulated (docs/stability.md, "Accuracy
//! helpers", has the measurements):
//!
//! - [`Refinement::Fma`]: in `f64` with fused multiply-adds. Fixed-precision refinement: it makes
//!   the solve componentwise backward stable (Skeel 1980) but leaves the forward error at
//!   `ε κ`.
//! - [`Refinement::Compensated`]: each row's dot product accumulated in twice the working
//!   precision (Ogita, Rump & Oishi's `Dot2`: an exact product from one FMA, an exact sum from
//!   `TwoSum`), as if in 106-bit arithmetic, then rounded once. Mixed-precision refinement: while
//!   `ε κ ≪ 1` it brings ĉ to within a few `ε ‖ĉ‖` of the exact solution of the `f64` system
//!   `Â ĉ = b̂` as it was assembled. It cannot undo the rounding of the assembly itself
//!   (`Â` and `b̂` are sums over the neighbours carrying `~nε` relative errors), which is what
//!   limits polynomial reproduction (docs/method.md §3).

/// How the residual of the refinement step is accumulated, or no refinement.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum Refinement {
    /// No refinement (the default): one LU solve.
    #[default]
    None,
    /// One step, the residual in `f64` with fused multiply-adds.
    Fma,
    /// One step, the residual accumulated in twice the working precision (`Dot2`).
    Compensated,
    /// Against the data rather than the assembled system: the residual of the fit at the
    /// neighbours, `r_j = f_j − Σ_α ĉ_α y_j^α/α!` (in twice the working precision), projected
    /// like the data (`b̂(r) = W r`) and solved with the same factors; repeated (at most four
    /// steps) while the correction shrinks, since each step gains a factor `ε κ₁(Â)`. Unlike
    /// the two above it corrects the rounding of the assembly too: on minimal stencils it brings
    /// the result to the accuracy of a QR solve of the same fit (docs/stability.md, "Refinement
    /// against the data"). Costs a pass over the neighbours per step.
    Data,
}

impl From<bool> for Refinement {
    /// `true`: [`Refinement::Compensated`] (what `Config::refine(true)` always meant).
    fn from(on: bool) -> Refinement {
        if on { Refinement::Compensated } else { Refinement::None }
    }
}

/// `a + b = s + e` exactly (Knuth's TwoSum).
#[inline(always)]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let z = s - a;
    (s, (a - (s - z)) + (b - z))
}

/// `b − Σ_j a_j x_j` for one row, accumulated as [`Refinement`] says.
#[inline(always)]
pub(crate) fn residual_row(how: Refinement, b: f64, row: impl Iterator<Item = (f64, f64)>) -> f64 {
    match how {
        Refinement::Compensated => {
            let (mut s, mut c) = (b, 0.0);
            for (a, x) in row {
                // −a x = p + e exactly (one FMA), s + p = t + f exactly.
                let p = -a * x;
                let e = (-a).mul_add(x, -p);
                let (t, f) = two_sum(s, p);
                s = t;
                c += f + e;
            }
            s + c
        }
        _ => row.fold(b, |s, (a, x)| (-a).mul_add(x, s)),
    }
}

/// The residual `b − A x` of a fixed-size system.
#[inline(always)]
pub(crate) fn residual<const M: usize>(how: Refinement, a: &[[f64; M]; M], b: &[f64; M], x: &[f64; M]) -> [f64; M] {
    let mut r = [0.0; M];
    for ((ri, row), &bi) in r.iter_mut().zip(a).zip(b) {
        *ri = residual_row(how, bi, row.iter().copied().zip(x.iter().copied()));
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compensated_residual_is_exact_where_fma_rounds() {
        // 1 − (1 + 2^-52)(1 − 2^-52) = 2^-104 exactly: the compensated sum keeps it, and a
        // cancelling sum of large terms is recovered to the last bit.
        let u = f64::EPSILON;
        let r = residual_row(Refinement::Compensated, 1.0, [(1.0 + u, 1.0 - u)].into_iter());
        assert_eq!(r, u * u);
        let terms = [(1e17, 1.0), (1.0, 1.0), (-1e17, 1.0)];
        assert_eq!(residual_row(Refinement::Compensated, 0.0, terms.into_iter()), -1.0);
        assert_eq!(residual_row(Refinement::Fma, 0.0, terms.into_iter()), 0.0);
    }
}
