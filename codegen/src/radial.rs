//! Exact derivative tables of radial functions (docs/method.md §7).
//!
//! With `F_0 = w`, `F_{m+1}(q) = F_m'(q)/q` and `∂_i F_m = y_i F_{m+1}`, every mixed partial of
//! `w(|y|)` is `D^r w = Σ_m P_{r,m}(y) F_m(q)` with integer polynomials `P_{r,m}`. The generator
//! computes them here with exact integer arithmetic; `sympy_ref/` checks them against
//! `sympy.diff`.
//!
//! This stage exists to keep the mathematics apart from the emitting: the rows
//! ([`crate::rows`]), the moment plans ([`crate::moments`]) and the JSON export
//! ([`crate::json`]) all read these tables. It imports only [`crate::multi_index`].

use crate::multi_index::{self, MultiIndex};
use std::collections::BTreeMap;

/// A polynomial in `y` with integer coefficients, keyed by exponent.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct IntPoly {
    /// The non-zero coefficients by exponent.
    pub terms: BTreeMap<MultiIndex, i64>,
}

impl IntPoly {
    /// The constant polynomial `1` in dimension `d`.
    pub fn one(d: usize) -> Self {
        let mut terms = BTreeMap::new();
        terms.insert(vec![0; d], 1);
        Self { terms }
    }

    fn add_term(&mut self, exp: MultiIndex, coeff: i64) {
        let c = self.terms.entry(exp.clone()).or_insert(0);
        *c += coeff;
        if *c == 0 {
            self.terms.remove(&exp);
        }
    }

    /// `∂P/∂y_i`.
    pub fn derivative(&self, i: usize) -> Self {
        let mut out = Self::default();
        for (exp, &c) in &self.terms {
            if exp[i] > 0 {
                let mut e = exp.clone();
                e[i] -= 1;
                out.add_term(e, c * i64::from(exp[i]));
            }
        }
        out
    }

    /// `y_i · P`.
    pub fn times_coordinate(&self, i: usize) -> Self {
        let mut out = Self::default();
        for (exp, &c) in &self.terms {
            let mut e = exp.clone();
            e[i] += 1;
            out.add_term(e, c);
        }
        out
    }

    /// Whether every coefficient is zero.
    pub fn is_zero(&self) -> bool {
        self.terms.is_empty()
    }

    /// Terms in docs/method.md §6 order of their exponents (graded, x first).
    pub fn ordered_terms(&self) -> Vec<(MultiIndex, i64)> {
        let mut v: Vec<_> = self.terms.iter().map(|(e, &c)| (e.clone(), c)).collect();
        v.sort_by(|(a, _), (b, _)| {
            multi_index::degree(a)
                .cmp(&multi_index::degree(b))
                .then_with(|| b.cmp(a))
        });
        v
    }
}

/// `D^r w = Σ_m P_{r,m} F_m`: the polynomials `P_{r,m}` for `m = 0..=|r|` (zero ones included).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RadialDerivative {
    /// The derivative's multi-index.
    pub r: MultiIndex,
    /// `P_{r,m}` at index `m`.
    pub by_m: Vec<IntPoly>,
}

/// `D^{r}` from `D^{r - e_i}` by the product rule of docs/method.md §7:
/// `∂_i (P F_m) = (∂_i P) F_m + (y_i P) F_{m+1}`.
fn differentiate(parent: &RadialDerivative, i: usize) -> RadialDerivative {
    let d = parent.r.len();
    let mut by_m = vec![IntPoly::default(); parent.by_m.len() + 1];
    for (m, p) in parent.by_m.iter().enumerate() {
        for (exp, c) in p.derivative(i).terms {
            by_m[m].add_term(exp, c);
        }
        for (exp, c) in p.times_coordinate(i).terms {
            by_m[m + 1].add_term(exp, c);
        }
    }
    let mut r = parent.r.clone();
    r[i] += 1;
    debug_assert_eq!(r.len(), d);
    RadialDerivative { r, by_m }
}

/// The table for every `|r| ≤ k` in dimension `d`, in docs/method.md §6 order.
pub fn table(d: usize, k: u32) -> Vec<RadialDerivative> {
    let mut known: BTreeMap<MultiIndex, RadialDerivative> = BTreeMap::new();
    let mut out = Vec::new();
    for r in multi_index::up_to(d, k) {
        let entry = if multi_index::degree(&r) == 0 {
            RadialDerivative {
                r: r.clone(),
                by_m: vec![IntPoly::one(d)],
            }
        } else {
            // Differentiate along the last axis with a non-zero exponent; any axis gives the same
            // polynomials (mixed partials commute), which the tests below check.
            let i = r.iter().rposition(|&a| a > 0).expect("non-zero index");
            let mut parent = r.clone();
            parent[i] -= 1;
            differentiate(&known[&parent], i)
        };
        known.insert(r, entry.clone());
        out.push(entry);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn poly(terms: &[(&[u32], i64)]) -> IntPoly {
        let mut p = IntPoly::default();
        for (e, c) in terms {
            p.add_term(e.to_vec(), *c);
        }
        p
    }

    #[test]
    fn second_derivatives_in_two_dimensions() {
        let t = table(2, 2);
        let xx = &t[3];
        assert_eq!(xx.r, vec![2, 0]);
        assert!(xx.by_m[0].is_zero());
        assert_eq!(xx.by_m[1], poly(&[(&[0, 0], 1)]));
        assert_eq!(xx.by_m[2], poly(&[(&[2, 0], 1)]));
        let xy = &t[4];
        assert_eq!(xy.by_m[1], IntPoly::default());
        assert_eq!(xy.by_m[2], poly(&[(&[1, 1], 1)]));
    }

    #[test]
    fn fourth_x_derivative_has_the_hermite_like_coefficients() {
        // d^4/dx^4 w(|x|) = 3 F_2 + 6 x^2 F_3 + x^4 F_4.
        let t = table(1, 4);
        let r4 = &t[4];
        assert_eq!(r4.by_m[2], poly(&[(&[0], 3)]));
        assert_eq!(r4.by_m[3], poly(&[(&[2], 6)]));
        assert_eq!(r4.by_m[4], poly(&[(&[4], 1)]));
    }

    #[test]
    fn differentiation_order_does_not_matter() {
        // Build D^{(1,1,1)} along two different axis orders and compare.
        let t = table(3, 3);
        let xyz = t.iter().find(|e| e.r == vec![1, 1, 1]).unwrap();
        let base = RadialDerivative {
            r: vec![0, 0, 0],
            by_m: vec![IntPoly::one(3)],
        };
        let alt = differentiate(&differentiate(&differentiate(&base, 2), 0), 1);
        let trim = |v: &[IntPoly]| v.iter().filter(|p| !p.is_zero()).cloned().collect::<Vec<_>>();
        assert_eq!(trim(&alt.by_m), trim(&xyz.by_m));
    }

    #[test]
    fn polynomials_are_homogeneous_of_degree_2m_minus_r() {
        for d in 1..=3 {
            for e in table(d, 4) {
                let r = multi_index::degree(&e.r) as i64;
                for (m, p) in e.by_m.iter().enumerate() {
                    for exp in p.terms.keys() {
                        assert_eq!(multi_index::degree(exp) as i64, 2 * m as i64 - r);
                    }
                }
            }
        }
    }
}
