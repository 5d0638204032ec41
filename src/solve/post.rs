//! The generated path's pass after the solve (docs/method.md §10, §12): the lanes as the
//! assembly saw them ([`Seen`], recorded by [`Recorder`] without computing a kernel value twice),
//! the order-`(k−1)` solution on the leading block of `Â` ([`lower_solve`]) and one sweep over the
//! real neighbours for the amplification indicator's row sums and the fit at the data
//! ([`amplification_rows`], [`fit`]). Below `fast.rs`; the reference path computes the same
//! quantities its own way.

use crate::simd::{Isa, LANES, Lanes};
use crate::solve::generated::Source;
use std::cell::RefCell;

/// The lanes of one target as the assembly read them (offsets, radial values and scaled field
/// values), stored whole: lanes outside the support or past the neighbours carry `G = 0` and add
/// nothing to any sum after the solve. (Compacting them instead costs a scalar store per lane and
/// array on AVX2, more than the vector pass over the empty lanes: measured, docs/stability.md
/// "Cost".)
#[derive(Default)]
pub(crate) struct Seen {
    y: [Vec<f64>; 3],
    g: Vec<Vec<f64>>,
    f: Vec<Vec<f64>>,
    padded: usize,
}

impl Seen {
    fn start(&mut self, dims: usize, radial: usize, fields: usize, padded: usize) {
        for v in &mut self.y[..dims] {
            if v.len() < padded {
                v.resize(padded, 0.0);
            }
        }
        self.g.resize_with(radial, Vec::new);
        self.f.resize_with(fields, Vec::new);
        for v in self.g.iter_mut().chain(self.f.iter_mut()) {
            if v.len() < padded {
                v.resize(padded, 0.0);
            }
        }
        self.padded = padded;
    }
}

impl<const D: usize, const G: usize> Source<D, G> for Seen {
    #[inline(always)]
    fn padded(&self) -> usize {
        self.padded
    }

    #[inline(always)]
    fn load<I: Isa>(&self, c: usize) -> ([I::V; D], [I::V; G]) {
        // Loops, not `std::array::from_fn`: its closure was left out of line in the hot loop
        // (callgrind: `Wrapped::call_mut`, 9 % of an evaluation with Λ̂ before issue 22).
        let (mut y, mut g) = ([I::V::ZERO; D], [I::V::ZERO; G]);
        for (i, v) in y.iter_mut().enumerate() {
            *v = I::V::load(&self.y[i][c..]);
        }
        for (m, v) in g.iter_mut().enumerate() {
            *v = I::V::load(&self.g[m][c..]);
        }
        (y, g)
    }

    #[inline(always)]
    fn field<I: Isa>(&self, f: usize, c: usize) -> I::V {
        I::V::load(&self.f[f][c..])
    }
}

/// A [`Source`] that hands its inner source's lanes on unchanged and records the real ones into
/// a [`Seen`]: the assembly's one evaluation of the kernel then also serves the pass after the
/// solve.
pub(crate) struct Recorder<'a, S> {
    src: &'a S,
    seen: RefCell<&'a mut Seen>,
    fields: usize,
}

impl<'a, S> Recorder<'a, S> {
    pub(crate) fn new<const D: usize, const G: usize>(src: &'a S, seen: &'a mut Seen, fields: usize) -> Recorder<'a, S>
    where
        S: Source<D, G>,
    {
        seen.start(D, G, fields, src.padded());
        Recorder {
            src,
            seen: RefCell::new(seen),
            fields,
        }
    }

    /// Ends the recording: the [`Seen`] lanes.
    pub(crate) fn finish(self) -> &'a mut Seen {
        self.seen.into_inner()
    }
}

impl<const D: usize, const G: usize, S: Source<D, G>> Source<D, G> for Recorder<'_, S> {
    #[inline(always)]
    fn padded(&self) -> usize {
        self.src.padded()
    }

    #[inline(always)]
    fn load<I: Isa>(&self, c: usize) -> ([I::V; D], [I::V; G]) {
        let (y, g) = self.src.load::<I>(c);
        let mut seen = self.seen.borrow_mut();
        for (i, v) in y.iter().enumerate() {
            v.store(&mut seen.y[i][c..]);
        }
        for (m, v) in g.iter().enumerate() {
            v.store(&mut seen.g[m][c..]);
        }
        for f in 0..self.fields {
            self.src.field::<I>(f, c).store(&mut seen.f[f][c..]);
        }
        (y, g)
    }

    #[inline(always)]
    fn field<I: Isa>(&self, f: usize, c: usize) -> I::V {
        self.src.field::<I>(f, c)
    }
}

/// Solves the order-`(k−1)` system `A₁₁ c' = b₁` (the leading `m1 × m1` block of the unfactored
/// `a`, docs/method.md §12) for every right-hand side in `low` (their leading `m1` entries; the
/// rest is left as it is) by Gaussian elimination with partial pivoting. `false` where the block
/// is singular or a pivot is not finite.
#[inline(always)]
pub(crate) fn lower_solve<const M: usize>(a: &[[f64; M]; M], m1: usize, low: &mut [[f64; M]]) -> bool {
    let mut lu = *a;
    let mut piv = [0usize; M];
    for k in 0..m1 {
        let mut p = k;
        for i in k + 1..m1 {
            if lu[i][k].abs() > lu[p][k].abs() {
                p = i;
            }
        }
        let pivot = lu[p][k];
        if pivot == 0.0 || !pivot.is_finite() {
            return false;
        }
        lu.swap(k, p);
        piv[k] = p;
        for i in k + 1..m1 {
            let l = lu[i][k] / pivot;
            lu[i][k] = l;
            for j in k + 1..m1 {
                lu[i][j] -= l * lu[k][j];
            }
        }
    }
    for x in low.iter_mut() {
        for k in 0..m1 {
            x.swap(k, piv[k]);
        }
        for i in 1..m1 {
            for j in 0..i {
                x[i] -= lu[i][j] * x[j];
            }
        }
        for i in (0..m1).rev() {
            for j in i + 1..m1 {
                x[i] -= lu[i][j] * x[j];
            }
            x[i] /= lu[i][i];
        }
    }
    true
}

/// `Λ̂_α = Σ_j |Σ_r (Â⁻¹)_{αr} W_{rj}|` for each kept row `α` (in `rows` order, the rest 0), lane by
/// lane over the neighbours (`W` row-major with stride `stride`; padding lanes hold zeros and
/// add nothing). A NaN anywhere is kept.
#[inline(always)]
pub(crate) fn amplification_rows<I: Isa, const M: usize>(
    inverse: &[[f64; M]; M],
    w: &[f64],
    stride: usize,
    rows: &[usize],
) -> [f64; M] {
    let mut acc = [I::V::ZERO; M];
    // The kept rows of Â⁻¹ broadcast once, not once per lane group.
    let mut coef = [[I::V::ZERO; M]; M];
    for (row, &a) in coef.iter_mut().zip(rows) {
        for (v, &x) in row.iter_mut().zip(&inverse[a]) {
            *v = I::V::splat(x);
        }
    }
    for c in (0..stride).step_by(LANES) {
        let mut wc = [I::V::ZERO; M];
        for (r, v) in wc.iter_mut().enumerate() {
            *v = I::V::load(&w[r * stride + c..]);
        }
        for (k, row) in coef.iter().enumerate().take(rows.len()) {
            let mut phi = I::V::ZERO;
            for (cf, wr) in row.iter().zip(&wc) {
                phi = I::fma(*cf, *wr, phi);
            }
            acc[k] = acc[k] + phi.abs();
        }
    }
    std::array::from_fn(|k| if k < rows.len() { acc[k].sum() } else { 0.0 })
}

/// The fit at the data of one field (docs/method.md §12), in the scaled units of the solve.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Fit {
    /// `Σ_j |G_{0j}| r_j²` of the order-`k` residuals `r_j = f_j − Σ_α ĉ_α y_j^α/α!`.
    pub high: f64,
    /// The same for the order-`(k−1)` solution `ĉ'` (its first `m1` unknowns).
    pub low: f64,
    /// `Σ_j |G_{0j}|`.
    pub weight: f64,
    /// `max_j |r_j|` of the order-`k` residuals.
    pub max_high: f64,
    /// `max_j |f_j|`.
    pub max_f: f64,
}

impl Fit {
    /// The ratio of the weighted RMS residuals of the two orders, each floored at `floor` (the
    /// rounding level of a fit), or NaN if either is not finite.
    pub(crate) fn ratio(&self, floor: f64) -> f64 {
        let rms = |s: f64| if self.weight > 0.0 { (s / self.weight).sqrt() } else { 0.0 };
        rms(self.high).max(floor) / rms(self.low).max(floor)
    }
}

/// The fit of `field` at the neighbours of `seen` for the order-`k` solution `c` and the
/// order-`(k−1)` one `low` (its first `m1` entries): one sweep, `M + m1` multiply-adds per
/// neighbour.
#[inline(always)]
pub(crate) fn fit<I: Isa, const D: usize, const G: usize, const M: usize, S: Source<D, G>>(
    seen: &S,
    field: usize,
    indices: &[[u8; 3]; M],
    c: &[f64; M],
    low: &[f64; M],
    m1: usize,
) -> Fit {
    // y^α/α! = (Π y_i^{α_i}) / α!: the factorials go into the coefficients.
    let fact = indices.map(|e| e.iter().map(|&p| (1..=u32::from(p)).product::<u32>() as f64).product::<f64>());
    let ch: [f64; M] = std::array::from_fn(|a| c[a] / fact[a]);
    let cl: [f64; M] = std::array::from_fn(|a| if a < m1 { low[a] / fact[a] } else { 0.0 });
    let (mut high, mut lo, mut weight, mut max_high, mut max_f) = (I::V::ZERO, I::V::ZERO, I::V::ZERO, I::V::ZERO, I::V::ZERO);
    for at in (0..seen.padded()).step_by(LANES) {
        let (y, g) = seen.load::<I>(at);
        let f = seen.field::<I>(field, at);
        let mut rh = f;
        let mut rl = f;
        for (a, e) in indices.iter().enumerate() {
            let mut mono = I::V::splat(1.0);
            for (i, &p) in e.iter().enumerate().take(D) {
                for _ in 0..p {
                    mono = mono * y[i];
                }
            }
            rh = I::fma(I::V::splat(-ch[a]), mono, rh);
            if a < m1 {
                rl = I::fma(I::V::splat(-cl[a]), mono, rl);
            }
        }
        let w = g[0].abs();
        high = I::fma(w * rh, rh, high);
        lo = I::fma(w * rl, rl, lo);
        weight = weight + w;
        // Padding lanes (G = 0) have r = −ĉ_0: not a neighbour's residual.
        let real = I::V::ZERO.select_lt(w, rh.abs(), I::V::ZERO);
        max_high = max_high.max(real);
        max_f = max_f.max(I::V::ZERO.select_lt(w, f.abs(), I::V::ZERO));
    }
    let most = |v: I::V| v.to_array().iter().fold(0.0f64, |m, &x| if x.is_nan() || m.is_nan() { f64::NAN } else { m.max(x) });
    Fit {
        high: high.sum(),
        low: lo.sum(),
        weight: weight.sum(),
        max_high: most(max_high),
        max_f: most(max_f),
    }
}
