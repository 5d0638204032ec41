//! What one target's system computes ([`SystemSpec`], [`Method`], [`Backend`], the thresholds)
//! and what it reports ([`Outcome`]): the vocabulary both paths share. Below `system.rs`,
//! `fast.rs` and `reference.rs`; imports neither.

use crate::kernel::Kernel;
use crate::multi_index::{self, MultiIndex};
use crate::solve::refine::Refinement;
use crate::status::Status;

/// Corrected SPH (the default) or the uncorrected sums of docs/method.md §2.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Method {
    /// Solve the `M × M` system: exact for polynomials of degree ≤ k.
    Corrected,
    /// Plain SPH: `D^α f ≈ (−1)^{|α|} Σ_j f_j (D^α K)(x_j − x) ΔΩ_j`, no correction.
    PlainSph,
}

/// Which implementation solves the systems.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum Backend {
    /// Generated code where the `(d, k)` pair was generated, else the reference path.
    Auto,
    /// The general nalgebra path, for any `(d, k)`: the oracle the generated code is tested against.
    Reference,
    /// The improved fast Gauss transform ([`crate::fast_gauss`], docs/fast-gauss.md): the moments
    /// of the uncut Gaussian from truncated Taylor expansions about clusters of particles, each
    /// within `tolerance · Σ_j |weight_j|` of the direct sum, then the same per-target solve.
    /// Needs [`crate::KernelKind::GaussianUncut`], a fixed `h` and an order up to
    /// [`crate::fast_gauss::MAX_ORDER`]; `tolerance` must be in (0, 1).
    FastGauss { tolerance: f64 },
}

/// Default threshold on the reciprocal condition number `1/κ₁(Â)`; see docs/stability.md for
/// the measurements behind it.
pub const DEFAULT_RCOND_MIN: f64 = 1e-12;

/// Default threshold on the amplification indicator `Λ̂` (docs/method.md §10) when the highest
/// kept derivative has order `m`: `10^{m+1}`. Targets above it are [`Status::UnstableStencil`].
/// `Λ̂` of healthy stencils grows with the order of the derivative (the weights of an `m`-th
/// derivative scale like `(H/Δx)^m`): on the ordinary targets of docs/stability.md ("The
/// amplification threshold") it stays below `1.5 · 10^m`, so the default leaves a margin of 6 or
/// more; the survey there is what it was chosen from.
pub fn default_lambda_max(highest_order: u32) -> f64 {
    10f64.powi(highest_order as i32 + 1)
}

/// Default threshold on the fit ratio ([`Outcome::fit_ratio`]): `f64::INFINITY`, no target is
/// judged by it (docs/stability.md, "The error estimate").
pub const DEFAULT_FIT_RATIO_MAX: f64 = f64::INFINITY;

/// What to compute at each target.
#[derive(Clone, Debug)]
pub struct SystemSpec {
    pub kernel: Kernel,
    pub order: u32,
    pub method: Method,
    pub backend: Backend,
    /// Targets with `rcond < rcond_min` are [`Status::IllConditioned`].
    pub rcond_min: f64,
    /// Positions, in the full list [`multi_index::up_to`]`(dim, order)`, of the derivatives to keep.
    pub rows: Vec<usize>,
    /// One step of iterative refinement after each solve ([`Refinement`]; off by default).
    /// Applies to [`solve`](crate::solve::system::solve); [`stencil`](crate::solve::system::stencil)
    /// ignores it.
    pub refine: Refinement,
    /// Compute the amplification indicator `Λ̂` of every solved target ([`Outcome::lambda`]) and
    /// judge it against `lambda_max` (on by default; docs/performance.md, "The amplification
    /// indicator", for its cost).
    pub amplification: bool,
    /// Targets with `Λ̂ > lambda_max` are [`Status::UnstableStencil`] (`f64::INFINITY`: never;
    /// only checked where `amplification` is on).
    pub lambda_max: f64,
    /// Targets whose fit ratio ([`Outcome::fit_ratio`]) is above this are
    /// [`Status::UnstableStencil`] (`f64::INFINITY`, the default: never).
    pub fit_ratio_max: f64,
}

impl SystemSpec {
    /// All derivatives up to `order`, corrected, automatic backend, default threshold.
    pub fn new(kernel: Kernel, order: u32) -> SystemSpec {
        let m = multi_index::count(kernel.dim(), order);
        SystemSpec {
            kernel,
            order,
            method: Method::Corrected,
            backend: Backend::Auto,
            rcond_min: DEFAULT_RCOND_MIN,
            rows: (0..m).collect(),
            refine: Refinement::None,
            amplification: true,
            lambda_max: default_lambda_max(order),
            fit_ratio_max: DEFAULT_FIT_RATIO_MAX,
        }
    }

    pub fn dim(&self) -> usize {
        self.kernel.dim()
    }

    /// Number of unknowns `M`.
    pub fn unknowns(&self) -> usize {
        multi_index::count(self.dim(), self.order)
    }

    /// The kept derivatives.
    pub fn kept(&self) -> Vec<MultiIndex> {
        let all = multi_index::up_to(self.dim(), self.order);
        self.rows.iter().map(|&r| all[r]).collect()
    }
}

/// Outcome of one target: its status, reciprocal condition number (0 when the system was
/// not solved; `None` for plain SPH, which solves nothing) and amplification indicator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    pub status: Status,
    pub rcond: Option<f64>,
    /// `Λ̂ = max_α H^{|α|} Σ_j |φ_{αj}|` over the kept derivatives (docs/method.md §10), when
    /// [`SystemSpec::amplification`] is on and the weights exist (the system was solved, or plain
    /// SPH); `None` otherwise.
    pub lambda: Option<f64>,
    /// The fit at the data (docs/method.md §12): the kernel-weighted RMS of the order-`k`
    /// residuals `r_j = f_j − Σ_α ĉ_α y_j^α/α!` at the neighbours over that of the order-`(k−1)`
    /// fit on the same neighbours, each floored at the rounding level
    /// `(n + 4M) ε κ₁(Â) max_j |f_j|`, the largest over the fields. Below 1 where the higher order
    /// fits its own data better (smooth data, a stable stencil). `None` at order 0, for plain SPH,
    /// the fast Gauss transform (no per-neighbour pass), without fields, or where the system was
    /// not solved.
    pub fit_ratio: Option<f64>,
}

impl Outcome {
    pub(crate) fn failed(status: Status, rcond: f64) -> Outcome {
        Outcome {
            status,
            rcond: Some(rcond),
            lambda: None,
            fit_ratio: None,
        }
    }

    /// An ok outcome with nothing measured yet (the value arrays are filled before the solves).
    pub(crate) const fn blank() -> Outcome {
        Outcome {
            status: Status::Ok,
            rcond: None,
            lambda: None,
            fit_ratio: None,
        }
    }

    pub(crate) fn with_lambda(self, lambda: Option<f64>) -> Outcome {
        Outcome { lambda, ..self }
    }
}
