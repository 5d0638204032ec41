//! The generated path: fill a [`Batch`] from a [`Neighbourhood`], then run the generated
//! moment-based assembly and LU of the target's `(d, k)` pair (docs/method.md §3–§5).
//!
//! Everything from the batch to the solution is inlined into one function per instruction-set
//! level (through [`simd::dispatch`], see [`per_level`]), so the same generated code runs with AVX-512 or AVX2 and fused multiply-adds
//! where the processor has them, and with baseline SSE2 elsewhere.

use crate::kernel::Kernel;
use crate::search::neighbourhood::Neighbourhood;
use crate::simd::{self, Isa, LANES, Lanes, WithIsa};
use crate::solve::batch::Batch;
use crate::solve::conditioning::{DATA_STEPS, FieldScale, finite_or_fail, rescale, unscale, worst};
use crate::solve::generated::{self, Pair, Source};
use crate::solve::post;
use crate::solve::refine::{self, Refinement};
use crate::solve::spec::{Method, Outcome, SystemSpec};
use crate::solve::workspace::Workspace;
use crate::status::Status;
use std::marker::PhantomData;

/// Copies the neighbourhood into the batch and computes, lane by lane, the scaled offsets
/// `y_j = (x_j − x)/H` and radial values `G_{m,j} = σ ΔΩ_j h_j^{-d} (H/h_j)^{2m} F_m(q_j)`
/// (docs/method.md §4). Neighbours outside their kernel's support get `G = 0`. Returns how many are
/// inside it, and whether every `h_j = H` (then the Gaussian's `G_m` are proportional).
#[inline(always)]
pub(crate) fn fill_batch<L: Lanes>(
    nb: &Neighbourhood,
    kernel: &Kernel,
    order: u32,
    batch: &mut Batch,
) -> (usize, bool) {
    let g = order as usize + 1;
    let n = nb.len();
    batch.reset(order as usize);
    batch.prepare(n);
    let (scale, dim, sigma) = (nb.scale, nb.dim, kernel.normalisation());
    let support2 = kernel.support_radius() * kernel.support_radius();
    let power = |h: f64| match dim {
        1 => h,
        2 => h * h,
        _ => h * h * h,
    };
    let uniform_h = nb.h.iter().all(|&hj| hj == scale);
    batch.index.copy_from_slice(&nb.index);
    for (i, y) in batch.y[..dim].iter_mut().enumerate() {
        for (dst, off) in y.iter_mut().zip(&nb.offset) {
            *dst = off[i];
        }
    }
    if uniform_h {
        let w = sigma / power(scale);
        for (dst, &v) in batch.base.iter_mut().zip(&nb.volume) {
            *dst = w * v;
        }
        // The radial loop below multiplies by t2 for m ≥ 1 either way: a previous target with
        // per-particle h must not leave its (H/h_j)² behind.
        batch.t2[..n].fill(1.0);
    } else {
        for j in 0..n {
            let hj = nb.h[j];
            let t = scale / hj;
            batch.base[j] = sigma * nb.volume[j] / power(hj);
            batch.t2[j] = t * t;
        }
    }
    let inv_h = 1.0 / scale;
    let mut inside = 0;
    let support2 = L::splat(support2);
    let mut radial = [L::ZERO; 16];
    let radial = &mut radial[..g];
    let mut c = 0;
    while c < batch.padded() {
        let mut r2 = L::ZERO;
        for i in 0..dim {
            let y = L::load(&batch.y[i][c..]) * inv_h;
            y.store(&mut batch.y[i][c..]);
            r2 = r2 + y * y;
        }
        let t2 = L::load(&batch.t2[c..]);
        // q² = |x_j − x|²/h_j² = |y|² (H/h_j)².
        let q2 = if uniform_h { r2 } else { r2 * t2 };
        kernel.radial_lanes(q2, radial);
        let base = L::load(&batch.base[c..]);
        let mut factor = base;
        for (m, f) in radial.iter().enumerate() {
            (*f * factor).store(&mut batch.g[m][c..]);
            factor = factor * t2;
        }
        // Padding lanes (past the real neighbours) do not count.
        let real = (batch.len() - c).min(LANES);
        let real_lanes = if real == LANES { u8::MAX } else { (1u8 << real) - 1 };
        inside += (q2.lt_mask(support2) & real_lanes).count_ones() as usize;
        c += LANES;
    }
    (inside, uniform_h)
}

/// The Gaussian's `G_m / G_0 = (−2)^m` when every `h_j = H`.
pub(crate) fn gaussian_ratios<const G: usize>() -> [f64; G] {
    let mut r = [1.0; G];
    for m in 1..G {
        r[m] = -2.0 * r[m - 1];
    }
    r
}

/// `‖A‖₁`, the largest column sum of absolute values.
///
/// The largest is kept by a comparison, not `f64::max`: inlined into the AVX-512 code, the
/// `max` reduction over the column sums was miscompiled by rustc 1.95's LLVM in release builds
/// (it returned column 0's sum where column 8 of a 10 × 10 `Â` was the largest; debug builds and
/// the AVX2 path were right), which made `rcond` up to 8 % high at some targets.
/// `studies/release_agreement.rs` checks every generated pair against the reference path in
/// release, where the tests (unoptimised) cannot see such a bug. A NaN sum is not kept either
/// way; the factorisation then fails and the target is `ill_conditioned`.
#[inline(always)]
fn norm1<const M: usize>(a: &[[f64; M]; M]) -> f64 {
    let mut best = 0.0f64;
    for c in 0..M {
        let mut s = 0.0;
        for row in a {
            s += row[c].abs();
        }
        if s > best {
            best = s;
        }
    }
    best
}

/// The factors of `Â`, its inverse and `1/κ₁(Â)`, or why there are none.
struct Factored<const M: usize> {
    lu: [[f64; M]; M],
    piv: [usize; M],
    inverse: [[f64; M]; M],
    rcond: f64,
}

/// The columns `c0..c0 + LANES` of `Â⁻¹` (lane `l` holds column `c0 + l`; lanes past `M` stay
/// zero), by forward and backward substitution with the factors of [`Pair::lu_factor`] on all
/// those columns at once: one vector operation per step instead of one solve per column.
#[inline(always)]
fn inverse_columns<I: Isa, const M: usize>(lu: &[[f64; M]; M], piv: &[usize; M], c0: usize) -> [I::V; M] {
    let mut x = [I::V::ZERO; M];
    for (r, row) in x.iter_mut().enumerate() {
        if (c0..c0 + LANES).contains(&r) {
            let mut e = [0.0; LANES];
            e[r - c0] = 1.0;
            *row = I::V::from_array(e);
        }
    }
    // The same row swaps, in the same order, as `lu_solve`.
    for (i, &p) in piv.iter().enumerate().take(M.saturating_sub(1)) {
        x.swap(i, p);
    }
    for i in 1..M {
        for j in 0..i {
            x[i] = I::fma(I::V::splat(-lu[i][j]), x[j], x[i]);
        }
    }
    // The reciprocals of the pivots are independent of each other and of the columns, so their
    // divisions overlap; the back substitution's dependent chain then only multiplies.
    let recip: [f64; M] = std::array::from_fn(|i| 1.0 / lu[i][i]);
    for i in (0..M).rev() {
        for j in i + 1..M {
            x[i] = I::fma(I::V::splat(-lu[i][j]), x[j], x[i]);
        }
        x[i] = x[i] * recip[i];
    }
    x
}

#[inline(always)]
fn factor<const D: usize, const G: usize, const M: usize, P: Pair<D, G, M>, I: Isa>(
    a: &[[f64; M]; M],
    rcond_min: f64,
) -> Result<Factored<M>, Outcome> {
    let anorm = norm1(a);
    if !anorm.is_finite() {
        return Err(Outcome::failed(Status::NonFinite, 0.0));
    }
    let mut lu = *a;
    let mut piv = [0; M];
    if !P::lu_factor(&mut lu, &mut piv) {
        return Err(Outcome::failed(Status::IllConditioned, 0.0));
    }
    // Column c of the inverse solves Â x = e_c; ‖Â⁻¹‖₁ is the largest column sum.
    let mut inverse = [[0.0; M]; M];
    let mut inv_norm = 0.0f64;
    for c0 in (0..M).step_by(LANES) {
        let x = inverse_columns::<I, M>(&lu, &piv, c0);
        let mut sums = I::V::ZERO;
        for (r, v) in x.iter().enumerate() {
            sums = sums + v.abs();
            let width = LANES.min(M - c0);
            inverse[r][c0..c0 + width].copy_from_slice(&v.to_array()[..width]);
        }
        for &s in &sums.to_array()[..LANES.min(M - c0)] {
            // A NaN column (an inverse that overflowed) must not vanish into a `max`.
            if !s.is_finite() {
                return Err(Outcome::failed(Status::IllConditioned, 0.0));
            }
            // (A comparison, not `max`: see `norm1`.)
            if s > inv_norm {
                inv_norm = s;
            }
        }
    }
    let rcond = 1.0 / (anorm * inv_norm);
    // A NaN from an overflowed inverse is rejected too.
    if rcond.is_nan() || rcond < rcond_min {
        return Err(Outcome::failed(
            Status::IllConditioned,
            if rcond.is_finite() { rcond } else { 0.0 },
        ));
    }
    Ok(Factored {
        lu,
        piv,
        inverse,
        rcond,
    })
}

fn degrees<const M: usize>(indices: &[[u8; 3]; M]) -> [u32; M] {
    indices.map(|e| u32::from(e[0]) + u32::from(e[1]) + u32::from(e[2]))
}

/// Gathers the fields into the batch, each scaled by a power of two near `1 / max |f_j|`
/// (the maximum taken lane-wise, with no serial dependence), and records the scales.
#[inline(always)]
fn gather_fields<L: Lanes>(batch: &mut Batch, fields: &[&[f64]], scales: &mut Vec<FieldScale>) {
    batch.gather_fields(fields);
    scales.clear();
    for f in &mut batch.f {
        let mut m = L::ZERO;
        for c in (0..f.len()).step_by(LANES) {
            m = m.max_abs(L::load(&f[c..]));
        }
        let s = FieldScale::for_max(m.to_array().iter().fold(0.0, |a: f64, &b| if b > a { b } else { a }));
        if s.down != 1.0 {
            for v in f.iter_mut() {
                *v *= s.down;
            }
        }
        scales.push(s);
    }
}

struct SolveJob<'a> {
    nb: &'a Neighbourhood,
    spec: &'a SystemSpec,
    fields: &'a [&'a [f64]],
    ws: &'a mut Workspace,
    out: &'a mut [f64],
}

#[inline(always)]
fn solve_target<const D: usize, const G: usize, const M: usize, P: Pair<D, G, M>, I: Isa>(
    job: SolveJob<'_>,
) -> Outcome {
    let SolveJob {
        nb,
        spec,
        fields,
        ws,
        out,
    } = job;
    let (inside, uniform_h) = fill_batch::<I::V>(nb, &spec.kernel, spec.order, &mut ws.batch);
    gather_fields::<I::V>(&mut ws.batch, fields, &mut ws.scales);
    ws.est.clear();
    ws.est.resize(out.len(), f64::NAN);
    let batch = &ws.batch;
    let h = nb.scale;
    let degrees = degrees(&P::MULTI_INDICES);
    let nrows = spec.rows.len();
    if spec.method == Method::PlainSph {
        if inside == 0 {
            return Outcome::failed(Status::TooFewNeighbours, 0.0);
        }
        let stride = batch.padded();
        ws.w.resize(M * stride, 0.0);
        P::weights::<I, Batch>(batch, &mut ws.w);
        let lambda = spec
            .amplification
            .then(|| amplification_plain::<I>(&ws.w, stride, &spec.rows));
        for (f, scale) in ws.scales.iter().enumerate() {
            let fv = &batch.f[f];
            for (i, &r) in spec.rows.iter().enumerate() {
                let row = &ws.w[r * stride..(r + 1) * stride];
                let mut acc = I::V::ZERO;
                for c in (0..stride).step_by(LANES) {
                    acc = I::fma(I::V::load(&row[c..]), I::V::load(&fv[c..]), acc);
                }
                let sign = if degrees[r] % 2 == 0 { 1.0 } else { -1.0 };
                out[f * nrows + i] = sign * rescale(acc.sum(), scale.up, h, degrees[r]);
            }
        }
        return finite_or_fail(out, None).with_lambda(lambda);
    }
    if inside < M {
        return Outcome::failed(Status::TooFewNeighbours, 0.0);
    }
    let mut a = [[0.0; M]; M];
    ws.b.resize(fields.len() * M, 0.0);
    let b: &mut [[f64; M]] = as_rows(&mut ws.b);
    if uniform_h && spec.kernel.kind().is_gaussian() {
        ws.t.resize(fields.len() * P::T_PROPORTIONAL, [0.0; LANES]);
        P::assemble_proportional::<I, Batch>(batch, &gaussian_ratios::<G>(), &mut a, b, &mut ws.t);
    } else {
        ws.t.resize(fields.len() * P::T_GENERAL, [0.0; LANES]);
        P::assemble_general::<I, Batch>(batch, &mut a, b, &mut ws.t);
    }
    let extra = Extra {
        w: &mut ws.w,
        w_seen: &mut ws.w_seen,
        r: &mut ws.r,
        low: &mut ws.low,
        est: &mut ws.est,
    };
    finish::<D, G, M, P, I, Batch, Batch>((batch, batch, batch.len()), &a, b, &ws.scales, spec, h, out, extra)
}

/// Buffers of [`finish`]: the kernel-derivative rows `W` of the source (refinement against the
/// data) and of the seen neighbours (the amplification indicator), the residuals at the
/// neighbours, the order-`(k−1)` solutions, and where the error estimate goes (laid out like the
/// values; empty: not wanted).
pub(crate) struct Extra<'a> {
    pub w: &'a mut Vec<f64>,
    pub w_seen: &'a mut Vec<f64>,
    pub r: &'a mut Vec<f64>,
    pub low: &'a mut Vec<f64>,
    pub est: &'a mut [f64],
}

/// The amplification indicator for plain SPH, whose weights are the rows themselves: `max_α Σ_j |W_{αj}|`.
#[inline(always)]
fn amplification_plain<I: Isa>(w: &[f64], stride: usize, rows: &[usize]) -> f64 {
    worst(rows.iter().map(|&r| {
        let mut acc = I::V::ZERO;
        for c in (0..stride).step_by(LANES) {
            acc = acc + I::V::load(&w[r * stride + c..]).abs();
        }
        acc.sum()
    }))
}

/// `y^α/α!` for every unknown `α` at one scaled offset.
#[inline(always)]
fn monomials<const M: usize>(indices: &[[u8; 3]; M], y: [f64; 3]) -> [f64; M] {
    indices.map(|e| {
        let mut v = 1.0;
        let mut fact = 1.0;
        for (i, &p) in e.iter().enumerate() {
            for q in 1..=p {
                v *= y[i];
                fact *= f64::from(q);
            }
        }
        v / fact
    })
}

/// Refinement against the data ([`Refinement::Data`]): the residuals of the fit at the
/// neighbours, `r_j = f_j − Σ_α ĉ_α y_j^α/α!`, accumulated in twice the working precision
/// ([`refine::residual_row`]), projected like the data (`b̂(r) = W r`), solved with the same
/// factors and added to `ĉ`. Each step shrinks the error by about `ε κ₁(Â)`, so where `κ₁` is
/// large one step is not enough: steps are repeated while the correction keeps shrinking, at
/// most [`DATA_STEPS`]. `w` holds the rows of [`Pair::weights`].
#[inline(always)]
fn correct_against_data<const D: usize, const G: usize, const M: usize, P: Pair<D, G, M>, I: Isa, S: Source<D, G>>(
    src: &S,
    field: usize,
    fac: &Factored<M>,
    w: &[f64],
    r: &mut Vec<f64>,
    c: &mut [f64; M],
) {
    let stride = src.padded();
    r.resize(stride, 0.0);
    let mut last = f64::INFINITY;
    for _ in 0..DATA_STEPS {
        for at in (0..stride).step_by(LANES) {
            let (y, _) = src.load::<I>(at);
            let ys: [[f64; LANES]; D] = y.map(|v| v.to_array());
            let fv = src.field::<I>(field, at).to_array();
            for l in 0..LANES {
                let mut yl = [0.0; 3];
                for i in 0..D {
                    yl[i] = ys[i][l];
                }
                let m = monomials(&P::MULTI_INDICES, yl);
                r[at + l] =
                    refine::residual_row(Refinement::Compensated, fv[l], m.iter().copied().zip(c.iter().copied()));
            }
        }
        let mut d = [0.0; M];
        for (row, dr) in d.iter_mut().enumerate() {
            let mut acc = I::V::ZERO;
            for at in (0..stride).step_by(LANES) {
                acc = I::fma(I::V::load(&w[row * stride + at..]), I::V::load(&r[at..]), acc);
            }
            *dr = acc.sum();
        }
        P::lu_solve(&fac.lu, &fac.piv, &mut d);
        let size = d.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        // A correction that no longer shrinks is rounding noise: stop before adding it.
        if size.is_nan() || size >= last {
            break;
        }
        for (x, dx) in c.iter_mut().zip(d) {
            *x += dx;
        }
        let cmax = c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if size <= f64::EPSILON * cmax {
            break;
        }
        last = size;
    }
}

/// Factors `Â`, checks its condition and (where asked) its amplification, solves for every
/// right-hand side in `b` and writes the kept derivatives, unscaled (docs/method.md §4), into
/// `out` (`rows` per field), then the error estimate (§12) into `extra.est` and the fit ratio into
/// the outcome. `src` is where the system came from (refinement against the data reads it
/// again); `seen` holds its `n_seen` real neighbours as the assembly saw them, for the pass after
/// the solve (the amplification indicator and the fit at the data).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn finish<
    const D: usize,
    const G: usize,
    const M: usize,
    P: Pair<D, G, M>,
    I: Isa,
    S: Source<D, G>,
    R: Source<D, G>,
>(
    (src, seen, n_seen): (&S, &R, usize),
    a: &[[f64; M]; M],
    b: &mut [[f64; M]],
    scales: &[FieldScale],
    spec: &SystemSpec,
    h: f64,
    out: &mut [f64],
    extra: Extra<'_>,
) -> Outcome {
    let degrees = degrees(&P::MULTI_INDICES);
    let nrows = spec.rows.len();
    extra.est.fill(f64::NAN);
    let fac = match factor::<D, G, M, P, I>(a, spec.rcond_min) {
        Ok(f) => f,
        Err(o) => return o,
    };
    if spec.refine == Refinement::Data {
        extra.w.resize(M * src.padded(), 0.0);
        P::weights::<I, S>(src, extra.w);
    }
    let lambda_rows = spec.amplification.then(|| {
        extra.w_seen.resize(M * seen.padded(), 0.0);
        P::weights::<I, R>(seen, extra.w_seen);
        post::amplification_rows::<I, M>(&fac.inverse, extra.w_seen, seen.padded(), &spec.rows)
    });
    let lambda = lambda_rows.map(|l| worst(l[..nrows].iter().copied()));
    if let Some(l) = lambda
        && (l.is_nan() || l > spec.lambda_max)
    {
        return Outcome {
            status: Status::UnstableStencil,
            rcond: Some(fac.rcond),
            lambda,
            fit_ratio: None,
        };
    }
    // The order-(k−1) right-hand sides: the leading part of each b̂, before the solve overwrites it.
    extra.low.resize(b.len() * M, 0.0);
    let low: &mut [[f64; M]] = as_rows(extra.low);
    low.copy_from_slice(b);
    for (f, (rhs, scale)) in b.iter_mut().zip(scales).enumerate() {
        match spec.refine {
            Refinement::None => P::lu_solve(&fac.lu, &fac.piv, rhs),
            Refinement::Data => {
                P::lu_solve(&fac.lu, &fac.piv, rhs);
                correct_against_data::<D, G, M, P, I, S>(src, f, &fac, extra.w, extra.r, rhs);
            }
            how => {
                // `a` is still the unfactored Â (`factor` works on a copy): nothing to save but b̂.
                let original = *rhs;
                P::lu_solve(&fac.lu, &fac.piv, rhs);
                let mut r = refine::residual(how, a, &original, rhs);
                P::lu_solve(&fac.lu, &fac.piv, &mut r);
                for (x, d) in rhs.iter_mut().zip(r) {
                    *x += d;
                }
            }
        }
        for (i, &r) in spec.rows.iter().enumerate() {
            out[f * nrows + i] = rescale(rhs[r], scale.up, h, degrees[r]);
        }
    }
    let m1 = degrees.iter().filter(|&&d| d < spec.order).count();
    let lower = m1 > 0 && post::lower_solve(a, m1, low);
    // The rounding level of a fit, relative to max |f_j| (docs/method.md §12).
    let floor = (n_seen + 4 * M) as f64 * f64::EPSILON / fac.rcond;
    let mut fit_ratio = None;
    for (f, scale) in scales.iter().enumerate() {
        let used = if lower { m1 } else { 0 };
        let fit = post::fit::<I, D, G, M, R>(seen, f, &P::MULTI_INDICES, &b[f], &low[f], used);
        if lower {
            let q = fit.ratio(floor * fit.max_f);
            fit_ratio = Some(worst([fit_ratio.unwrap_or(0.0), q].into_iter()));
        }
        if extra.est.is_empty() {
            continue;
        }
        for (i, &r) in spec.rows.iter().enumerate() {
            let e = if degrees[r] < spec.order {
                if lower { (b[f][r] - low[f][r]).abs() } else { f64::NAN }
            } else {
                lambda_rows.map_or(f64::NAN, |l| l[i] * fit.max_high)
            };
            extra.est[f * nrows + i] = rescale(e, scale.up, h, degrees[r]);
        }
    }
    let outcome = Outcome {
        fit_ratio,
        ..finite_or_fail(out, Some(fac.rcond)).with_lambda(lambda)
    };
    if outcome.status.is_ok()
        && let Some(q) = fit_ratio
        && (q.is_nan() || q > spec.fit_ratio_max)
    {
        return Outcome {
            status: Status::UnstableStencil,
            ..outcome
        };
    }
    outcome
}

/// Views a flat buffer of `n · M` values as `n` rows of `M`.
pub(crate) fn as_rows<const M: usize>(v: &mut [f64]) -> &mut [[f64; M]] {
    let (rows, rest) = v.as_chunks_mut::<M>();
    debug_assert!(rest.is_empty());
    rows
}

struct StencilJob<'a> {
    nb: &'a Neighbourhood,
    spec: &'a SystemSpec,
    ws: &'a mut Workspace,
    weights: &'a mut [f64],
}

#[inline(always)]
fn stencil_target<const D: usize, const G: usize, const M: usize, P: Pair<D, G, M>, I: Isa>(
    job: StencilJob<'_>,
) -> Outcome {
    let StencilJob { nb, spec, ws, weights } = job;
    let (inside, uniform_h) = fill_batch::<I::V>(nb, &spec.kernel, spec.order, &mut ws.batch);
    ws.batch.gather_fields(&[]);
    let batch = &ws.batch;
    let (n, stride) = (batch.len(), batch.padded());
    ws.w.resize(M * stride, 0.0);
    let h = nb.scale;
    let degrees = degrees(&P::MULTI_INDICES);
    if spec.method == Method::PlainSph {
        if inside == 0 {
            return Outcome::failed(Status::TooFewNeighbours, 0.0);
        }
        P::weights::<I, Batch>(batch, &mut ws.w);
        let mut lambda = 0.0f64;
        for (i, &r) in spec.rows.iter().enumerate() {
            let sign = if degrees[r] % 2 == 0 { 1.0 } else { -1.0 };
            let row = &ws.w[r * stride..r * stride + n];
            lambda = worst([lambda, row.iter().map(|v| v.abs()).sum()].into_iter());
            for j in 0..n {
                weights[i * n + j] = sign * unscale(row[j], h, degrees[r]);
            }
        }
        return finite_or_fail(weights, None).with_lambda(spec.amplification.then_some(lambda));
    }
    if inside < M {
        return Outcome::failed(Status::TooFewNeighbours, 0.0);
    }
    let mut a = [[0.0; M]; M];
    if uniform_h && spec.kernel.kind().is_gaussian() {
        P::assemble_proportional::<I, Batch>(batch, &gaussian_ratios::<G>(), &mut a, &mut [], &mut []);
    } else {
        P::assemble_general::<I, Batch>(batch, &mut a, &mut [], &mut []);
    }
    let fac = match factor::<D, G, M, P, I>(&a, spec.rcond_min) {
        Ok(f) => f,
        Err(o) => return o,
    };
    P::weights::<I, Batch>(batch, &mut ws.w);
    // φ_{α j} = Σ_r (Â⁻¹)_{α r} W_{r j} / H^{|α|} (docs/method.md §5), only for the kept rows;
    // Λ̂ = max_α Σ_j |H^{|α|} φ_{α j}| (§10), summed in neighbour order before unscaling.
    let mut lambda = 0.0f64;
    for (i, &alpha) in spec.rows.iter().enumerate() {
        let row = &mut weights[i * n..(i + 1) * n];
        row.fill(0.0);
        for r in 0..M {
            let coef = fac.inverse[alpha][r];
            let wr = &ws.w[r * stride..r * stride + n];
            for (o, &wv) in row.iter_mut().zip(wr) {
                *o += coef * wv;
            }
        }
        lambda = worst([lambda, row.iter().map(|v| v.abs()).sum()].into_iter());
        for o in row.iter_mut() {
            *o = unscale(*o, h, degrees[alpha]);
        }
    }
    let lambda = spec.amplification.then_some(lambda);
    if let Some(l) = lambda
        && (l.is_nan() || l > spec.lambda_max)
    {
        return Outcome {
            status: Status::UnstableStencil,
            rcond: Some(fac.rcond),
            lambda,
            fit_ratio: None,
        };
    }
    finite_or_fail(weights, Some(fac.rcond)).with_lambda(lambda)
}

/// A job that runs a generated pair's kernels at any instruction-set level.
pub(crate) trait PairJob {
    type Output;
    fn run<const D: usize, const G: usize, const M: usize, P: Pair<D, G, M>, I: Isa>(self) -> Self::Output;
}

/// A [`PairJob`] with its pair chosen: what [`simd::dispatch`] runs at the active level.
pub(crate) struct AtLevel<J, P, const D: usize, const G: usize, const M: usize>(J, PhantomData<P>);

impl<J: PairJob, P: Pair<D, G, M>, const D: usize, const G: usize, const M: usize> WithIsa for AtLevel<J, P, D, G, M> {
    type Output = J::Output;

    #[inline(always)]
    fn with<S: Isa>(self, _isa: S) -> J::Output {
        self.0.run::<D, G, M, P, S>()
    }
}

/// Runs `job` on pair `P` through [`simd::dispatch`]: once per batch or group, at every level.
#[inline]
pub(crate) fn at_level<J: PairJob, const D: usize, const G: usize, const M: usize, P: Pair<D, G, M>>(
    job: J,
) -> J::Output {
    simd::dispatch(AtLevel::<J, P, D, G, M>(job, PhantomData))
}

/// Makes a job type with a generic `run::<D, G, M, P, I>(job)` a [`PairJob`] and the
/// [`PairVisitor`](crate::solve::generated::PairVisitor) that runs it through
/// [`simd::dispatch`]. (The three instance names are no longer used: `simd/` compiles the
/// instances; they stay so that callers need not change.)
macro_rules! per_level {
    ($job:ident, $run:ident, $avx512:ident, $avx2:ident, $baseline:ident, $out:ty) => {
        impl $crate::solve::fast::PairJob for $job<'_> {
            type Output = $out;

            #[inline(always)]
            fn run<
                const D: usize,
                const G: usize,
                const M: usize,
                P: $crate::solve::generated::Pair<D, G, M>,
                I: $crate::simd::Isa,
            >(
                self,
            ) -> $out {
                $run::<D, G, M, P, I>(self)
            }
        }

        impl $crate::solve::generated::PairVisitor for $job<'_> {
            type Output = $out;

            fn visit<const D: usize, const G: usize, const M: usize, P: $crate::solve::generated::Pair<D, G, M>>(
                self,
            ) -> $out {
                $crate::solve::fast::at_level::<_, D, G, M, P>(self)
            }
        }
    };
}

pub(crate) use per_level;

per_level!(
    SolveJob,
    solve_target,
    solve_avx512,
    solve_avx2,
    solve_baseline,
    Outcome
);
per_level!(
    StencilJob,
    stencil_target,
    stencil_avx512,
    stencil_avx2,
    stencil_baseline,
    Outcome
);

pub(crate) fn solve(
    nb: &Neighbourhood,
    spec: &SystemSpec,
    fields: &[&[f64]],
    ws: &mut Workspace,
    out: &mut [f64],
) -> Outcome {
    generated::dispatch(
        spec.dim(),
        spec.order,
        SolveJob {
            nb,
            spec,
            fields,
            ws,
            out,
        },
    )
    .expect("the caller checked that the pair is generated")
}

pub(crate) fn stencil(nb: &Neighbourhood, spec: &SystemSpec, ws: &mut Workspace, weights: &mut [f64]) -> Outcome {
    generated::dispatch(spec.dim(), spec.order, StencilJob { nb, spec, ws, weights })
        .expect("the caller checked that the pair is generated")
}
