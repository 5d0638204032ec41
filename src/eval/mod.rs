//! Evaluation over many targets: the [`approximator`] (the public entry point, parallel over
//! targets), the fused cell-list pipeline (`pipeline.rs`) for one fixed `h`, [`stencil`]s that reuse one
//! factorisation for many fields, named derivative [`request`]s and the [`evaluation`] they fill;
//! with the cargo feature `sparse`, stencils as CSR matrices (the module `sparse`,
//! `Stencils::to_csr`).
//!
//! `fast_gauss.rs` runs the fast-Gauss backend (`Backend::FastGauss`) over the targets.
//!
//! Imports every layer below it (foundation, SIMD, search, solve, fast_gauss), never the audit.

pub mod approximator;
pub mod config;
pub mod evaluation;
pub(crate) mod fast_gauss;
pub mod path;
pub(crate) mod pipeline;
pub mod request;
#[cfg(feature = "sparse")]
pub mod sparse;
pub mod stencil;
