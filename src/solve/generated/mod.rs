//! The generated fast path: one module per `(d, k)` pair, written by `ksph-codegen` at build time,
//! and the table that dispatches to them.
//!
//! Each module provides [`Pair`]: the moment-based assembly of `Â` and `b̂` over a [`Batch`] (two
//! variants: proportional radial functions, as for the Gaussian with one `h` per target, and
//! general ones), the kernel-derivative rows `W` for stencils and plain SPH, and an unrolled LU
//! factorisation with partial pivoting and its solve.
//! `cargo run -p ksph-codegen -- --print d2k2` shows one module.
//!
//! # Choosing the pairs: cargo features
//!
//! Each pair has a feature `d{d}k{k}` (d = 1, 2, 3; k = 0..=4); only the enabled ones are
//! generated and compiled, so a build can model only what its scenes require:
//!
//! | feature | pairs |
//! |---|---|
//! | `default` = `d1`, `d2`, `d3` | d = 1, 2 with k ≤ 4 and d = 3 with k ≤ 3 |
//! | `d1`, `d2` / `d3` | one dimension, k ≤ 4 / k ≤ 3 |
//! | `full` | all of the above and `d3k4` |
//! | `d2k2`, … | one pair |
//!
//! e.g. `cargo build -p ksph --no-default-features --features d2k2` generates only 2-D, order 2 (add
//! `proptest` if wanted, as the default does not include it). Every other pair, and every
//! order above 4, runs on the reference path ([`crate::solve::reference`]): the same results within
//! rounding, only slower. [`is_generated`] (also `ksph::is_generated`) and
//! [`crate::Approximator::uses_generated_code`] say which path a pair takes; `ksph approx`
//! prints a note on stderr when it falls back.

use crate::simd::{Isa, LANES, Lanes};
use crate::solve::batch::Batch;

/// What a generated module provides for dimension `D`, `G = k + 1` radial functions and `M`
/// unknowns.
pub trait Pair<const D: usize, const G: usize, const M: usize> {
    /// Multi-indices of the unknowns, docs/method.md §6 order (`[x, y, z]` exponents).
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

    /// The rows `W` (row-major, stride `src.padded()`), for stencils, plain SPH and the
    /// amplification indicator.
    fn weights<I: Isa, S: Source<D, G>>(src: &S, w: &mut [f64]);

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

/// One pair's generated LU factorisation and solve, for benchmarks (`benches/pipeline.rs`): plain
/// scalar `f64` code, safe to call on every processor — unlike the assembly, whose lane types
/// stay crate-private (see the crate's safety note).
pub trait Lu<const M: usize> {
    /// In-place LU factorisation with partial pivoting; `false` on a zero or NaN pivot.
    fn factor(a: &mut [[f64; M]; M], piv: &mut [usize; M]) -> bool;
    /// Solves with the factors of [`Lu::factor`], in place.
    fn solve(lu: &[[f64; M]; M], piv: &[usize; M], x: &mut [f64; M]);
}

/// Code that runs generically over one pair's [`Lu`]; see [`visit_lu`].
pub trait LuVisitor {
    type Output;
    fn visit<const M: usize, L: Lu<M>>(self) -> Self::Output;
}

/// [`Lu`] of a generated pair `P`.
struct LuOf<const D: usize, const G: usize, P>(std::marker::PhantomData<P>);

impl<const D: usize, const G: usize, const M: usize, P: Pair<D, G, M>> Lu<M> for LuOf<D, G, P> {
    #[inline(always)]
    fn factor(a: &mut [[f64; M]; M], piv: &mut [usize; M]) -> bool {
        P::lu_factor(a, piv)
    }

    #[inline(always)]
    fn solve(lu: &[[f64; M]; M], piv: &[usize; M], x: &mut [f64; M]) {
        P::lu_solve(lu, piv, x)
    }
}

/// Runs `visitor` on the generated LU of `(d, k)`; `None` when the pair is not generated.
pub fn visit_lu<V: LuVisitor>(d: usize, k: u32, visitor: V) -> Option<V::Output> {
    struct Adapter<V>(V);
    impl<V: LuVisitor> PairVisitor for Adapter<V> {
        type Output = V::Output;
        fn visit<const D: usize, const G: usize, const M: usize, P: Pair<D, G, M>>(self) -> V::Output {
            self.0.visit::<M, LuOf<D, G, P>>()
        }
    }
    dispatch(d, k, Adapter(visitor))
}

/// Whether `(d, k)` has generated code in this build (chosen by the `d{d}k{k}` features);
/// otherwise it runs on the reference path.
pub fn is_generated(d: usize, k: u32) -> bool {
    GENERATED_PAIRS.contains(&(d, k))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every pair feature and whether it is enabled. A misspelt feature name here is an
    /// `unexpected_cfgs` warning (cargo declares the features to rustc).
    const FEATURES: [((usize, u32), bool); 15] = [
        ((1, 0), cfg!(feature = "d1k0")),
        ((1, 1), cfg!(feature = "d1k1")),
        ((1, 2), cfg!(feature = "d1k2")),
        ((1, 3), cfg!(feature = "d1k3")),
        ((1, 4), cfg!(feature = "d1k4")),
        ((2, 0), cfg!(feature = "d2k0")),
        ((2, 1), cfg!(feature = "d2k1")),
        ((2, 2), cfg!(feature = "d2k2")),
        ((2, 3), cfg!(feature = "d2k3")),
        ((2, 4), cfg!(feature = "d2k4")),
        ((3, 0), cfg!(feature = "d3k0")),
        ((3, 1), cfg!(feature = "d3k1")),
        ((3, 2), cfg!(feature = "d3k2")),
        ((3, 3), cfg!(feature = "d3k3")),
        ((3, 4), cfg!(feature = "d3k4")),
    ];

    #[test]
    fn generated_pairs_are_the_enabled_features() {
        for ((d, k), on) in FEATURES {
            assert_eq!(is_generated(d, k), on, "d{d}k{k}: generated vs feature");
        }
        for &(d, k) in GENERATED_PAIRS {
            assert!(
                FEATURES.contains(&((d, k), true)),
                "d{d}k{k} generated without a feature"
            );
        }
        // Orders without a feature never are.
        for d in 1..=3 {
            for k in 5..=10 {
                assert!(!is_generated(d, k), "d{d}k{k}");
            }
        }
        assert!(!is_generated(0, 0) && !is_generated(4, 1));
    }

    /// The default build generates what it always did (d = 1, 2: k ≤ 4; d = 3: k ≤ 3), so that
    /// nothing regresses to the reference path; `full` adds d3k4.
    #[test]
    fn default_and_full_select_what_they_promise() {
        // What `default` lists in Cargo.toml, as build.rs read it (the pair list is stated once).
        let default: &[(usize, u32)] = include!(concat!(env!("OUT_DIR"), "/default_pairs.rs"));
        assert!(default.contains(&(2, 2)) && default.contains(&(3, 3)), "{default:?}");
        if cfg!(feature = "default") {
            for &(d, k) in default {
                assert!(is_generated(d, k), "default lacks d{d}k{k}");
            }
        }
        if cfg!(feature = "full") {
            assert_eq!(GENERATED_PAIRS.len(), FEATURES.len());
        }
        if cfg!(feature = "default") && !cfg!(feature = "full") && !cfg!(feature = "d3k4") {
            assert_eq!(GENERATED_PAIRS, default);
        }
    }
}
