//! # ksph — corrected SPH with discrete k-th order consistency
//!
//! From values `f_j` sampled on scattered particles `x_j` with volumes `ΔΩ_j`, ksph estimates at
//! any point the value and every derivative `D^α f` with `|α| ≤ k`, exactly for polynomials of
//! degree ≤ k whatever the particle layout. Per target it solves one small system
//! `Â ĉ = b̂` built from the kernel, its derivatives and Taylor monomials (docs/method.md §3),
//! scaled so that its entries are of order one (§4). The straight-line assembly and solve for
//! each (dimension, order) pair are generated at build time by `ksph-codegen`; a general nalgebra
//! path serves every other pair and is the oracle in the tests.
//!
//! Start with [`ParticleSet`], [`Config`] and [`Approximator`]; [`Stencils`] reuse one
//! factorisation for many fields (and, with the feature `sparse`, become CSR matrices:
//! `Stencils::to_csr`); [`Request`] names the derivatives wanted (`gradient`, `xy`, …)
//! and keeps only those; [`system`] exposes the per-target layer.
//!
//! Cargo features choose which (d, k) pairs are generated (`default`: d = 1, 2 with k ≤ 4 and
//! d = 3 with k ≤ 3; `full`; one feature per pair such as `d2k2`): see [`generated`]. The others
//! run on the reference path; [`is_generated`] says which.
//!
//! Every target reports a [`Status`]: a target with too few neighbours, an ill-conditioned system
//! or a non-representable result has no numbers, never NaN (docs/method.md §9).
//!
//! # Layers
//!
//! One folder per layer; each imports only the layers above it in this list (ARCHITECTURE.md):
//!
//! | layer | folder | what |
//! |---|---|---|
//! | foundation | `error.rs`, `status.rs`, `multi_index.rs` | typed errors (a leaf), statuses, multi-indices |
//! | SIMD | `simd/` | lane types per instruction set (crate-private: see below) |
//! | kernels | `kernel/` | radial kernels and their derivatives |
//! | search | `search/` | particle set, k-d tree, cell list, neighbourhoods |
//! | solve | `solve/` | per-target system: generated and reference paths, refinement |
//! | evaluation | `eval/` | approximator, fused pipeline, stencils, requests |
//! | audit | `audit/` | reproduction audit, test scenes, proptest strategies |
//! | conventions | `conventions.rs` | the SPH codes' smoothing-length conventions, volumes `m/ρ` ([`conventions`]) |
//! | distributed | `distributed/` | feature `mpi`: evaluation over MPI ranks, bit for bit one process's (docs/distributed.md) |
//!
//! The public paths of earlier releases (`ksph::approximator`, `ksph::system`, …) are
//! re-exported below and keep working.
//!
//! # Safety of the vector code
//!
//! The lane types execute AVX2 or AVX-512 instructions. They, the neighbour batches and the
//! generated modules are crate-private: the only way in is through [`system`], [`Approximator`]
//! and [`Stencils`], which choose an instruction set by run-time detection (`is_x86_feature_detected!`)
//! before calling any function compiled for it. No safe public function can execute an
//! instruction the running processor lacks.

pub mod audit;
pub mod conventions;
#[cfg(feature = "mpi")]
pub mod distributed;
pub mod error;
pub mod eval;
pub mod fast_gauss;
pub mod kernel;
pub mod multi_index;
pub mod search;
pub(crate) mod simd;
pub mod solve;
pub mod status;

// The public paths users have today, one module each.
pub use audit::scene;
pub use audit::testing;
#[cfg(feature = "sparse")]
pub use eval::sparse;
pub use eval::{advice, approximator, evaluation, request, stencil};
pub use search::{neighbourhood, particles, periodic};
pub use solve::{reference, refine, system};

/// Which (d, k) pairs have generated code in this build (the `d{d}k{k}` cargo features); every
/// other pair runs on the reference path. The generated modules themselves are crate-private.
pub mod generated {
    pub use crate::solve::generated::{GENERATED_PAIRS, Lu, LuVisitor, is_generated, visit_lu};
}

/// Which instruction-set level runs the generated kernels, for tests and studies. The level is
/// chosen once per process: the best this processor has, capped by the environment variable
/// `KSPH_ISA` (`avx512`, `avx2` or `portable`; a level the processor lacks is never run: the
/// best available level below the request runs instead; an unrecognised value is ignored).
///
/// ```
/// let levels = ksph::isa::available();
/// assert_eq!(levels.last(), Some(&"portable"));
/// assert!(levels.contains(&ksph::isa::active()));
/// ```
pub mod isa {
    pub use crate::simd::{active, available};
}

/// Measurements of the engine's own work, for the studies (docs/performance.md): not a stable
/// interface.
#[doc(hidden)]
pub mod diagnostics {
    pub use crate::eval::pipeline::{LaneUse, lane_use};
    /// Neighbours per vector of the generated loops (two registers of four on AVX2).
    pub const LANES: usize = crate::simd::LANES;
}

/// Spatial indices over a particle set.
pub mod neighbours {
    pub use crate::search::index::SpatialIndex;
}

pub use approximator::{Approximator, Config, Fallback, Support};
pub use error::{Error, Param};
pub use evaluation::Evaluation;
pub use generated::is_generated;
pub use kernel::{Kernel, KernelKind};
pub use multi_index::MultiIndex;
pub use neighbourhood::{Neighbourhood, Smoothing};
pub use particles::ParticleSet;
pub use periodic::PeriodicBox;
pub use refine::Refinement;
pub use request::{Column, Quantity, Request, Vector, VectorColumn};
pub use status::Status;
pub use stencil::Stencils;
pub use system::{Backend, Method};

/// The vector layer cannot be named from outside the crate (each block must fail to compile):
///
/// ```compile_fail
/// use ksph::simd::Lanes;
/// ```
/// ```compile_fail
/// use ksph::lanes::V512;
/// ```
/// ```compile_fail
/// use ksph::solve::batch::Batch;
/// ```
/// ```compile_fail
/// use ksph::solve::generated::Pair;
/// ```
/// ```compile_fail
/// use ksph::generated::{Pair, dispatch};
/// ```
///
/// while the safe LU hook can:
///
/// ```
/// use ksph::generated::{Lu, LuVisitor, visit_lu};
/// struct Size;
/// impl LuVisitor for Size {
///     type Output = usize;
///     fn visit<const M: usize, L: Lu<M>>(self) -> usize {
///         M
///     }
/// }
/// assert_eq!(visit_lu(2, 2, Size), if ksph::is_generated(2, 2) { Some(6) } else { None });
/// ```
#[cfg(doctest)]
struct VectorLayerIsPrivate;

/// The README's Rust examples run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

/// docs/fast-gauss.md's Rust example runs as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../docs/fast-gauss.md")]
struct FastGaussDoctests;
