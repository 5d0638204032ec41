//! The polynomial-weighted Gauss transform: for targets `t` and weight vectors `w`,
//!
//! ```text
//! S^w_γ(t) = Σ_s w_s e^{−|x_s − t|²/h²} ((x_s − t)/h)^γ,      |γ| ≤ g_w,
//! ```
//!
//! by truncated Taylor expansions about cluster centres (the improved fast Gauss transform,
//! Yang, Duraiswami, Gumerov and Davis, 2003). With `Δs = (x_s − c)/h`, `Δt = (t − c)/h`,
//!
//! ```text
//! e^{−|Δs−Δt|²} = e^{−|Δs|²} e^{−|Δt|²} Σ_α (2^{|α|}/α!) Δt^α Δs^α,
//! (Δs − Δt)^γ  = Σ_{δ ≤ γ} C(γ, δ) Δs^δ (−Δt)^{γ−δ},
//! ```
//!
//! so each cluster keeps the moments `M_β = Σ_s w_s e^{−|Δs|²} Δs^β` (`|β| < p + g`), and a
//! target sums, over the clusters within their cut-off,
//! `e^{−|Δt|²} Σ_δ C(γ,δ) (−Δt)^{γ−δ} U_δ` with `U_δ = Σ_{|α|<p} (2^{|α|}/α!) Δt^α M_{α+δ}`.
//! The error bound and the choice of `p`, of the cut-off and of the cluster radius are in
//! [`super::bound`].

use super::bound::Plan;
use super::cluster::{self, Clusters};
use crate::error::Error;
use crate::multi_index::{self, MultiIndex};
use crate::simd::{self, Isa, Level, Levels, WithIsa};
use rayon::prelude::*;

/// [`GaussTransform::evaluate`] at a level: with AVX2 and FMA (also on AVX-512 processors) the
/// dot products of the expansion run four lanes wide with fused multiply-adds; elsewhere
/// `mul_add` would be a slow library call, so the portable level multiplies and adds.
struct Evaluate<'a> {
    transform: &'a GaussTransform,
    target: &'a [f64; 3],
    out: &'a mut [f64],
    scratch: &'a mut Scratch,
}

impl WithIsa for Evaluate<'_> {
    type Output = usize;
    const LEVELS: Levels = Levels::AVX2_OR_PORTABLE;

    #[inline(always)]
    fn with<S: Isa>(self, _isa: S) -> usize {
        let Evaluate {
            transform,
            target,
            out,
            scratch,
        } = self;
        if S::LEVEL == Level::Portable {
            transform.evaluate_any::<false>(target, out, scratch)
        } else {
            transform.evaluate_any::<true>(target, out, scratch)
        }
    }
}

/// [`GaussTransform::evaluate_batch`] at a level, as [`Evaluate`].
struct EvaluateBatch<'a> {
    transform: &'a GaussTransform,
    targets: &'a [[f64; 3]],
    out: &'a mut [f64],
    seen: &'a mut [usize],
    scratch: &'a mut BatchScratch,
}

impl WithIsa for EvaluateBatch<'_> {
    type Output = ();
    const LEVELS: Levels = Levels::AVX2_OR_PORTABLE;

    #[inline(always)]
    fn with<S: Isa>(self, _isa: S) {
        let EvaluateBatch {
            transform,
            targets,
            out,
            seen,
            scratch,
        } = self;
        if S::LEVEL == Level::Portable {
            transform.evaluate_batch_any::<false>(targets, out, seen, scratch)
        } else {
            transform.evaluate_batch_any::<true>(targets, out, seen, scratch)
        }
    }
}

/// Position of `β` in the graded order of docs/method.md §6 (by degree, then the exponent of x
/// largest first, then of y).
pub(crate) fn graded_index(dim: usize, b: MultiIndex) -> usize {
    let [x, y, z] = b.0.map(usize::from);
    match dim {
        1 => x,
        2 => {
            let m = x + y;
            m * (m + 1) / 2 + (m - x)
        }
        _ => {
            let m = x + y + z;
            // Degree blocks before m, then the sub-blocks with a larger exponent of x.
            let before = m * (m + 1) * (m + 2) / 6;
            let larger_x: usize = (x + 1..=m).map(|a| m - a + 1).sum();
            before + larger_x + (m - x - y)
        }
    }
}

/// `(x − c)/h` over the first `dim` axes (zero beyond) and its squared length: a point's offset
/// from a cluster centre in units of `h`, the offset taken first so that it keeps full accuracy.
#[inline(always)]
fn scaled(x: &[f64; 3], centre: &[f64; 3], h: f64, dim: usize) -> ([f64; 3], f64) {
    let d: [f64; 3] = std::array::from_fn(|i| if i < dim { (x[i] - centre[i]) / h } else { 0.0 });
    (d, d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
}

/// Index tables shared by every cluster and target of one transform.
struct Tables {
    /// `parent[i] = (index of β − e_axis, axis)` for monomial `i > 0`.
    parent: Vec<(u32, u8)>,
    /// `2^{|α|}/α!` per monomial.
    coefficient: Vec<f64>,
    /// Per weight vector, per `δ` (`|δ| ≤ g_w`): runs `(α start, β start, length)` over which
    /// `α ↦ α + δ` is contiguous, in α order.
    runs: Vec<Vec<Vec<(u32, u32, u32)>>>,
    /// Per weight vector, per `γ`: `(δ, γ − δ, C(γ,δ) (−1)^{|γ−δ|})`.
    binomial: Vec<Vec<Vec<(u32, u32, f64)>>>,
}

fn binomial(n: u8, k: u8) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * f64::from(n - i) / f64::from(i + 1))
}

impl Tables {
    fn new(dim: usize, max_order: u32, degrees: &[u32]) -> Tables {
        let top = max_order + degrees.iter().copied().max().unwrap_or(0);
        let all = multi_index::up_to(dim, top);
        let mut parent = vec![(0, 0)];
        let mut coefficient = vec![1.0];
        for b in &all[1..] {
            let axis = (0..dim).find(|&i| b.0[i] > 0).expect("not the zero index");
            let mut p = *b;
            p.0[axis] -= 1;
            let pi = graded_index(dim, p);
            parent.push((pi as u32, axis as u8));
            coefficient.push(coefficient[pi] * 2.0 / f64::from(b.0[axis]));
        }
        let n_alpha = multi_index::count(dim, max_order - 1);
        let mut runs = Vec::new();
        let mut binom = Vec::new();
        for &g in degrees {
            let deltas = multi_index::up_to(dim, g);
            let per_delta = deltas
                .iter()
                .map(|d| {
                    let mut out: Vec<(u32, u32, u32)> = Vec::new();
                    for (ai, a) in all[..n_alpha].iter().enumerate() {
                        let sum = MultiIndex(std::array::from_fn(|i| a.0[i] + d.0[i]));
                        let bi = graded_index(dim, sum) as u32;
                        match out.last_mut() {
                            Some(last) if last.0 + last.2 == ai as u32 && last.1 + last.2 == bi => last.2 += 1,
                            _ => out.push((ai as u32, bi, 1)),
                        }
                    }
                    out
                })
                .collect();
            runs.push(per_delta);
            let per_gamma = deltas
                .iter()
                .map(|gm| {
                    deltas
                        .iter()
                        .enumerate()
                        .filter(|(_, d)| (0..3).all(|i| d.0[i] <= gm.0[i]))
                        .map(|(di, d)| {
                            let e = MultiIndex(std::array::from_fn(|i| gm.0[i] - d.0[i]));
                            let c: f64 = (0..3).map(|i| binomial(gm.0[i], d.0[i])).product();
                            let sign = if e.degree().is_multiple_of(2) { 1.0 } else { -1.0 };
                            (di as u32, graded_index(dim, e) as u32, sign * c)
                        })
                        .collect()
                })
                .collect();
            binom.push(per_gamma);
        }
        Tables {
            parent,
            coefficient,
            runs,
            binomial: binom,
        }
    }

    /// `mono[i] = y^{β_i}` for the first `n` monomials.
    #[inline]
    fn monomials(&self, y: &[f64; 3], n: usize, mono: &mut Vec<f64>) {
        mono.clear();
        mono.push(1.0);
        for &(p, axis) in &self.parent[1..n] {
            let v = mono[p as usize] * y[axis as usize];
            mono.push(v);
        }
    }
}

/// Reusable per-thread buffers of [`GaussTransform::evaluate`].
#[derive(Default)]
pub struct Scratch {
    ranges: Vec<(u32, u32)>,
    mono: Vec<f64>,
    v: Vec<f64>,
    u: Vec<f64>,
}

/// The transform of one set of sources and weight vectors, ready to evaluate at any target.
pub struct GaussTransform {
    dim: usize,
    h: f64,
    plan: Plan,
    clusters: Clusters,
    /// Per cluster: its radius level in the plan.
    level: Vec<u8>,
    /// Per cluster: where its moments start in `moments`.
    offset: Vec<usize>,
    moments: Vec<f64>,
    degrees: Vec<u32>,
    tables: Tables,
}

impl GaussTransform {
    /// The transform of sources `points` (the first `dim` coordinates are used) with weight
    /// vectors `weights[w] = (w_s per source, g_w)`, for Gaussians of width `h`, every moment
    /// within `tolerance · Σ_s |w_s|` of the direct sum (plus rounding, [`Plan::rounding_floor`]).
    pub fn new(
        dim: usize,
        points: &[[f64; 3]],
        h: f64,
        tolerance: f64,
        weights: &[(&[f64], u32)],
    ) -> Result<GaussTransform, Error> {
        super::check_tolerance(tolerance)?;
        if !(h.is_finite() && h > 0.0) {
            return Err(Error::BadSmoothingLength { value: h });
        }
        if points.is_empty() {
            return Err(Error::EmptyParticleSet);
        }
        if !(1..=3).contains(&dim) {
            return Err(Error::Dimension { dim });
        }
        for (w, _) in weights {
            if w.len() != points.len() {
                return Err(Error::Length {
                    what: "a weight vector of the Gauss transform".into(),
                    found: w.len(),
                    expected: points.len(),
                });
            }
        }
        let degrees: Vec<u32> = weights.iter().map(|w| w.1).collect();
        let degree = degrees.iter().copied().max().unwrap_or(0);
        let plan = Plan::new(tolerance, dim, degree).map_err(|why| Error::FastGaussOrder {
            order: degree,
            tolerance,
            why,
        })?;
        let clusters = cluster::k_centre(points, dim, h, plan.cluster_radius);
        let tables = Tables::new(dim, plan.max_order(), &degrees);
        let level: Vec<u8> = clusters.radius.iter().map(|&r| plan.level_of(r) as u8).collect();
        let sizes: Vec<usize> = level
            .iter()
            .map(|&l| {
                let p = plan.levels[l as usize].order;
                degrees.iter().map(|&g| multi_index::count(dim, p - 1 + g)).sum()
            })
            .collect();
        let mut offset = Vec::with_capacity(sizes.len() + 1);
        offset.push(0);
        for s in &sizes {
            offset.push(offset.last().unwrap() + s);
        }
        let per_cluster: Vec<Vec<f64>> = (0..clusters.centre.len())
            .into_par_iter()
            .map_init(Vec::new, |mono, c| {
                let p = plan.levels[level[c] as usize].order;
                let mut out = vec![0.0; sizes[c]];
                let centre = clusters.centre[c];
                let top = multi_index::count(dim, p - 1 + degree);
                for &j in &clusters.members[clusters.start[c]..clusters.start[c + 1]] {
                    let x = points[j as usize];
                    let (ds, b2) = scaled(&x, &centre, h, dim);
                    let e = (-b2).exp();
                    tables.monomials(&ds, top, mono);
                    let mut at = 0;
                    for (w, g) in weights {
                        let n = multi_index::count(dim, p - 1 + g);
                        let q = w[j as usize] * e;
                        for (o, m) in out[at..at + n].iter_mut().zip(mono.iter()) {
                            *o += q * m;
                        }
                        at += n;
                    }
                }
                out
            })
            .collect();
        let moments = per_cluster.concat();
        Ok(GaussTransform {
            dim,
            h,
            plan,
            clusters,
            level,
            offset,
            moments,
            degrees,
            tables,
        })
    }

    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// The coarse grid cell of a point: targets with the same cell are near the same clusters.
    pub fn cell_of(&self, x: &[f64; 3]) -> [i64; 3] {
        self.clusters.grid.cell_of(x)
    }

    /// Number of clusters.
    pub fn clusters(&self) -> usize {
        self.clusters.centre.len()
    }

    /// Moments per target: `Σ_w C(g_w + d, d)`, weight vector by weight vector, each in the order
    /// of docs/method.md §6.
    pub fn moment_count(&self) -> usize {
        self.degrees.iter().map(|&g| multi_index::count(self.dim, g)).sum()
    }

    /// Every moment at `target` into `out` ([`GaussTransform::moment_count`] of them); returns the
    /// number of sources in the clusters used (those within their cluster's cut-off).
    pub fn evaluate(&self, target: &[f64; 3], out: &mut [f64], scratch: &mut Scratch) -> usize {
        simd::dispatch(Evaluate {
            transform: self,
            target,
            out,
            scratch,
        })
    }

    /// The evaluation; `FMA`: the dot products fuse their multiply-adds (only where the
    /// processor has FMA: elsewhere `mul_add` is a slow library call).
    #[inline(always)]
    fn evaluate_any<const FMA: bool>(&self, target: &[f64; 3], out: &mut [f64], scratch: &mut Scratch) -> usize {
        let dim = self.dim;
        out.fill(0.0);
        let mut seen = 0;
        let reach = self.plan.max_cutoff() * self.h;
        let Scratch { ranges, mono, v, u } = scratch;
        self.clusters.grid.around(target, reach, ranges);
        for &(first, last) in ranges.iter() {
            for c in first as usize..last as usize {
                let level = &self.plan.levels[self.level[c] as usize];
                let centre = self.clusters.centre[c];
                let (dt, a2) = scaled(target, &centre, self.h, dim);
                if a2 > level.cutoff * level.cutoff {
                    continue;
                }
                seen += self.clusters.start[c + 1] - self.clusters.start[c];
                self.add_cluster::<FMA>(c, &dt, a2, level.order_at(a2), out, mono, v, u);
            }
        }
        seen
    }

    /// Adds cluster `c`'s expansion, truncated below degree `p`, to the moments `out` of a target
    /// at `dt` (squared length `a2`) from its centre.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn add_cluster<const FMA: bool>(
        &self,
        c: usize,
        dt: &[f64; 3],
        a2: f64,
        p: u32,
        out: &mut [f64],
        mono: &mut Vec<f64>,
        v: &mut Vec<f64>,
        u: &mut Vec<f64>,
    ) {
        let dim = self.dim;
        let g_max = self.degrees.iter().copied().max().unwrap_or(0);
        let e = (-a2).exp();
        // The moments are kept for the level's order; this target's distance needs `p`.
        let stored = self.plan.levels[self.level[c] as usize].order;
        let n_alpha = multi_index::count(dim, p - 1);
        let n_mono = n_alpha.max(multi_index::count(dim, g_max));
        self.tables.monomials(dt, n_mono, mono);
        v.clear();
        v.extend(mono[..n_alpha].iter().zip(&self.tables.coefficient).map(|(m, c)| m * c));
        let mut at_m = self.offset[c];
        let mut at_out = 0;
        for (w, &g) in self.degrees.iter().enumerate() {
            let m = &self.moments[at_m..at_m + multi_index::count(dim, stored - 1 + g)];
            u.clear();
            for runs in &self.tables.runs[w] {
                let mut sum = 0.0;
                for &(a, b, len) in runs {
                    let (a, b) = (a as usize, b as usize);
                    if a >= n_alpha {
                        break;
                    }
                    let len = (len as usize).min(n_alpha - a);
                    sum += dot::<FMA>(&v[a..a + len], &m[b..b + len]);
                }
                u.push(sum);
            }
            let n_gamma = multi_index::count(dim, g);
            for (o, terms) in out[at_out..at_out + n_gamma].iter_mut().zip(&self.tables.binomial[w]) {
                let s: f64 = terms
                    .iter()
                    .map(|&(d, eps, coef)| coef * mono[eps as usize] * u[d as usize])
                    .sum();
                *o += e * s;
            }
            at_m += m.len();
            at_out += n_gamma;
        }
    }
}

/// Below this many targets of a batch near a cluster, they take the cluster one by one (dot
/// products over the moments) rather than through a matrix product, whose set-up (arranging the
/// moments as `B`) would cost more than it saves.
const FEW: usize = 8;

/// Reusable per-thread buffers of [`GaussTransform::evaluate_batch`].
#[derive(Default)]
pub struct BatchScratch {
    ranges: Vec<(u32, u32)>,
    mono: Vec<f64>,
    /// The targets of the batch within the current cluster's cut-off: `(target, Δt, |Δt|²)`.
    near: Vec<(usize, [f64; 3], f64)>,
    /// Their monomials up to degree `g` (row-major, one row per near target).
    low: Vec<f64>,
    /// `V` (near × N_α, column-major), `B` (N_α × columns, column-major), `C = V B`.
    v: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    /// Terms and `U_δ` of one target, for clusters near fewer than [`FEW`] targets.
    few_v: Vec<f64>,
    few_u: Vec<f64>,
}

impl GaussTransform {
    /// [`GaussTransform::evaluate`] at many targets at once: `out[t * moment_count ..]` and
    /// `seen[t]` for target `t`. Per cluster, the targets of the batch within its cut-off form
    /// a matrix of their expansion terms `V`, the cluster's moments arranged as
    /// `B_{α,δ} = M_{α+δ}`, and one matrix product `V B` gives every `U_δ` of every target
    /// (nalgebra's, which runs matrixmultiply's packed kernels): the targets should be near one
    /// another (the backend sorts them by cell) so that they share clusters. Those targets use the
    /// cluster's full order; a cluster near fewer than eight targets of the batch serves them one by
    /// one as `evaluate` does, with the orders of their distance bins. The bound holds either way.
    pub fn evaluate_batch(
        &self,
        targets: &[[f64; 3]],
        out: &mut [f64],
        seen: &mut [usize],
        scratch: &mut BatchScratch,
    ) {
        simd::dispatch(EvaluateBatch {
            transform: self,
            targets,
            out,
            seen,
            scratch,
        })
    }

    #[inline(always)]
    fn evaluate_batch_any<const FMA: bool>(
        &self,
        targets: &[[f64; 3]],
        out: &mut [f64],
        seen: &mut [usize],
        scratch: &mut BatchScratch,
    ) {
        let dim = self.dim;
        let width = self.moment_count();
        out.fill(0.0);
        seen.fill(0);
        if targets.is_empty() {
            return;
        }
        let g_max = self.degrees.iter().copied().max().unwrap_or(0);
        let n_low = multi_index::count(dim, g_max);
        let columns: usize = self.degrees.iter().map(|&g| multi_index::count(dim, g)).sum();
        // The box around every target of the batch.
        let mut lo = targets[0];
        let mut hi = targets[0];
        for t in targets {
            for i in 0..dim {
                lo[i] = lo[i].min(t[i]);
                hi[i] = hi[i].max(t[i]);
            }
        }
        let mid: [f64; 3] = std::array::from_fn(|i| 0.5 * (lo[i] + hi[i]));
        let half = (0..dim).map(|i| 0.5 * (hi[i] - lo[i])).fold(0.0, f64::max);
        let reach = self.plan.max_cutoff() * self.h + half;
        let BatchScratch {
            ranges,
            mono,
            near,
            low,
            v,
            b,
            c,
            few_v,
            few_u,
        } = scratch;
        self.clusters.grid.around(&mid, reach, ranges);
        for &(first, last) in ranges.iter() {
            for cl in first as usize..last as usize {
                let level = &self.plan.levels[self.level[cl] as usize];
                let centre = self.clusters.centre[cl];
                let p = level.order;
                let n_alpha = multi_index::count(dim, p - 1);
                let n_mono = n_alpha.max(n_low);
                near.clear();
                low.clear();
                for (t, x) in targets.iter().enumerate() {
                    let (dt, a2) = scaled(x, &centre, self.h, dim);
                    if a2 <= level.cutoff * level.cutoff {
                        near.push((t, dt, a2));
                    }
                }
                let m = near.len();
                if m == 0 {
                    continue;
                }
                let members = self.clusters.start[cl + 1] - self.clusters.start[cl];
                if m < FEW {
                    for &(t, dt, a2) in near.iter() {
                        seen[t] += members;
                        let o = &mut out[t * width..(t + 1) * width];
                        self.add_cluster::<FMA>(cl, &dt, a2, level.order_at(a2), o, mono, few_v, few_u);
                    }
                    continue;
                }
                // V, column-major (m × N_α): target `row`'s term α at `row + α m`.
                v.clear();
                v.resize(m * n_alpha, 0.0);
                for (row, &(t, dt, _)) in near.iter().enumerate() {
                    seen[t] += members;
                    self.tables.monomials(&dt, n_mono, mono);
                    low.extend_from_slice(&mono[..n_low]);
                    for (alpha, (mv, cv)) in mono[..n_alpha].iter().zip(&self.tables.coefficient).enumerate() {
                        v[row + alpha * m] = mv * cv;
                    }
                }
                // B, column by column: for each weight vector and δ, M_{α+δ} over α.
                b.clear();
                let mut at_m = self.offset[cl];
                for (w, &g) in self.degrees.iter().enumerate() {
                    let moments = &self.moments[at_m..at_m + multi_index::count(dim, p - 1 + g)];
                    for runs in &self.tables.runs[w] {
                        for &(a, bs, len) in runs {
                            let (a, bs) = (a as usize, bs as usize);
                            if a >= n_alpha {
                                break;
                            }
                            let len = (len as usize).min(n_alpha - a);
                            b.extend_from_slice(&moments[bs..bs + len]);
                        }
                    }
                    at_m += moments.len();
                }
                let vm = nalgebra::DMatrixView::from_slice(v, m, n_alpha);
                let bm = nalgebra::DMatrixView::from_slice(b, n_alpha, columns);
                c.clear();
                c.resize(m * columns, 0.0);
                let mut cm = nalgebra::DMatrixViewMut::from_slice(c, m, columns);
                cm.gemm(1.0, &vm, &bm, 0.0);
                for (row, &(t, _, a2)) in near.iter().enumerate() {
                    let o = &mut out[t * width..(t + 1) * width];
                    let mono_t = &low[row * n_low..(row + 1) * n_low];
                    let e = (-a2).exp();
                    let mut at_out = 0;
                    let mut at_col = 0;
                    for (w, &g) in self.degrees.iter().enumerate() {
                        let n_gamma = multi_index::count(dim, g);
                        for (slot, terms) in o[at_out..at_out + n_gamma].iter_mut().zip(&self.tables.binomial[w]) {
                            let s: f64 = terms
                                .iter()
                                .map(|&(d, eps, coef)| coef * mono_t[eps as usize] * c[row + (at_col + d as usize) * m])
                                .sum();
                            *slot += e * s;
                        }
                        at_out += n_gamma;
                        at_col += n_gamma;
                    }
                }
            }
        }
    }
}

/// `Σ a_i b_i` with four partial sums (vectorisable; the order is fixed, so results do not
/// depend on the thread or the target).
#[inline(always)]
fn dot<const FMA: bool>(a: &[f64], b: &[f64]) -> f64 {
    let madd = |x: f64, y: f64, acc: f64| if FMA { x.mul_add(y, acc) } else { acc + x * y };
    let mut acc = [0.0; 4];
    let (ca, ra) = a.as_chunks::<4>();
    let (cb, rb) = b.as_chunks::<4>();
    for (x, y) in ca.iter().zip(cb) {
        for i in 0..4 {
            acc[i] = madd(x[i], y[i], acc[i]);
        }
    }
    let mut s = (acc[0] + acc[2]) + (acc[1] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        s = madd(*x, *y, s);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn graded_index_follows_up_to() {
        for dim in 1..=3 {
            for (i, b) in multi_index::up_to(dim, 12).into_iter().enumerate() {
                assert_eq!(graded_index(dim, b), i, "{dim}-D {b:?}");
            }
        }
    }
}
