//! From the transform's moments to each target's system and its solution: the same scaled
//! system, checks, statuses and unscaling as the direct path (docs/method.md §3–§4, §9).
//!
//! For the Gaussian every radial function is a multiple of the first, `F_m = (−2)^m F_0`, so
//! the scaled kernel derivatives are `W_{rj} = G_j Q_r(y_j)` with `G_j = σ ΔΩ_j h^{-d} e^{−|y_j|²}`
//! and `Q_r = Σ_m (−2)^m P_{r,m}`, a polynomial of degree `|r|`. Hence
//! `Â_{rα} = (1/α!) Σ_β Q_{r,β} S_{α+β}` and `b̂_r = Σ_β Q_{r,β} T_β` with the moments
//! `S_γ = Σ_j G_j y_j^γ` (`|γ| ≤ 2k`) and `T_β = Σ_j G_j f_j y_j^β` (`|β| ≤ k`).

use super::transform::graded_index;
use crate::kernel::derivatives;
use crate::multi_index::{self, MultiIndex};
use crate::solve::reference;
use crate::solve::system::{FieldScale, Outcome, SystemSpec, finite_or_fail, rescale};
use crate::status::Status;
use nalgebra::{DMatrix, DVector};

/// Which moments make each entry of `Â` and `b̂`.
pub(crate) struct Assembly {
    m: usize,
    /// `|α|` of each unknown, for the unscaling.
    degrees: Vec<u32>,
    /// `Â_{rα} = Σ (coefficient · S_γ)` over `a_terms[r * m + α]`.
    a_terms: Vec<Vec<(usize, f64)>>,
    /// `b̂_r = Σ (coefficient · T_β)` over `b_terms[r]`.
    b_terms: Vec<Vec<(usize, f64)>>,
}

impl Assembly {
    pub(crate) fn new(dim: usize, order: u32) -> Assembly {
        let alphas = multi_index::up_to(dim, order);
        let m = alphas.len();
        let q: Vec<Vec<(MultiIndex, f64)>> = derivatives::table(dim, order)
            .into_iter()
            .map(|entry| {
                let mut terms: Vec<(MultiIndex, f64)> = Vec::new();
                for (mm, poly) in entry.terms.iter().enumerate() {
                    let factor = (-2f64).powi(mm as i32);
                    for &(b, c) in poly {
                        match terms.iter_mut().find(|t| t.0 == b) {
                            Some(t) => t.1 += factor * c,
                            None => terms.push((b, factor * c)),
                        }
                    }
                }
                terms.retain(|t| t.1 != 0.0);
                terms
            })
            .collect();
        let mut a_terms = Vec::with_capacity(m * m);
        for qr in &q {
            for alpha in &alphas {
                a_terms.push(
                    qr.iter()
                        .map(|&(b, c)| {
                            let g = MultiIndex(std::array::from_fn(|i| alpha.0[i] + b.0[i]));
                            (graded_index(dim, g), c / alpha.factorial())
                        })
                        .collect(),
                );
            }
        }
        let b_terms = q
            .iter()
            .map(|qr| qr.iter().map(|&(b, c)| (graded_index(dim, b), c)).collect())
            .collect();
        Assembly {
            m,
            degrees: reference::degrees(dim, order),
            a_terms,
            b_terms,
        }
    }
}

/// One target's system from its moments (`s`: the `S_γ`; `t`: the `T_β` of each field in turn),
/// checked and solved as on the reference path; `seen` particles stand for its neighbours.
pub(crate) fn solve_one(
    assembly: &Assembly,
    spec: &SystemSpec,
    (s, t): (&[f64], &[f64]),
    seen: usize,
    h: f64,
    scales: &[FieldScale],
    (out, est): (&mut [f64], &mut [f64]),
) -> Outcome {
    let m = assembly.m;
    let a = DMatrix::from_fn(m, m, |r, c| {
        assembly.a_terms[r * m + c]
            .iter()
            .map(|&(g, coef)| coef * s[g])
            .sum::<f64>()
    });
    let rcond = match reference::check(spec, &a, seen) {
        Ok(rcond) => rcond,
        Err(outcome) => return outcome,
    };
    // The order-(k−1) system, the leading block (docs/method.md §12): the error estimate of the
    // derivatives below the top degree. The transform forms no weights, so the top degree has
    // none (no Λ̂) and there is no fit at the data.
    let m1 = assembly.degrees.iter().filter(|&&d| d < spec.order).count();
    let lower = (m1 > 0).then(|| a.view((0, 0), (m1, m1)).into_owned().lu());
    let lu = a.lu();
    let nrows = spec.rows.len();
    for (f, scale) in scales.iter().enumerate() {
        let tf = &t[f * m..(f + 1) * m];
        let b = DVector::from_fn(m, |r, _| {
            assembly.b_terms[r].iter().map(|&(i, coef)| coef * tf[i]).sum::<f64>()
        });
        let Some(c) = lu.solve(&b) else {
            return Outcome::failed(Status::IllConditioned, 0.0);
        };
        let low = lower.as_ref().and_then(|l| l.solve(&b.rows(0, m1).into_owned()));
        for (i, &r) in spec.rows.iter().enumerate() {
            out[f * nrows + i] = rescale(c[r], scale.up, h, assembly.degrees[r]);
            if let Some(low) = &low
                && assembly.degrees[r] < spec.order
            {
                est[f * nrows + i] = rescale((c[r] - low[r]).abs(), scale.up, h, assembly.degrees[r]);
            }
        }
    }
    finite_or_fail(out, Some(rcond))
}
