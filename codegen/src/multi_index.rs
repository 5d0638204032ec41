//! Multi-indices in the project's order (docs/method.md §6): graded, then lexicographic with
//! x before y before z, so that `xx` comes before `xy` before `yy`.
//!
//! This stage exists so that every table, name and loop of the generated code enumerates the
//! unknowns, monomials and derivatives in that one order. It imports no other stage.

/// A multi-index `α = (α_x, α_y, α_z)` truncated to the dimension it lives in.
pub type MultiIndex = Vec<u32>;

/// All multi-indices of dimension `d` and degree exactly `n`, x-heaviest first.
pub fn of_degree(d: usize, n: u32) -> Vec<MultiIndex> {
    if d == 1 {
        return vec![vec![n]];
    }
    let mut out = Vec::new();
    for first in (0..=n).rev() {
        for mut rest in of_degree(d - 1, n - first) {
            rest.insert(0, first);
            out.push(rest);
        }
    }
    out
}

/// All multi-indices of dimension `d` and degree at most `k`, in docs/method.md §6 order.
pub fn up_to(d: usize, k: u32) -> Vec<MultiIndex> {
    (0..=k).flat_map(|n| of_degree(d, n)).collect()
}

/// `|α|`.
pub fn degree(alpha: &[u32]) -> u32 {
    alpha.iter().sum()
}

/// `α!` as an exact integer.
pub fn factorial(alpha: &[u32]) -> u64 {
    alpha.iter().map(|&a| (1..=u64::from(a)).product::<u64>()).product()
}

/// The letters of a derivative: `[2, 1]` is `xxy`; the zero index is the empty string.
pub fn letters(alpha: &[u32]) -> String {
    const AXES: [char; 3] = ['x', 'y', 'z'];
    alpha
        .iter()
        .zip(AXES)
        .flat_map(|(&a, c)| std::iter::repeat_n(c, a as usize))
        .collect()
}

/// An identifier-friendly name: `0` for the zero index, else the letters.
pub fn ident(alpha: &[u32]) -> String {
    let l = letters(alpha);
    if l.is_empty() { "0".to_string() } else { l }
}

/// Number of multi-indices of dimension `d` up to degree `k`: `C(d + k, k)`.
pub fn count(d: usize, k: u32) -> usize {
    let (d, k) = (d as u64, u64::from(k));
    ((1..=k).map(|i| d + i).product::<u64>() / (1..=k).product::<u64>()) as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_matches_method_table() {
        let names: Vec<String> = up_to(3, 3).iter().map(|a| letters(a)).collect();
        let expected = "|x|y|z|xx|xy|xz|yy|yz|zz|xxx|xxy|xxz|xyy|xyz|xzz|yyy|yyz|yzz|zzz";
        assert_eq!(names.join("|"), expected);
        let names: Vec<String> = up_to(2, 2).iter().map(|a| letters(a)).collect();
        assert_eq!(names.join("|"), "|x|y|xx|xy|yy");
    }

    #[test]
    fn counts_are_binomials() {
        for d in 1..=3 {
            for k in 0..=6 {
                assert_eq!(up_to(d, k).len(), count(d, k), "d={d} k={k}");
            }
        }
        assert_eq!(count(3, 4), 35);
    }
}
