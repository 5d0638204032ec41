//! The radial derivative tables `D^r w = Σ_m P_{r,m}(y) F_m(q)` at run time (docs/method.md §7),
//! for the reference path and for [`super::Kernel::derivative`]. The generator computes the same
//! tables at build time; the agreement tests and `sympy_ref/` check both.

use crate::multi_index::{self, MultiIndex};
use std::collections::BTreeMap;

/// `P_{r,m}` as a list of `(β, coefficient)` for each `m = 0..=|r|`.
#[derive(Clone, Debug, PartialEq)]
pub struct RadialDerivative {
    pub r: MultiIndex,
    pub terms: Vec<Vec<(MultiIndex, f64)>>,
}

type Poly = BTreeMap<MultiIndex, i64>;

/// One step of the recurrence: `∂_i (P F_m) = (∂_i P) F_m + (y_i P) F_{m+1}`.
fn step(by_m: &[Poly], axis: usize) -> Vec<Poly> {
    let mut out = vec![Poly::new(); by_m.len() + 1];
    for (m, p) in by_m.iter().enumerate() {
        for (&beta, &c) in p {
            let e = beta.0[axis];
            if e > 0 {
                let mut lower = beta;
                lower.0[axis] -= 1;
                *out[m].entry(lower).or_insert(0) += c * i64::from(e);
            }
            let mut higher = beta;
            higher.0[axis] += 1;
            *out[m + 1].entry(higher).or_insert(0) += c;
        }
    }
    for p in &mut out {
        p.retain(|_, c| *c != 0);
    }
    out
}

/// The tables for every `|r| ≤ k` in dimension `dim`, docs/method.md §6 order.
pub fn table(dim: usize, k: u32) -> Vec<RadialDerivative> {
    multi_index::up_to(dim, k)
        .into_iter()
        .map(|r| {
            // Differentiate x first, then y, then z.
            let mut by_m = vec![Poly::from([(MultiIndex::ZERO, 1)])];
            for axis in 0..3 {
                for _ in 0..r.0[axis] {
                    by_m = step(&by_m, axis);
                }
            }
            let terms = by_m
                .into_iter()
                .map(|p| p.into_iter().map(|(b, c)| (b, c as f64)).collect())
                .collect();
            RadialDerivative { r, terms }
        })
        .collect()
}

impl RadialDerivative {
    /// `Σ_m P_{r,m}(y) f[m]` for radial values `f[m] = F_m(q)`.
    pub fn eval(&self, y: &[f64; 3], f: &[f64]) -> f64 {
        self.terms
            .iter()
            .zip(f)
            .map(|(poly, &fm)| {
                if poly.is_empty() {
                    0.0
                } else {
                    poly.iter().map(|&(b, c)| c * b.monomial(y)).sum::<f64>() * fm
                }
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn laplacian_like_terms_in_3d() {
        let t = table(3, 2);
        let xx = t.iter().find(|e| e.r == MultiIndex([2, 0, 0])).unwrap();
        assert_eq!(xx.terms[1], vec![(MultiIndex::ZERO, 1.0)]);
        assert_eq!(xx.terms[2], vec![(MultiIndex([2, 0, 0]), 1.0)]);
    }
}
