//! The per-target solve: assembly of the scaled moment system `Â ĉ = b̂` for one neighbourhood
//! and its solution, on two paths that must agree — the generated straight-line code of
//! `generated/` (one module per (d, k) pair, written by `ksph-codegen` at build time, run on the
//! processor's vector lanes) and the general nalgebra [`reference`](mod@reference) path, which serves every other
//! pair and is the oracle in the tests. [`system`] is the public per-target entry point and
//! chooses the path; [`refine`] is the optional refinement step; [`lu`] the pivoted LU for
//! every size.
//!
//! Imports the foundation, the SIMD layer and neighbour search, never evaluation or audit.

pub(crate) mod batch;
pub(crate) mod fast;
pub(crate) mod generated;
pub mod lu;
pub mod reference;
pub mod refine;
pub mod system;
