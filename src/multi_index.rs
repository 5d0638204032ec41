//! Multi-indices at run time: docs/method.md §6 order (graded, then x before y before z) and names
//! (`f`, `f_x`, `f_xy`, …). The generator has its own copy of these rules; the tests check that
//! both agree.

use crate::error::Error;
use std::fmt;

/// `α = (α_x, α_y, α_z)`; components beyond the dimension are zero.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct MultiIndex(pub [u8; 3]);

impl MultiIndex {
    pub const ZERO: MultiIndex = MultiIndex([0; 3]);

    /// `|α|`.
    pub fn degree(self) -> u32 {
        self.0.iter().map(|&a| u32::from(a)).sum()
    }

    /// `α!`.
    pub fn factorial(self) -> f64 {
        self.0
            .iter()
            .map(|&a| (1..=u32::from(a)).map(f64::from).product::<f64>())
            .product()
    }

    /// The derivative's letters: `xxy` for `(2, 1, 0)`, the empty string for the value.
    pub fn letters(self) -> String {
        self.0
            .iter()
            .zip(['x', 'y', 'z'])
            .flat_map(|(&a, c)| std::iter::repeat_n(c, a as usize))
            .collect()
    }

    /// The output column for field `field`: `rho`, `rho_x`, `rho_xy`, …
    pub fn column_name(self, field: &str) -> String {
        if self.degree() == 0 {
            field.to_string()
        } else {
            format!("{field}_{}", self.letters())
        }
    }

    /// Parses derivative letters (`"xxy"`, `""` for the value) in dimension `dim`.
    pub fn from_letters(letters: &str, dim: usize) -> Result<MultiIndex, Error> {
        let mut e = [0u8; 3];
        for ch in letters.chars() {
            let axis = match ch {
                'x' => 0,
                'y' => 1,
                'z' => 2,
                _ => {
                    return Err(Error::BadDerivative {
                        name: letters.to_string(),
                        dim,
                    });
                }
            };
            if axis >= dim || e[axis] == u8::MAX {
                return Err(Error::BadDerivative {
                    name: letters.to_string(),
                    dim,
                });
            }
            e[axis] += 1;
        }
        Ok(MultiIndex(e))
    }

    /// Whether `self ≥ other` componentwise.
    pub fn dominates(self, other: MultiIndex) -> bool {
        self.0.iter().zip(other.0).all(|(&a, b)| a >= b)
    }

    /// `y^α` for a point `y`.
    pub fn monomial(self, y: &[f64; 3]) -> f64 {
        let mut p = 1.0;
        for (i, &a) in self.0.iter().enumerate() {
            for _ in 0..a {
                p *= y[i];
            }
        }
        p
    }
}

impl fmt::Display for MultiIndex {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.degree() == 0 {
            f.write_str("value")
        } else {
            f.write_str(&self.letters())
        }
    }
}

/// All multi-indices of dimension `dim` and degree exactly `n`, x-heaviest first.
pub fn of_degree(dim: usize, n: u32) -> Vec<MultiIndex> {
    let mut out = Vec::new();
    let mut current = [0u8; 3];
    fn fill(dim: usize, axis: usize, left: u32, current: &mut [u8; 3], out: &mut Vec<MultiIndex>) {
        if axis + 1 == dim {
            current[axis] = left as u8;
            out.push(MultiIndex(*current));
            current[axis] = 0;
            return;
        }
        for a in (0..=left).rev() {
            current[axis] = a as u8;
            fill(dim, axis + 1, left - a, current, out);
        }
        current[axis] = 0;
    }
    fill(dim, 0, n, &mut current, &mut out);
    out
}

/// All multi-indices of dimension `dim` up to degree `k`, docs/method.md §6 order.
pub fn up_to(dim: usize, k: u32) -> Vec<MultiIndex> {
    (0..=k).flat_map(|n| of_degree(dim, n)).collect()
}

/// `M = C(dim + k, k)`, the number of unknowns.
pub fn count(dim: usize, k: u32) -> usize {
    let mut c: u64 = 1;
    for i in 1..=u64::from(k) {
        c = c * (dim as u64 + i) / i;
    }
    c as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_and_names_follow_method_section_6() {
        let names: Vec<String> = up_to(3, 2).iter().map(|a| a.column_name("f")).collect();
        assert_eq!(
            names,
            ["f", "f_x", "f_y", "f_z", "f_xx", "f_xy", "f_xz", "f_yy", "f_yz", "f_zz"]
        );
        let cubic: Vec<String> = of_degree(2, 3).iter().map(|a| a.letters()).collect();
        assert_eq!(cubic, ["xxx", "xxy", "xyy", "yyy"]);
        assert_eq!(up_to(1, 3).len(), 4);
        for d in 1..=3 {
            for k in 0..=5 {
                assert_eq!(up_to(d, k).len(), count(d, k));
            }
        }
    }

    #[test]
    fn letters_round_trip_and_bad_letters_are_rejected() {
        for a in up_to(3, 4) {
            assert_eq!(MultiIndex::from_letters(&a.letters(), 3).unwrap(), a);
        }
        assert!(MultiIndex::from_letters("xz", 2).is_err());
        assert!(MultiIndex::from_letters("xq", 3).is_err());
    }
}
