//! Evaluation over many targets. The files, each importing only those listed after it:
//!
//! - [`approximator`]: the public entry point, `Approximator` and its methods; it validates
//!   ([`config`], then against the particles), decides the [`path`] once and runs it;
//! - `chunks.rs` (the per-target path, parallel in chunks with progress), `pipeline.rs` (the
//!   fused cell-list pipeline for one fixed `h`), `fast_gauss.rs` (`Backend::FastGauss`),
//!   `retry.rs` (adaptive support growth, the lower-order fallback) and [`stencil`]s: the
//!   backends, which read a `Problem` (`problem.rs`: particles, configuration, system), never
//!   the `Approximator`; `inputs.rs` checks their fields and targets;
//! - [`config`] (`Config`, `Support`, `Fallback`, `Config::check`) above [`request`] (named
//!   derivatives, columns, vectors) above [`evaluation`] (the result, one constructor);
//! - [`advice`] (the advised `h/Δx` and a configuration's check against it) imports only
//!   [`config`];
//! - with the cargo feature `sparse`, stencils as CSR matrices (the module `sparse`).
//!
//! Imports every layer below it (foundation, SIMD, search, solve, fast_gauss), never the audit.

pub mod advice;
pub mod approximator;
pub(crate) mod chunks;
pub mod config;
pub mod evaluation;
pub(crate) mod fast_gauss;
pub(crate) mod inputs;
pub mod path;
pub(crate) mod pipeline;
pub(crate) mod problem;
pub mod request;
pub(crate) mod retry;
#[cfg(feature = "sparse")]
pub mod sparse;
pub mod stencil;
