//! Linear algebra in high precision (dashu-float, binary floats of a chosen width): the yardstick
//! the extremes tests and the stability examples measure ksph's `f64` results against.
//!
//! The scaled system `Â`, `W` is assembled in `f64` by `ksph::reference::assemble`; its entries
//! are exact binary fractions, so solving it (or inverting it) with 200+ bits gives the exact
//! solution of *that* `f64` system to far more digits than `f64` holds. [`condition`] raises the
//! precision until the inverse is accurate, so it stays exact for matrices with `κ₁` up to
//! `2^{1900}` and reports `∞` only for singular ones.
//!
//! The examples include this file with `#[path]`; it depends on nothing but nalgebra and
//! dashu-float.

#![allow(dead_code)]

use dashu_float::FBig;
use dashu_float::round::mode::HalfEven;
use nalgebra::DMatrix;

/// A binary float with round-half-even arithmetic.
pub type Big = FBig<HalfEven, 2>;

/// The working precision, in bits, of [`solve`] and [`mat_vec`].
pub const PREC: usize = 256;

/// `x` exactly, carried at `prec` bits in later arithmetic.
pub fn big(x: f64, prec: usize) -> Big {
    Big::try_from(x).expect("a finite f64").with_precision(prec).value()
}

fn zero(prec: usize) -> Big {
    big(0.0, prec)
}

fn abs(x: &Big) -> Big {
    if *x < Big::ZERO { -x } else { x.clone() }
}

/// `x` rounded to the nearest `f64`.
pub fn to_f64(x: &Big) -> f64 {
    x.to_f64().value()
}

/// An LU factorisation with partial pivoting, in `prec` bits.
pub struct Lu {
    lu: Vec<Vec<Big>>,
    piv: Vec<usize>,
    prec: usize,
}

impl Lu {
    /// Factors `a`; `None` when a pivot is exactly zero.
    pub fn new(a: &DMatrix<f64>, prec: usize) -> Option<Lu> {
        let m = a.nrows();
        let mut lu: Vec<Vec<Big>> = (0..m).map(|r| (0..m).map(|c| big(a[(r, c)], prec)).collect()).collect();
        let mut piv = vec![0; m];
        for k in 0..m {
            let p = (k..m).max_by(|&i, &j| abs(&lu[i][k]).cmp(&abs(&lu[j][k])))?;
            if lu[p][k] == Big::ZERO {
                return None;
            }
            lu.swap(k, p);
            piv[k] = p;
            let (top, rest) = lu.split_at_mut(k + 1);
            let pivot_row = &top[k];
            for row in rest.iter_mut() {
                let l = &row[k] / &pivot_row[k];
                for (x, u) in row[k + 1..].iter_mut().zip(&pivot_row[k + 1..]) {
                    let t = &l * u;
                    *x = &*x - &t;
                }
                row[k] = l;
            }
        }
        Some(Lu { lu, piv, prec })
    }

    /// `x` with `A x = b`.
    pub fn solve(&self, b: &[Big]) -> Vec<Big> {
        let m = self.lu.len();
        let mut x: Vec<Big> = b.iter().map(|v| v.clone().with_precision(self.prec).value()).collect();
        for k in 0..m {
            x.swap(k, self.piv[k]);
        }
        for i in 0..m {
            for j in 0..i {
                let t = &self.lu[i][j] * &x[j];
                x[i] = &x[i] - &t;
            }
        }
        for i in (0..m).rev() {
            for j in i + 1..m {
                let t = &self.lu[i][j] * &x[j];
                x[i] = &x[i] - &t;
            }
            x[i] = &x[i] / &self.lu[i][i];
        }
        x
    }

    /// `‖A⁻¹‖₁`, the largest absolute column sum of the inverse.
    pub fn inverse_norm1(&self) -> Big {
        let m = self.lu.len();
        let mut best = zero(self.prec);
        for c in 0..m {
            let mut e: Vec<Big> = (0..m).map(|_| zero(self.prec)).collect();
            e[c] = big(1.0, self.prec);
            let x = self.solve(&e);
            let mut s = zero(self.prec);
            for v in &x {
                s = &s + &abs(v);
            }
            if s > best {
                best = s;
            }
        }
        best
    }
}

/// `‖A‖₁` (exact sums, rounded once).
pub fn norm1(a: &DMatrix<f64>) -> f64 {
    let mut best = 0.0f64;
    for c in 0..a.ncols() {
        let mut s = zero(PREC);
        for r in 0..a.nrows() {
            s = &s + &big(a[(r, c)].abs(), PREC);
        }
        best = best.max(to_f64(&s));
    }
    best
}

/// The exact `κ₁(A) = ‖A‖₁ ‖A⁻¹‖₁` of the `f64` matrix `a` (to a relative `1e-12` or better),
/// `∞` when `a` is singular or `κ₁` exceeds the `f64` range. The precision starts at 128 bits
/// and doubles until `κ₁ · M · 2^{−prec} < 2^{−40}`, which bounds the relative error of the
/// computed inverse.
pub fn condition(a: &DMatrix<f64>) -> f64 {
    if a.iter().any(|v| !v.is_finite()) {
        return f64::INFINITY;
    }
    let anorm = norm1(a);
    if anorm == 0.0 {
        return f64::INFINITY;
    }
    let m = a.nrows() as f64;
    let mut prec = 128;
    loop {
        let Some(lu) = Lu::new(a, prec) else {
            return f64::INFINITY;
        };
        let inv = to_f64(&lu.inverse_norm1());
        let kappa = anorm * inv;
        // log2 of the bound on the inverse's relative error.
        let bound = kappa.log2() + m.log2() - prec as f64;
        if bound < -40.0 {
            return kappa;
        }
        if prec >= 4096 || !kappa.is_finite() {
            return f64::INFINITY;
        }
        prec *= 2;
    }
}

/// `W f` exactly (to [`PREC`] bits).
pub fn mat_vec(w: &DMatrix<f64>, f: &[f64]) -> Vec<Big> {
    (0..w.nrows())
        .map(|r| {
            let mut s = zero(PREC);
            for (j, &fj) in f.iter().enumerate() {
                let t = &big(w[(r, j)], PREC) * &big(fj, PREC);
                s = &s + &t;
            }
            s
        })
        .collect()
}

/// The solution of `A x = b` in [`PREC`] bits (accurate to about `κ₁ 2^{−256}` relative), or
/// `None` for a singular `A`.
pub fn solve(a: &DMatrix<f64>, b: &[Big]) -> Option<Vec<Big>> {
    Lu::new(a, PREC).map(|lu| lu.solve(b))
}

/// `|x − y|` rounded to `f64`, `x` in `f64` and `y` exact.
pub fn abs_diff(x: f64, y: &Big) -> f64 {
    to_f64(&abs(&(&big(x, PREC) - y)))
}
