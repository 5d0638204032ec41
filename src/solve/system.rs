//! One target's system `Â ĉ = b̂` (docs/method.md §3–§5), from a [`Neighbourhood`] to derivatives or
//! stencil weights, on the generated path or the reference path.
//!
//! This is the layer the [`crate::Approximator`] runs per target; it is public so that tests,
//! benchmarks and other drivers (MPI ranks, bindings) can call it on neighbourhoods of their own.

use crate::search::neighbourhood::Neighbourhood;
use crate::simd::{Isa, Levels, WithIsa};
use crate::solve::{fast, reference};
use crate::status::Status;

pub(crate) use crate::solve::conditioning::{FieldScale, finite_or_fail, rescale};
pub use crate::solve::spec::{
    Backend, DEFAULT_FIT_RATIO_MAX, DEFAULT_RCOND_MIN, Method, Outcome, SystemSpec, default_lambda_max,
};
pub use crate::solve::workspace::Workspace;

impl SystemSpec {
    /// Whether this spec runs on generated code.
    pub fn uses_generated_code(&self) -> bool {
        self.backend == Backend::Auto && crate::solve::generated::is_generated(self.dim(), self.order)
    }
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
/// `out` is zeroed and the outcome says why. The error estimate of the solve is then
/// [`Workspace::error_estimate`].
pub fn solve(nb: &Neighbourhood, spec: &SystemSpec, fields: &[&[f64]], ws: &mut Workspace, out: &mut [f64]) -> Outcome {
    if !consistent(nb, spec, fields) || out.len() != fields.len() * spec.rows.len() {
        out.fill(0.0);
        ws.est.clear();
        ws.est.resize(out.len(), f64::NAN);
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
        ws.est.resize(out.len(), 0.0);
        reference::solve(nb, spec, fields, out, &mut ws.est)
    };
    if !outcome.status.is_ok() {
        out.fill(0.0);
        ws.est.fill(f64::NAN);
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
