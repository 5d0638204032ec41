//! The generated fast path: one module per `(d, k)` pair, written by `ksph-codegen` at build time,
//! and the table that dispatches to them.
//!
//! Each module provides [`Pair`]: the moment-based assembly of `Â` and `b̂` over a [`Batch`] (two
//! variants: proportional radial functions, as for the Gaussian with one `h` per target, and
//! general ones), the kernel-derivative rows `W` for stencils and plain SPH, and an unrolled LU
//! factorisation with partial pivoting and its solve.
//! `cargo run -p ksph-codegen -- --print d2k2` shows one module.

use crate::batch::Batch;
use crate::lanes::{Isa, LANES, Lanes};

/// What a generated module provides for dimension `D`, `G = k + 1` radial functions and `M`
/// unknowns.
pub trait Pair<const D: usize, const G: usize, const M: usize> {
    /// Multi-indices of the unknowns, METHOD.md §6 order (`[x, y, z]` exponents).
    const MULTI_INDICES: [[u8; 3]; M];
    /// Lane accumulators per field needed by [`Pair::assemble_proportional`].
    const T_PROPORTIONAL: usize;
    /// Lane accumulators per field needed by [`Pair::assemble_general`].
    const T_GENERAL: usize;

    /// `Â` and `b̂` (one per field of the source) when `G_m = ratios[m] G_0` for every neighbour.
    fn assemble_proportional<I: Isa, S: Source<D, G>>(
        src: &S,
        ratios: &[f64; G],
        a: &mut [[f64; M]; M],
        b: &mut [[f64; M]],
        t: &mut [[f64; LANES]],
    );

    /// `Â` and `b̂` for any radial functions.
    fn assemble_general<I: Isa, S: Source<D, G>>(
        src: &S,
        a: &mut [[f64; M]; M],
        b: &mut [[f64; M]],
        t: &mut [[f64; LANES]],
    );

    /// The rows `W` (row-major, stride `batch.padded()`), for stencils and plain SPH.
    fn weights<I: Isa>(batch: &Batch, w: &mut [f64]);

    /// In-place LU factorisation with partial pivoting; `false` on a zero or NaN pivot.
    fn lu_factor(a: &mut [[f64; M]; M], piv: &mut [usize; M]) -> bool;

    /// Solves with the factors of [`Pair::lu_factor`], in place.
    fn lu_solve(lu: &[[f64; M]; M], piv: &[usize; M], x: &mut [f64; M]);
}

/// Where the generated loops read their neighbours from, [`LANES`] at a
/// time: a [`Batch`] filled beforehand, or a source that computes offsets and kernel values on
/// the fly (fused with the accumulation). Padding lanes must carry `G = 0`.
pub trait Source<const D: usize, const G: usize> {
    /// Number of lanes to run over (a multiple of `LANES`).
    fn padded(&self) -> usize;
    /// Scaled offsets `y` and radial values `G_0..G_{G-1}` of lanes `c..c + LANES`, computed
    /// with the arithmetic of `I`.
    fn load<I: Isa>(&self, c: usize) -> ([I::V; D], [I::V; G]);
    /// Values of field `f` at lanes `c..c + LANES`.
    fn field<I: Isa>(&self, f: usize, c: usize) -> I::V;
}

impl<const D: usize, const G: usize> Source<D, G> for Batch {
    #[inline(always)]
    fn padded(&self) -> usize {
        Batch::padded(self)
    }

    #[inline(always)]
    fn load<I: Isa>(&self, c: usize) -> ([I::V; D], [I::V; G]) {
        let mut y = [I::V::ZERO; D];
        for (i, v) in y.iter_mut().enumerate() {
            *v = I::V::load(&self.y[i][c..]);
        }
        let mut g = [I::V::ZERO; G];
        for (m, v) in g.iter_mut().enumerate() {
            *v = I::V::load(&self.g[m][c..]);
        }
        (y, g)
    }

    #[inline(always)]
    fn field<I: Isa>(&self, f: usize, c: usize) -> I::V {
        I::V::load(&self.f[f][c..])
    }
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
