//! One target's system `Â ĉ = b̂` (docs/method.md §3–§5), from a [`Neighbourhood`] to derivatives or
//! stencil weights, on the generated path or the reference path.
//!
//! This is the layer the [`crate::Approximator`] runs per target; it is public so that tests,
//! benchmarks and other drivers (MPI ranks, bindings) can call it on neighbourhoods of their own.

use crate::kernel::Kernel;
use crate::multi_index::{self, MultiIndex};
use crate::search::neighbourhood::Neighbourhood;
use crate::simd::{Isa, Levels, WithIsa};
use crate::solve::batch::Batch;
use crate::solve::refine::Refinement;
use crate::solve::{fast, reference};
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
    /// Applies to [`solve`]; [`stencil`] ignores it.
    pub refine: Refinement,
    /// Compute the amplification indicator `Λ̂` of every solved target ([`Outcome::lambda`]) and
    /// judge it against `lambda_max` (off by default: it costs about half an evaluation again,
    /// docs/performance.md).
    pub amplification: bool,
    /// Targets with `Λ̂ > lambda_max` are [`Status::UnstableStencil`] (`f64::INFINITY`: never;
    /// only checked where `amplification` is on).
    pub lambda_max: f64,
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
            amplification: false,
            lambda_max: default_lambda_max(order),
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

    /// Whether this spec runs on generated code.
    pub fn uses_generated_code(&self) -> bool {
        self.backend == Backend::Auto && crate::solve::generated::is_generated(self.dim(), self.order)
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
}

impl Outcome {
    pub(crate) fn failed(status: Status, rcond: f64) -> Outcome {
        Outcome {
            status,
            rcond: Some(rcond),
            lambda: None,
        }
    }

    pub(crate) fn with_lambda(self, lambda: Option<f64>) -> Outcome {
        Outcome { lambda, ..self }
    }
}

/// Scratch space reused from target to target (one per thread).
#[derive(Default)]
pub struct Workspace {
    pub(crate) batch: Batch,
    /// Kernel-derivative rows `W` (stencils and plain SPH).
    pub(crate) w: Vec<f64>,
    /// Right-hand sides, `M` per field.
    pub(crate) b: Vec<f64>,
    /// Residuals at the neighbours (refinement against the data).
    pub(crate) r: Vec<f64>,
    /// Lane accumulators of the right-hand-side moments.
    pub(crate) t: Vec<[f64; crate::simd::LANES]>,
    pub(crate) scales: Vec<FieldScale>,
}

/// Per-field scaling by a power of two near `1 / max |f_j|`, exact in both directions, so that
/// values near `1e±300` neither overflow nor underflow in `b̂` (docs/method.md §9, issue "extremes").
#[derive(Clone, Copy, Debug)]
pub(crate) struct FieldScale {
    /// Multiply the field by this before the solve.
    pub down: f64,
    /// Multiply the solution by this after.
    pub up: f64,
}

impl FieldScale {
    pub(crate) fn for_max(max_abs: f64) -> FieldScale {
        if max_abs.is_nan() || max_abs <= 0.0 || !max_abs.is_finite() {
            return FieldScale { down: 1.0, up: 1.0 };
        }
        // max_abs = m · 2^e with m in [1, 2); both 2^e and 2^-e are representable for
        // e in [-1022, 1023] when built as below.
        let e = max_abs.log2().floor() as i32;
        let e = e.clamp(-1020, 1020);
        FieldScale {
            down: pow2(-e),
            up: pow2(e),
        }
    }
}

/// `2^e` exactly, for `e` in `[-1074, 1023]`.
pub(crate) fn pow2(e: i32) -> f64 {
    if e >= -1022 {
        f64::from_bits(((e + 1023) as u64) << 52)
    } else {
        f64::from_bits(1u64 << (e + 1074))
    }
}

/// Status `ok` with `rcond` when every number of `out` (derivatives or stencil weights) is
/// finite, else `non_finite` (docs/method.md §9). Shared by the generated and reference paths.
pub(crate) fn finite_or_fail(out: &[f64], rcond: Option<f64>) -> Outcome {
    if out.iter().all(|v| v.is_finite()) {
        Outcome {
            status: Status::Ok,
            rcond,
            lambda: None,
        }
    } else {
        Outcome::failed(Status::NonFinite, rcond.unwrap_or(0.0))
    }
}

/// `v / H^n` by repeated division (no overflow of `H^-n` on the way).
#[inline]
pub(crate) fn unscale(mut v: f64, h: f64, n: u32) -> f64 {
    for _ in 0..n {
        v /= h;
    }
    v
}

/// `c · up / H^n`, the solution of the scaled system back in the user's units (docs/method.md §4
/// and the per-field power of two `up`). The two factors are applied in the order that keeps the
/// intermediate in range: a representable result never overflows on the way.
#[inline]
pub(crate) fn rescale(c: f64, up: f64, h: f64, n: u32) -> f64 {
    let v = if h >= 1.0 {
        unscale(c, h, n) * up
    } else {
        unscale(c * up, h, n)
    };
    if v.is_finite() && (v != 0.0 || c == 0.0) {
        return v;
    }
    let w = if h >= 1.0 {
        unscale(c * up, h, n)
    } else {
        unscale(c, h, n) * up
    };
    if w.is_finite() { w } else { v }
}

/// Whether a hand-built neighbourhood can be solved: the dimension is the kernel's, the
/// per-neighbour arrays have one entry per index, every index is inside every field, and the
/// scale and smoothing lengths are positive and finite (the `Approximator` always builds such
/// neighbourhoods; callers of this layer may not).
fn consistent(nb: &Neighbourhood, spec: &SystemSpec, fields: &[&[f64]]) -> bool {
    let n = nb.len();
    let unknowns = spec.unknowns();
    let shape = nb.dim == spec.dim()
        && nb.offset.len() == n
        && nb.h.len() == n
        && nb.volume.len() == n
        && nb.scale.is_finite()
        && nb.scale > 0.0
        && spec.rows.iter().all(|&r| r < unknowns);
    if !shape {
        return false;
    }
    let shortest = fields.iter().map(|f| f.len()).min().unwrap_or(usize::MAX);
    crate::simd::dispatch(NeighboursValid { nb, shortest })
}

/// The per-neighbour half of [`consistent`]: one pass per array with `&` rather than `&&`, so
/// that there is no early exit to predict and each pass vectorises (compiled for AVX-512 where
/// the processor has it, this check costs a few per cent of a solve).
struct NeighboursValid<'a> {
    nb: &'a Neighbourhood,
    shortest: usize,
}

impl WithIsa for NeighboursValid<'_> {
    type Output = bool;
    const LEVELS: Levels = Levels::AVX512_OR_PORTABLE;

    #[inline(always)]
    fn with<S: Isa>(self, _isa: S) -> bool {
        let NeighboursValid { nb, shortest } = self;
        let all = |v: &[f64], ok: fn(f64) -> bool| v.iter().fold(true, |acc, &x| acc & ok(x));
        all(&nb.h, |h| (h > 0.0) & (h < f64::INFINITY))
            & all(&nb.volume, |v| (0.0..f64::INFINITY).contains(&v))
            & all(nb.offset.as_flattened(), |o| o.abs() < f64::INFINITY)
            & nb.index.iter().fold(true, |acc, &j| acc & ((j as usize) < shortest))
    }
}

/// Derivatives of several fields at one target: `out[f * rows + i]` is kept derivative `i` of
/// field `f`. `fields[f][j]` is the value at particle `j` (indexed like `nb.index`). On failure
/// `out` is zeroed and the outcome says why.
pub fn solve(nb: &Neighbourhood, spec: &SystemSpec, fields: &[&[f64]], ws: &mut Workspace, out: &mut [f64]) -> Outcome {
    if !consistent(nb, spec, fields) || out.len() != fields.len() * spec.rows.len() {
        out.fill(0.0);
        return Outcome::failed(Status::BadInput, 0.0);
    }
    solve_checked(nb, spec, fields, ws, out)
}

/// [`solve`] for a neighbourhood known to be consistent (built by `neighbourhood::gather` from
/// a validated particle set).
pub(crate) fn solve_checked(
    nb: &Neighbourhood,
    spec: &SystemSpec,
    fields: &[&[f64]],
    ws: &mut Workspace,
    out: &mut [f64],
) -> Outcome {
    let outcome = if spec.uses_generated_code() {
        fast::solve(nb, spec, fields, ws, out)
    } else {
        reference::solve(nb, spec, fields, out)
    };
    if !outcome.status.is_ok() {
        out.fill(0.0);
    }
    outcome
}

/// Stencil weights (docs/method.md §5) of one target: `weights[i * n + j]` multiplies `f` at
/// neighbour `j` (particle `nb.index[j]`) in kept derivative `i`, `n = nb.len()`. On failure the
/// weights are zeroed and the outcome says why.
pub fn stencil(nb: &Neighbourhood, spec: &SystemSpec, ws: &mut Workspace, weights: &mut Vec<f64>) -> Outcome {
    if !consistent(nb, spec, &[]) {
        weights.clear();
        weights.resize(spec.rows.len() * nb.len(), 0.0);
        return Outcome::failed(Status::BadInput, 0.0);
    }
    stencil_checked(nb, spec, ws, weights)
}

/// [`stencil`] for a neighbourhood known to be consistent.
pub(crate) fn stencil_checked(
    nb: &Neighbourhood,
    spec: &SystemSpec,
    ws: &mut Workspace,
    weights: &mut Vec<f64>,
) -> Outcome {
    weights.clear();
    weights.resize(spec.rows.len() * nb.len(), 0.0);
    let outcome = if spec.uses_generated_code() {
        fast::stencil(nb, spec, ws, weights)
    } else {
        reference::stencil(nb, spec, weights)
    };
    if !outcome.status.is_ok() {
        weights.fill(0.0);
    }
    outcome
}
