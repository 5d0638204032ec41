//! The fused pipeline for one fixed smoothing length, the common case: particles sorted into a
//! cell list, targets grouped by cell, and for each group one contiguous buffer of candidate
//! neighbours shared by all its targets. Each target's offsets and kernel values are computed
//! lane by lane inside the generated accumulation loop, with candidates outside the support
//! weighted by zero, so no per-target neighbour list is ever built (METHOD.md §3–§4).

use crate::approximator::Approximator;
use crate::cells::SortedParticles;
use crate::evaluation::Evaluation;
use crate::fast::{as_rows, finish, gaussian_ratios, per_level};
use crate::generated::{self, Pair, Source};
use crate::kernel::{Kernel, KernelKind};
use crate::lanes::{Isa, LANES, Lanes};
use crate::status::Status;
use crate::system::{FieldScale, Outcome, SystemSpec};
use rayon::prelude::*;

/// The candidates of one group of targets: sorted positions, kernel weights `σ ΔΩ_j / h^d` and
/// field values (scaled per field by a power of two for the whole group), padded with
/// zero-weight lanes.
#[derive(Default)]
struct Candidates {
    runs: Vec<(usize, usize)>,
    pos: [Vec<f64>; 3],
    weight: Vec<f64>,
    fields: Vec<Vec<f64>>,
    scales: Vec<FieldScale>,
    padded: usize,
}

impl Candidates {
    fn fill(&mut self, ctx: &Context<'_>, dim: usize) {
        let sorted = ctx.sorted;
        let span = |&(lo, hi): &(usize, usize)| (sorted.start[lo] as usize, sorted.start[hi + 1] as usize);
        let n: usize = self.runs.iter().map(span).map(|(a, b)| b - a).sum();
        self.padded = n.div_ceil(LANES) * LANES;
        for i in 0..dim {
            self.pos[i].clear();
            for (a, b) in self.runs.iter().map(span) {
                self.pos[i].extend_from_slice(&sorted.pos[i][a..b]);
            }
            self.pos[i].resize(self.padded, 0.0);
        }
        self.weight.clear();
        for (a, b) in self.runs.iter().map(span) {
            self.weight.extend_from_slice(&ctx.weight[a..b]);
        }
        self.weight.resize(self.padded, 0.0);
        self.fields.resize_with(ctx.fields.len(), Vec::new);
        self.scales.clear();
        for ((dst, src), cell_max) in self.fields.iter_mut().zip(&ctx.fields).zip(&ctx.cell_max) {
            dst.clear();
            for (a, b) in self.runs.iter().map(span) {
                dst.extend_from_slice(&src[a..b]);
            }
            dst.resize(self.padded, 0.0);
            // The group's largest value, from the per-cell maxima (no serial pass over values).
            let max = self
                .runs
                .iter()
                .flat_map(|&(lo, hi)| &cell_max[lo..=hi])
                .fold(0.0f64, |m, &v| m.max(v));
            let s = FieldScale::for_max(max);
            if s.down != 1.0 {
                dst.iter_mut().for_each(|v| *v *= s.down);
            }
            self.scales.push(s);
        }
    }
}

/// One target's view of its group's candidates: offsets and radial values computed on the fly.
struct Around<'a> {
    c: &'a Candidates,
    x: [f64; 3],
    inv_h: f64,
    /// The support radius `R h`.
    radius: f64,
    kernel: &'a Kernel,
    /// Lane-wise count of the candidates inside the support, accumulated by `load` (so that no
    /// separate pass is needed; the few targets with too few neighbours are found afterwards).
    count: std::cell::Cell<[f64; LANES]>,
}

impl Around<'_> {
    /// The scaled offsets `y` of lanes `c..c + LANES`, `|y|²`, and `|x_j − x|` in the user's
    /// units (the support test uses the same arithmetic as the k-d tree path's gather, so both
    /// paths see the same neighbours, even one exactly on the edge).
    #[inline(always)]
    fn offsets<const D: usize, L: Lanes>(&self, c: usize) -> ([L; D], L, L) {
        let (mut r2, mut d2) = (L::ZERO, L::ZERO);
        let mut y = [L::ZERO; D];
        for (i, yi) in y.iter_mut().enumerate() {
            // x_j − x first, in full precision, then scaled (METHOD.md §4).
            let d = L::load(&self.c.pos[i][c..]) - self.x[i];
            let v = d * self.inv_h;
            d2 = d2 + d * d;
            r2 = r2 + v * v;
            *yi = v;
        }
        (y, r2, d2.sqrt())
    }

    /// How many candidates `load` found strictly inside the support.
    fn inside(&self) -> usize {
        self.count.get().iter().sum::<f64>() as usize
    }
}

impl<const D: usize, const G: usize> Source<D, G> for Around<'_> {
    #[inline(always)]
    fn padded(&self) -> usize {
        self.c.padded
    }

    #[inline(always)]
    fn load<I: Isa>(&self, c: usize) -> ([I::V; D], [I::V; G]) {
        let (y, r2, dist) = self.offsets::<D, I::V>(c);
        let mut f = [I::V::ZERO; G];
        self.kernel.radial_lanes(r2, &mut f);
        let radius = I::V::splat(self.radius);
        let w = dist.select_lt(radius, I::V::load(&self.c.weight[c..]), I::V::ZERO);
        // Padding lanes have weight 0 and do not count.
        let real = w.select_lt(I::V::splat(f64::MIN_POSITIVE), I::V::ZERO, I::V::splat(1.0));
        let count = I::V::from_array(self.count.get()) + dist.select_lt(radius, real, I::V::ZERO);
        self.count.set(count.to_array());
        for v in f.iter_mut() {
            *v = *v * w;
        }
        (y, f)
    }

    #[inline(always)]
    fn field<I: Isa>(&self, f: usize, c: usize) -> I::V {
        I::V::load(&self.c.fields[f][c..])
    }
}

/// Shared read-only inputs of one evaluation.
struct Context<'a> {
    spec: &'a SystemSpec,
    sorted: &'a SortedParticles,
    h: f64,
    /// The targets in group order (`grouped[i]` is the original index of target `i`).
    targets: Vec<[f64; 3]>,
    grouped: Vec<u32>,
    weight: Vec<f64>,
    /// Field values in sorted particle order, and their maxima per cell.
    fields: Vec<Vec<f64>>,
    cell_max: Vec<Vec<f64>>,
}

/// Per-worker scratch.
#[derive(Default)]
struct Scratch {
    candidates: Candidates,
    b: Vec<f64>,
    t: Vec<[f64; LANES]>,
}

/// What one target produced.
struct Row {
    target: u32,
    outcome: Outcome,
    inside: u32,
}

struct GroupJob<'a> {
    ctx: &'a Context<'a>,
    cell: [usize; 3],
    /// The group's targets: positions `range.0..range.1` of the grouped order.
    range: (usize, usize),
    members: &'a [u32],
    scratch: &'a mut Scratch,
    rows: &'a mut Vec<Row>,
    values: &'a mut Vec<f64>,
}

#[inline(always)]
fn run_group<const D: usize, const G: usize, const M: usize, P: Pair<D, G, M>, I: Isa>(job: GroupJob<'_>) {
    let GroupJob {
        ctx,
        cell,
        range,
        members,
        scratch,
        rows,
        values,
    } = job;
    let spec = ctx.spec;
    let nf = ctx.fields.len();
    let width = nf * spec.rows.len();
    let cand = &mut scratch.candidates;
    ctx.sorted.runs(cell, &mut cand.runs);
    cand.fill(ctx, D);
    scratch.b.resize(nf * M, 0.0);
    let proportional = spec.kernel.kind() == KernelKind::Gaussian;
    scratch.t.resize(
        nf * if proportional { P::T_PROPORTIONAL } else { P::T_GENERAL },
        [0.0; LANES],
    );
    for (&t, x) in members.iter().zip(&ctx.targets[range.0..range.1]) {
        let around = Around {
            c: cand,
            x: *x,
            inv_h: 1.0 / ctx.h,
            radius: spec.kernel.support_radius() * ctx.h,
            kernel: &spec.kernel,
            count: std::cell::Cell::new([0.0; LANES]),
        };
        let start = values.len();
        values.resize(start + width, 0.0);
        let mut a = [[0.0; M]; M];
        let b: &mut [[f64; M]] = as_rows(&mut scratch.b);
        if proportional {
            P::assemble_proportional::<I, Around<'_>>(&around, &gaussian_ratios::<G>(), &mut a, b, &mut scratch.t);
        } else {
            P::assemble_general::<I, Around<'_>>(&around, &mut a, b, &mut scratch.t);
        }
        let inside = around.inside();
        let outcome = if inside < M {
            Outcome::failed(Status::TooFewNeighbors, 0.0)
        } else {
            finish::<D, G, M, P, I>(&a, b, &cand.scales, spec, ctx.h, &mut values[start..])
        };
        if !outcome.status.is_ok() {
            values[start..].fill(0.0);
        }
        rows.push(Row {
            target: t,
            outcome,
            inside: inside as u32,
        });
    }
}

per_level!(GroupJob, run_group, group_avx512, group_avx2, group_baseline, ());

/// Evaluates on the fused pipeline, or returns `None` when it does not apply (no generated code
/// for the pair, or a grid that would be too sparse).
pub(crate) fn evaluate(
    approx: &Approximator<'_>,
    h: f64,
    targets: &[[f64; 3]],
    fields: &[&[f64]],
    progress: &(dyn Fn(usize) + Sync),
) -> Option<Evaluation> {
    let spec = approx.spec();
    let particles = approx.particles();
    let dim = particles.dim();
    if !spec.uses_generated_code() {
        return None;
    }
    let sorted = SortedParticles::build(particles, spec.kernel.support_radius() * h)?;
    let sigma_over_hd = spec.kernel.normalisation() / h.powi(dim as i32);
    // Group the targets by cell (counting sort).
    let grid = &sorted.grid;
    let cell_of: Vec<usize> = targets.iter().map(|x| grid.linear(grid.cell_of(x))).collect();
    let mut start = vec![0usize; grid.cells() + 1];
    for &c in &cell_of {
        start[c + 1] += 1;
    }
    for c in 0..grid.cells() {
        start[c + 1] += start[c];
    }
    let mut next = start.clone();
    let mut grouped = vec![0u32; targets.len()];
    for (t, &c) in cell_of.iter().enumerate() {
        grouped[next[c]] = t as u32;
        next[c] += 1;
    }
    let groups: Vec<(usize, usize)> = (0..grid.cells())
        .filter(|&c| start[c + 1] > start[c])
        .map(|c| (start[c], start[c + 1]))
        .collect();
    let sorted_fields: Vec<Vec<f64>> = fields
        .iter()
        .map(|f| sorted.order.iter().map(|&j| f[j as usize]).collect())
        .collect();
    let ctx = Context {
        spec,
        h,
        targets: grouped.iter().map(|&t| targets[t as usize]).collect(),
        weight: sorted.volume.iter().map(|v| v * sigma_over_hd).collect(),
        cell_max: sorted_fields.iter().map(|f| sorted.cell_max(f)).collect(),
        fields: sorted_fields,
        grouped,
        sorted: &sorted,
    };
    let counts = grid.counts;
    let unlinear = |mut c: usize| {
        let x = c % counts[0];
        c /= counts[0];
        [x, c % counts[1], c / counts[1]]
    };
    let width = fields.len() * spec.rows.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let parts: Vec<(Vec<Row>, Vec<f64>)> = groups
        .par_chunks(64)
        .map_init(Scratch::default, |scratch, chunk| {
            let (mut rows, mut values) = (Vec::new(), Vec::new());
            for &(a, b) in chunk {
                let members = &ctx.grouped[a..b];
                let cell = unlinear(cell_of[members[0] as usize]);
                let job = GroupJob {
                    ctx: &ctx,
                    cell,
                    range: (a, b),
                    members,
                    scratch,
                    rows: &mut rows,
                    values: &mut values,
                };
                generated::dispatch(dim, spec.order, job).expect("generated pair");
            }
            let n = rows.len();
            progress(done.fetch_add(n, std::sync::atomic::Ordering::Relaxed) + n);
            (rows, values)
        })
        .collect();
    let n = targets.len();
    let mut eval = Evaluation {
        derivatives: spec.kept(),
        n_fields: fields.len(),
        values: vec![0.0; n * width],
        outcomes: vec![
            Outcome {
                status: Status::Ok,
                rcond: None
            };
            n
        ],
        scales: vec![h; n],
        neighbours: vec![0; n],
        order: spec.order,
        order_used: None,
    };
    for (rows, values) in parts {
        for (i, row) in rows.iter().enumerate() {
            let t = row.target as usize;
            eval.outcomes[t] = row.outcome;
            eval.neighbours[t] = row.inside;
            eval.values[t * width..(t + 1) * width].copy_from_slice(&values[i * width..(i + 1) * width]);
        }
    }
    Some(eval)
}
