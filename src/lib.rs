//! # ksph — corrected SPH with discrete k-th order consistency
//!
//! From values `f_j` sampled on scattered particles `x_j` with volumes `ΔΩ_j`, ksph estimates at
//! any point the value and every derivative `D^α f` with `|α| ≤ k`, exactly for polynomials of
//! degree ≤ k whatever the particle layout. Per target it solves one small system
//! `Â ĉ = b̂` built from the kernel, its derivatives and Taylor monomials (METHOD.md §3), scaled so
//! that its entries are of order one (§4). The straight-line assembly and solve for each
//! (dimension, order) pair are generated at build time by `ksph-codegen`; a general nalgebra path
//! serves every other pair and is the oracle in the tests.
//!
//! Start with [`ParticleSet`], [`Config`] and [`Approximator`]; [`Stencils`] reuse one
//! factorisation for many fields; [`Request`] names the derivatives wanted (`gradient`, `xy`, …)
//! and keeps only those; [`system`] exposes the per-target layer.
//!
//! Cargo features choose which (d, k) pairs are generated (`default`: d = 1, 2 with k ≤ 4 and
//! d = 3 with k ≤ 3; `full`; one feature per pair such as `d2k2`): see [`generated`]. The others
//! run on the reference path; [`is_generated`] says which.
//!
//! Every target reports a [`Status`]: a target with too few neighbours, an ill-conditioned system
//! or a non-representable result has no numbers, never NaN (METHOD.md §9).

pub mod approximator;
pub mod audit;
pub mod batch;
mod cells;
pub mod error;
pub mod evaluation;
mod fast;
pub mod generated;
pub mod kernel;
pub mod lanes;
pub mod multi_index;
pub mod neighbourhood;
pub mod neighbours;
pub mod particles;
mod pipeline;
pub mod reference;
pub mod refine;
pub mod request;
pub mod scene;
pub mod status;
pub mod stencil;
pub mod system;
#[cfg(feature = "proptest")]
pub mod testing;

pub use approximator::{Approximator, Config, Fallback};
pub use error::Error;
pub use evaluation::Evaluation;
pub use generated::is_generated;
pub use kernel::{Kernel, KernelKind};
pub use multi_index::MultiIndex;
pub use neighbourhood::{Neighbourhood, Smoothing};
pub use particles::ParticleSet;
pub use refine::Refinement;
pub use request::{Column, Quantity, Request};
pub use status::Status;
pub use stencil::Stencils;
pub use system::{Backend, Method};

/// The README's Rust examples run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
