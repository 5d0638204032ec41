//! The per-target solve: assembly of the scaled moment system `Â ĉ = b̂` for one neighbourhood
//! and its solution, on two paths that must agree — the generated straight-line code of
//! `generated/` (one module per (d, k) pair, written by `ksph-codegen` at build time, run on the
//! processor's vector lanes) and the general nalgebra [`reference`](mod@reference) path, which serves every other
//! pair and is the oracle in the tests. [`system`] is the public per-target entry point and
//! chooses the path; [`refine`] is the optional refinement step; [`lu`] the pivoted LU for
//! every size.
//!
//! Imports the foundation, the SIMD layer and neighbour search, never evaluation or audit.
//!
//! Inside, the files import one way: `system.rs` (validation, choice of path, the public
//! re-exports) → `fast.rs` (→ `batch.rs`, `generated/`) and `reference.rs` → the shared
//! `spec.rs` (what to compute, the outcome), `conditioning.rs` (scaling, the finite check,
//! refinement steps), `workspace.rs`, `refine.rs`, `lu.rs`. The reference path, the oracle,
//! imports nothing of the generated path it checks.

pub(crate) mod batch;
pub(crate) mod conditioning;
pub(crate) mod fast;
pub(crate) mod generated;
pub mod lu;
pub mod reference;
pub mod refine;
pub(crate) mod spec;
pub mod system;
pub(crate) mod workspace;
