//! The generated fast path: one module per `(d, k)` pair, written by `ksph-codegen` at build time,
//! and the table that dispatches to them.
//!
//! Each module provides [`Pair`]: the unrolled assembly of `Â` and of the kernel-derivative rows
//! `W` over a [`Batch`], and an unrolled LU factorisation with partial pivoting and its solve.
//! `cargo run -p ksph-codegen -- --print d2k2` shows one module.

use crate::batch::Batch;

/// What a generated module provides for dimension `D`, `G = k + 1` radial functions and `M`
/// unknowns.
pub trait Pair<const D: usize, const G: usize, const M: usize> {
    /// Multi-indices of the unknowns, METHOD.md §6 order (`[x, y, z]` exponents).
    const MULTI_INDICES: [[u8; 3]; M];

    /// `Â` and the rows `W` (row-major, stride `batch.padded()`) of one target.
    fn assemble(batch: &Batch, a: &mut [[f64; M]; M], w: &mut [f64]);

    /// The rows `W` alone, for plain SPH.
    fn weights(batch: &Batch, w: &mut [f64]);

    /// In-place LU factorisation with partial pivoting; `false` on a zero or NaN pivot.
    fn lu_factor(a: &mut [[f64; M]; M], piv: &mut [usize; M]) -> bool;

    /// Solves with the factors of [`Pair::lu_factor`], in place.
    fn lu_solve(lu: &[[f64; M]; M], piv: &[usize; M], x: &mut [f64; M]);
}

/// Code that runs generically over a generated pair; see [`dispatch`].
pub trait PairVisitor {
    type Output;
    fn visit<const D: usize, const G: usize, const M: usize, P: Pair<D, G, M>>(self) -> Self::Output;
}

include!(concat!(env!("OUT_DIR"), "/pairs.rs"));

/// Whether `(d, k)` has generated code.
pub fn is_generated(d: usize, k: u32) -> bool {
    GENERATED_PAIRS.contains(&(d, k))
}
