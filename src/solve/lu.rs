//! LU factorisation with partial pivoting and its solve, written once for every size `M` as
//! const-generic loops (the compiler unrolls them per size). The arithmetic is exactly that of
//! the generated straight-line LU it was measured against — the same operations in the same
//! order, no fused multiply-add — so the two give the same bits (tested below).

/// In-place LU factorisation of `a` with partial pivoting: `P A = L U`, `L` unit lower
/// triangular below the diagonal, `U` on and above it. Row `i` was swapped with row `piv[i]` at
/// step `i`. Returns `false` on a zero or NaN pivot (the system cannot be solved).
#[inline(always)]
pub fn factor<const M: usize>(a: &mut [[f64; M]; M], piv: &mut [usize; M]) -> bool {
    for c in 0..M {
        // The pivot: the largest magnitude on or below the diagonal (the first one on ties).
        let mut p = c;
        let mut big = a[c][c].abs();
        for (r, row) in a.iter().enumerate().skip(c + 1) {
            if row[c].abs() > big {
                p = r;
                big = row[c].abs();
            }
        }
        piv[c] = p;
        a.swap(c, p);
        // Zero or NaN (a NaN is not greater than zero).
        if big.is_nan() || big == 0.0 {
            return false;
        }
        if c + 1 < M {
            let inv = 1.0 / a[c][c];
            let (upper, lower) = a.split_at_mut(c + 1);
            let pivot_row = &upper[c];
            for row in lower.iter_mut() {
                row[c] *= inv;
                let l = row[c];
                for (x, &u) in row[c + 1..].iter_mut().zip(&pivot_row[c + 1..]) {
                    *x -= l * u;
                }
            }
        }
    }
    true
}

/// Solves `A x = b` in place (`x` holds `b` on entry) with the factors of [`factor`].
// Indices as in the textbook substitutions: `x[i] -= lu[i][j] x[j]`.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
pub fn solve<const M: usize>(lu: &[[f64; M]; M], piv: &[usize; M], x: &mut [f64; M]) {
    for i in 0..M.saturating_sub(1) {
        x.swap(i, piv[i]);
    }
    for i in 1..M {
        for j in 0..i {
            x[i] -= lu[i][j] * x[j];
        }
    }
    for i in (0..M).rev() {
        for j in i + 1..M {
            x[i] -= lu[i][j] * x[j];
        }
        x[i] /= lu[i][i];
    }
}

#[cfg(test)]
mod tests {
    use crate::solve::generated::{GENERATED_PAIRS, Lu, LuVisitor, visit_lu};

    /// Random systems, some nearly singular, some with exact zeros (pivot ties and a zero pivot).
    struct SameBits(u64);

    impl LuVisitor for SameBits {
        type Output = ();
        fn visit<const M: usize, L: Lu<M>>(self) {
            let mut state = self.0;
            let mut next = move || {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
            };
            for case in 0..200 {
                let mut a: [[f64; M]; M] = std::array::from_fn(|_| std::array::from_fn(|_| next()));
                match case % 4 {
                    1 => a[M / 2] = a[0],                               // singular: two equal rows
                    2 => a.iter_mut().for_each(|r| r[0] = 0.0),         // a zero first column
                    3 => a.iter_mut().for_each(|r| r[M - 1] *= 1e-300), // tiny last column
                    _ => {}
                }
                let b: [f64; M] = std::array::from_fn(|_| next());
                let (mut g, mut h) = (a, a);
                let (mut pg, mut ph) = ([0usize; M], [0usize; M]);
                let (okg, okh) = (L::factor(&mut g, &mut pg), super::factor(&mut h, &mut ph));
                assert_eq!(okg, okh, "M = {M}, case {case}: success");
                if !okg {
                    continue;
                }
                assert_eq!(pg, ph, "M = {M}, case {case}: pivots");
                let bits = |m: &[[f64; M]; M]| m.iter().flatten().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&g), bits(&h), "M = {M}, case {case}: factors");
                let (mut xg, mut xh) = (b, b);
                L::solve(&g, &pg, &mut xg);
                super::solve(&h, &ph, &mut xh);
                let bits = |x: &[f64; M]| x.map(f64::to_bits);
                assert_eq!(bits(&xg), bits(&xh), "M = {M}, case {case}: solution");
            }
        }
    }

    #[test]
    fn const_generic_lu_gives_the_generated_bits() {
        for (i, &(d, k)) in GENERATED_PAIRS.iter().enumerate() {
            visit_lu(d, k, SameBits(i as u64 + 1)).expect("generated");
        }
    }
}
