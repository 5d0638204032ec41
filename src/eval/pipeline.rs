//! The fused pipeline for one fixed smoothing length, the common case: particles sorted into a
//! cell list, targets grouped by cell, and for each group one contiguous buffer of candidate
//! neighbours shared by all its targets. Each target first compacts the candidates strictly
//! inside its support into one reused buffer (a vector pass with compress-stores), and its
//! offsets and kernel values are then computed lane by lane inside the generated accumulation
//! loop over those only (docs/method.md §3–§4). In a
//! periodic box each candidate also carries the periods `σ` its offset loses (`cells.rs`), and
//! the offset is `(x_j − x) − σ`, the nearest image (§11).

use crate::eval::evaluation::Evaluation;
use crate::eval::problem::Problem;
use crate::kernel::Kernel;
use crate::search::cells::{Grid, SortedParticles};
use crate::search::counting::{self, Buckets};
use crate::simd::{Isa, LANES, Lanes};
use crate::solve::fast::{Extra, as_rows, finish, gaussian_ratios, per_level};
use crate::solve::generated::{self, Pair, Source};
use crate::solve::post::{Recorder, Seen};
use crate::solve::system::{FieldScale, Outcome, SystemSpec};
use crate::status::Status;
use rayon::prelude::*;

/// The candidates of one group of targets: sorted positions, kernel weights `σ ΔΩ_j / h^d` and
/// field values (scaled per field by a power of two for the whole group), padded with
/// zero-weight lanes.
#[derive(Default)]
struct Candidates {
    runs: Vec<(usize, usize)>,
    /// Each run's periods `σ` (docs/method.md §11), and per candidate, in a periodic box only.
    run_shifts: Vec<[f64; 3]>,
    shift: Option<[Vec<f64>; 3]>,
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
        if sorted.grid.is_periodic() {
            let shift = self.shift.get_or_insert_with(Default::default);
            for (i, dst) in shift.iter_mut().enumerate().take(dim) {
                dst.clear();
                for (run, sigma) in self.runs.iter().zip(&self.run_shifts) {
                    let (a, b) = span(run);
                    dst.resize(dst.len() + (b - a), sigma[i]);
                }
                dst.resize(self.padded, 0.0);
            }
        } else {
            self.shift = None;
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

/// The smallest `t` with `√t ≥ radius`. Square roots are correctly rounded and monotonic, so
/// `d² < t` exactly when `√(d²) < radius`: the same support test as the k-d tree path's gather
/// (so both paths see the same neighbours, even one exactly on the edge), without a square root.
fn squared_limit(radius: f64) -> f64 {
    let mut t = radius * radius;
    while t > 0.0 && t.next_down().sqrt() >= radius {
        t = t.next_down();
    }
    while t.sqrt() < radius {
        t = t.next_up();
    }
    t
}

/// One target's neighbours: the candidates of its group strictly inside its support (and of
/// positive weight), compacted in candidate order and padded with zero-weight lanes at the
/// target itself. Compacting first (a few operations per candidate) spares the accumulation
/// loop and the passes after the solve the candidates outside the support: about half of them
/// in 2-D, seven in ten in 3-D.
#[derive(Default)]
struct Inside {
    pos: [Vec<f64>; 3],
    /// The candidates' periods `σ`, in a periodic box only.
    shift: Option<[Vec<f64>; 3]>,
    weight: Vec<f64>,
    fields: Vec<Vec<f64>>,
    len: usize,
    padded: usize,
}

/// Grows `v` to at least `n` entries (never shrinks, so a reused buffer is not rewritten).
fn at_least(v: &mut Vec<f64>, n: usize) {
    if v.len() < n {
        v.resize(n, 0.0);
    }
}

impl Inside {
    /// Keeps the candidates with `|x_j − x|² < limit` ([`squared_limit`]) and weight at
    /// least `f64::MIN_POSITIVE` (padding has weight 0).
    #[inline(always)]
    fn gather<const D: usize, L: Lanes>(&mut self, c: &Candidates, x: &[f64; 3], limit: f64) {
        let room = c.padded + LANES;
        for p in &mut self.pos[..D] {
            at_least(p, room);
        }
        if c.shift.is_some() {
            for p in &mut self.shift.get_or_insert_with(Default::default)[..D] {
                at_least(p, room);
            }
        } else {
            self.shift = None;
        }
        at_least(&mut self.weight, room);
        self.fields.resize_with(c.fields.len(), Vec::new);
        for f in &mut self.fields {
            at_least(f, room);
        }
        let (limit, tiny) = (L::splat(limit), L::splat(f64::MIN_POSITIVE));
        let mut k = 0;
        for at in (0..c.padded).step_by(LANES) {
            let mut d2 = L::ZERO;
            let mut p = [L::ZERO; D];
            let mut s = [L::ZERO; D];
            for (i, pi) in p.iter_mut().enumerate() {
                *pi = L::load(&c.pos[i][at..]);
                // x_j − x in full precision, as the k-d tree path computes it (and its nearest
                // image, exactly, in a periodic box).
                let mut d = *pi - x[i];
                if let Some(shift) = &c.shift {
                    s[i] = L::load(&shift[i][at..]);
                    d = d - s[i];
                }
                d2 = d2 + d * d;
            }
            let w = L::load(&c.weight[at..]);
            // No test for an empty mask: it would be mispredicted often (runs end out of reach),
            // and compressing nothing writes nothing that counts.
            let keep = d2.lt_mask(limit) & !w.lt_mask(tiny);
            for (i, pi) in p.iter().enumerate() {
                pi.compress_store(keep, &mut self.pos[i][k..]);
            }
            if let Some(shift) = &mut self.shift {
                for (i, si) in s.iter().enumerate() {
                    si.compress_store(keep, &mut shift[i][k..]);
                }
            }
            w.compress_store(keep, &mut self.weight[k..]);
            for (dst, src) in self.fields.iter_mut().zip(&c.fields) {
                L::load(&src[at..]).compress_store(keep, &mut dst[k..]);
            }
            k += keep.count_ones() as usize;
        }
        self.len = k;
        self.padded = k.div_ceil(LANES) * LANES;
        for (p, &xi) in self.pos[..D].iter_mut().zip(x) {
            p[k..self.padded].fill(xi);
        }
        if let Some(shift) = &mut self.shift {
            for p in &mut shift[..D] {
                p[k..self.padded].fill(0.0);
            }
        }
        self.weight[k..self.padded].fill(0.0);
        for f in &mut self.fields {
            f[k..self.padded].fill(0.0);
        }
    }
}

/// One target's view of its compacted [`Inside`] neighbours, offsets and radial values
/// computed on the fly.
struct Around<'a> {
    near: &'a Inside,
    x: [f64; 3],
    inv_h: f64,
    kernel: &'a Kernel,
}

impl<const D: usize, const G: usize> Source<D, G> for Around<'_> {
    #[inline(always)]
    fn padded(&self) -> usize {
        self.near.padded
    }

    #[inline(always)]
    fn load<I: Isa>(&self, c: usize) -> ([I::V; D], [I::V; G]) {
        let near = self.near;
        let mut r2 = I::V::ZERO;
        let mut y = [I::V::ZERO; D];
        for (i, yi) in y.iter_mut().enumerate() {
            // x_j − x first, in full precision (its nearest image in a periodic box, §11), then
            // scaled (docs/method.md §4).
            let mut d = I::V::load(&near.pos[i][c..]) - self.x[i];
            if let Some(shift) = &near.shift {
                d = d - I::V::load(&shift[i][c..]);
            }
            let v = d * self.inv_h;
            r2 = r2 + v * v;
            *yi = v;
        }
        let mut f = [I::V::ZERO; G];
        self.kernel.radial_lanes(r2, &mut f);
        let w = I::V::load(&near.weight[c..]);
        for v in f.iter_mut() {
            *v = *v * w;
        }
        (y, f)
    }

    #[inline(always)]
    fn field<I: Isa>(&self, f: usize, c: usize) -> I::V {
        I::V::load(&self.near.fields[f][c..])
    }
}

/// Shared read-only inputs of one evaluation.
struct Context<'a> {
    spec: &'a SystemSpec,
    sorted: &'a SortedParticles,
    h: f64,
    /// The targets, in the caller's order (`grouped` lists them group by group).
    targets: &'a [[f64; 3]],
    grouped: Vec<u32>,
    weight: Vec<f64>,
    /// Field values in sorted particle order, and their maxima per cell.
    fields: Vec<Vec<f64>>,
    cell_max: Vec<Vec<f64>>,
    /// [`squared_limit`] of the support radius `R h`, the same for every target.
    limit: f64,
}

/// Per-worker scratch.
#[derive(Default)]
struct Scratch {
    candidates: Candidates,
    inside: Inside,
    b: Vec<f64>,
    t: Vec<[f64; LANES]>,
    /// One target's results before they are written out.
    row: Vec<f64>,
    /// Kernel-derivative rows and residuals of [`finish`] (amplification indicator, refinement).
    w: Vec<f64>,
    r: Vec<f64>,
    /// The neighbours as the assembly saw them, for the pass after the solve.
    seen: Seen,
    w_seen: Vec<f64>,
    low: Vec<f64>,
    /// One target's error estimate before it is written out.
    est: Vec<f64>,
}

/// The output arrays, shared by the workers, each of which writes the entries of its own
/// groups' targets only (through [`Output::write`]).
struct Output<'a> {
    values: *mut f64,
    estimates: *mut f64,
    outcomes: *mut Outcome,
    neighbours: *mut u32,
    width: usize,
    len: usize,
    _arrays: std::marker::PhantomData<&'a mut [f64]>,
}

// SAFETY: the pointers come from exclusive borrows held for `'a`, and the workers write disjoint
// entries (the contract of `write`), so sharing them between threads is sound.
unsafe impl Sync for Output<'_> {}

impl<'a> Output<'a> {
    fn new(
        (values, estimates): (&'a mut [f64], &'a mut [f64]),
        outcomes: &'a mut [Outcome],
        neighbours: &'a mut [u32],
        width: usize,
    ) -> Output<'a> {
        let len = outcomes.len();
        assert!(neighbours.len() == len && values.len() == len * width && estimates.len() == values.len());
        Output {
            values: values.as_mut_ptr(),
            estimates: estimates.as_mut_ptr(),
            outcomes: outcomes.as_mut_ptr(),
            neighbours: neighbours.as_mut_ptr(),
            width,
            len,
            _arrays: std::marker::PhantomData,
        }
    }

    /// Writes target `t`'s results.
    ///
    /// # Safety
    /// No two calls, from any threads, may pass the same `t`: every target belongs to exactly
    /// one group (`grouped` is a permutation of the targets), and each group is run once.
    unsafe fn write(&self, t: usize, (values, estimates): (&[f64], &[f64]), outcome: Outcome, neighbours: u32) {
        assert!(
            t < self.len && values.len() == self.width && estimates.len() == self.width,
            "target {t} of {}",
            self.len
        );
        // SAFETY: in bounds (checked above), and entry `t` is written by this call alone.
        unsafe {
            std::ptr::copy_nonoverlapping(values.as_ptr(), self.values.add(t * self.width), self.width);
            std::ptr::copy_nonoverlapping(estimates.as_ptr(), self.estimates.add(t * self.width), self.width);
            self.outcomes.add(t).write(outcome);
            self.neighbours.add(t).write(neighbours);
        }
    }
}

struct GroupJob<'a> {
    ctx: &'a Context<'a>,
    cell: [usize; 3],
    /// The group's targets (original indices).
    members: &'a [u32],
    scratch: &'a mut Scratch,
    out: &'a Output<'a>,
}

#[inline(always)]
fn run_group<const D: usize, const G: usize, const M: usize, P: Pair<D, G, M>, I: Isa>(job: GroupJob<'_>) {
    let GroupJob {
        ctx,
        cell,
        members,
        scratch,
        out,
    } = job;
    let spec = ctx.spec;
    let nf = ctx.fields.len();
    let width = nf * spec.rows.len();
    let cand = &mut scratch.candidates;
    ctx.sorted.runs(cell, &mut cand.runs, &mut cand.run_shifts);
    cand.fill(ctx, D);
    scratch.b.resize(nf * M, 0.0);
    let proportional = spec.kernel.kind().is_gaussian();
    scratch.t.resize(
        nf * if proportional { P::T_PROPORTIONAL } else { P::T_GENERAL },
        [0.0; LANES],
    );
    let limit = ctx.limit;
    for &t in members {
        let x = &ctx.targets[t as usize];
        let inv_h = 1.0 / ctx.h;
        // Compacting first spares every pass after it the candidates out of reach: the assembly,
        // the recording, Λ̂'s weight rows and the fit run over the neighbours only (about half
        // the candidate lanes in 2-D, 3 in 10 in 3-D: `cargo run --release -p ksph-studies
        // --example lanes`; −16 % instructions per 2-D target at k = 2 against screening in
        // the accumulation, docs/performance.md "Speed, round three").
        scratch.inside.gather::<D, I::V>(cand, x, limit);
        let around = Around {
            near: &scratch.inside,
            x: *x,
            inv_h,
            kernel: &spec.kernel,
        };
        scratch.row.resize(width, 0.0);
        scratch.est.resize(width, 0.0);
        let values = &mut scratch.row[..];
        let mut a = [[0.0; M]; M];
        let b: &mut [[f64; M]] = as_rows(&mut scratch.b);
        // The assembly's lanes are recorded as it reads them: the pass after the solve then
        // runs over the real neighbours without evaluating the kernel again.
        let recorder = Recorder::new::<D, G>(&around, &mut scratch.seen, nf);
        if proportional {
            P::assemble_proportional::<I, _>(&recorder, &gaussian_ratios::<G>(), &mut a, b, &mut scratch.t);
        } else {
            P::assemble_general::<I, _>(&recorder, &mut a, b, &mut scratch.t);
        }
        let seen = recorder.finish();
        let inside = around.near.len;
        let outcome = if inside < M {
            scratch.est.fill(f64::NAN);
            Outcome::failed(Status::TooFewNeighbours, 0.0)
        } else {
            let extra = Extra {
                w: &mut scratch.w,
                w_seen: &mut scratch.w_seen,
                r: &mut scratch.r,
                low: &mut scratch.low,
                est: &mut scratch.est,
            };
            let n_seen = inside;
            finish::<D, G, M, P, I, Around<'_>, Seen>(
                (&around, &*seen, n_seen),
                &a,
                b,
                &cand.scales,
                spec,
                ctx.h,
                values,
                extra,
            )
        };
        if !outcome.status.is_ok() {
            values.fill(0.0);
            scratch.est.fill(f64::NAN);
        }
        // SAFETY: `t` is one of this group's members, and no other group has it.
        unsafe { out.write(t as usize, (values, &scratch.est), outcome, inside as u32) };
    }
}

per_level!(GroupJob, run_group, group_avx512, group_avx2, group_baseline, ());

/// The targets grouped by cell.
#[derive(Debug, PartialEq, Eq)]
struct Groups {
    /// Each target's cell (linear index).
    cell_of: Vec<u32>,
    /// The targets, cell by cell in increasing order, in the caller's order within a cell.
    grouped: Vec<u32>,
    /// Each non-empty cell's targets, `grouped[a..b]`, in increasing cell order.
    ranges: Vec<(usize, usize)>,
}

impl Groups {
    /// Groups `targets` (at most `u32::MAX`) by their cell of `grid`, with a stable counting
    /// sort: the same groups, in the same order, on any number of workers.
    fn of(grid: &Grid, targets: &[[f64; 3]]) -> Groups {
        // u32 is plenty: `SortedParticles::build` keeps the grid under 8N + 1024 cells.
        let cell_of: Vec<u32> = targets
            .par_iter()
            .map(|x| grid.linear(grid.cell_of(x)) as u32)
            .collect();
        let Buckets { start, order } = counting::sort(&cell_of, grid.cells());
        let ranges = (0..grid.cells())
            .into_par_iter()
            .with_min_len(1 << 12)
            .filter(|&c| start[c + 1] > start[c])
            .map(|c| (start[c] as usize, start[c + 1] as usize))
            .collect();
        Groups {
            cell_of,
            grouped: order,
            ranges,
        }
    }
}

/// `n` copies of `v`, written on every worker.
fn filled<T: Copy + Send + Sync>(n: usize, v: T) -> Vec<T> {
    (0..n).into_par_iter().with_min_len(1 << 12).map(|_| v).collect()
}

/// Evaluates on the fused pipeline, or returns `None` when it does not apply (no generated code
/// for the pair, more than `u32::MAX` targets, or a grid that would be too sparse).
pub(crate) fn evaluate(
    problem: Problem<'_>,
    h: f64,
    targets: &[[f64; 3]],
    fields: &[&[f64]],
    progress: &(dyn Fn(usize) + Sync),
) -> Option<Evaluation> {
    let Problem { particles, spec, .. } = problem;
    let dim = particles.dim();
    // The groups index their targets with u32 (the per-target path takes any number).
    if !spec.uses_generated_code() || targets.len() > u32::MAX as usize {
        return None;
    }
    let sorted = SortedParticles::build(particles, spec.kernel.support_radius() * h)?;
    let sigma_over_hd = spec.kernel.normalisation() / h.powi(dim as i32);
    let grid = &sorted.grid;
    let Groups {
        cell_of,
        grouped,
        ranges: groups,
    } = Groups::of(grid, targets);
    let sorted_fields: Vec<Vec<f64>> = fields
        .iter()
        .map(|f| sorted.order.par_iter().map(|&j| f[j as usize]).collect())
        .collect();
    let ctx = Context {
        spec,
        h,
        targets,
        weight: sorted.volume.par_iter().map(|v| v * sigma_over_hd).collect(),
        cell_max: sorted_fields.iter().map(|f| sorted.cell_max(f)).collect(),
        limit: squared_limit(spec.kernel.support_radius() * h),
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
    let n = targets.len();
    // Each group writes its targets' entries in place: the output is the only copy.
    // Filled on every worker, first touch of their pages included.
    let mut values = filled(n * width, 0.0);
    let mut outcomes = filled(n, Outcome::blank());
    let mut estimates = filled(n * width, f64::NAN);
    let mut neighbours = filled(n, 0u32);
    let out = Output::new((&mut values, &mut estimates), &mut outcomes, &mut neighbours, width);
    let done = std::sync::atomic::AtomicUsize::new(0);
    groups.par_chunks(64).for_each_init(Scratch::default, |scratch, chunk| {
        for &(a, b) in chunk {
            let members = &ctx.grouped[a..b];
            let job = GroupJob {
                ctx: &ctx,
                cell: unlinear(cell_of[members[0] as usize] as usize),
                members,
                scratch,
                out: &out,
            };
            generated::dispatch(dim, spec.order, job).expect("generated pair");
        }
        let m = chunk[chunk.len() - 1].1 - chunk[0].0;
        progress(done.fetch_add(m, std::sync::atomic::Ordering::Relaxed) + m);
    });
    Some(Evaluation::new(
        spec.kept(),
        fields.len(),
        (values, estimates),
        outcomes,
        filled(n, h),
        neighbours,
        spec.order,
    ))
}

/// How many lanes of the fused pipeline do useful work on a scene (docs/performance.md, "Speed,
/// round three"): per target, the candidates of its group (the particles of the 3^d cells around
/// its cell, padded to whole vectors of `LANES`), and of those the ones strictly inside the
/// support, padded again (what the accumulation and every pass after it run over).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LaneUse {
    /// Σ over targets of the group's candidates, and padded to whole vectors.
    pub candidates: u64,
    pub candidate_lanes: u64,
    /// Σ over targets of the candidates inside the support, and padded to whole vectors.
    pub inside: u64,
    pub inside_lanes: u64,
}

/// [`LaneUse`] of the pipeline's own cell list for support radius `radius` at `targets`, or
/// `None` where the pipeline would not run (the grid too sparse; the k-d tree path then).
pub fn lane_use(particles: &crate::particles::ParticleSet, radius: f64, targets: &[[f64; 3]]) -> Option<LaneUse> {
    let sorted = SortedParticles::build(particles, radius)?;
    let limit = squared_limit(radius);
    let dim = particles.dim();
    let (mut runs, mut shifts) = (Vec::new(), Vec::new());
    let mut use_ = LaneUse::default();
    let pad = |n: u64| n.div_ceil(LANES as u64) * LANES as u64;
    for x in targets {
        sorted.runs(sorted.grid.cell_of(x), &mut runs, &mut shifts);
        let (mut n, mut inside) = (0u64, 0u64);
        for (&(lo, hi), sigma) in runs.iter().zip(&shifts) {
            for j in sorted.start[lo] as usize..sorted.start[hi + 1] as usize {
                n += 1;
                let d2: f64 = (0..dim)
                    .map(|i| {
                        let d = sorted.pos[i][j] - x[i] - if sorted.grid.is_periodic() { sigma[i] } else { 0.0 };
                        d * d
                    })
                    .sum();
                inside += u64::from(d2 < limit && sorted.volume[j] > 0.0);
            }
        }
        use_.candidates += n;
        use_.candidate_lanes += pad(n);
        use_.inside += inside;
        use_.inside_lanes += pad(inside);
    }
    Some(use_)
}

#[cfg(test)]
mod tests {
    use super::{Groups, squared_limit};
    use crate::search::cells::SortedParticles;
    use crate::search::counting;
    use crate::{Approximator, Config, KernelKind, ParticleSet, Smoothing};

    fn pool(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
    }

    /// `n` points of the unit square (a linear congruential sequence, fixed seed), flat.
    fn points(n: usize, seed: u64) -> Vec<f64> {
        let mut x = seed;
        (0..2 * n)
            .map(|_| {
                x = x
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                (x >> 11) as f64 / (1u64 << 53) as f64
            })
            .collect()
    }

    /// The grouping of targets by cell is the same with one worker and with three (which take
    /// the parallel counting sort), and it is the stable one: cells increasing, each group's
    /// targets in one cell and in the caller's order.
    #[test]
    fn the_grouping_is_the_same_on_any_number_of_workers() {
        let n = 60_000;
        let particles = ParticleSet::new(2, &points(n, 3)).unwrap();
        let sorted = SortedParticles::build(&particles, 4.0 / (n as f64).sqrt()).unwrap();
        let grid = &sorted.grid;
        // Targets crowd the lower left (four to a cell there), so cells hold several each.
        let targets: Vec<[f64; 3]> = points(n, 5)
            .chunks(2)
            .map(|p| [p[0] * p[0], p[1] * p[1], 0.0])
            .collect();
        let one = pool(1).install(|| Groups::of(grid, &targets));
        let (three, parts) = pool(3).install(|| (Groups::of(grid, &targets), counting::parts(n, grid.cells())));
        assert!(parts > 1, "the parallel branch ({parts} parts)");
        assert!(one == three, "one worker and three group alike");
        let mut seen = vec![false; n];
        let mut last_cell = None;
        for &(a, b) in &one.ranges {
            let members = &one.grouped[a..b];
            let cell = one.cell_of[members[0] as usize];
            assert!(last_cell < Some(cell), "cells increase");
            last_cell = Some(cell);
            assert!(members.windows(2).all(|w| w[0] < w[1]), "the caller's order in a cell");
            for &t in members {
                assert_eq!(one.cell_of[t as usize], cell);
                assert_eq!(cell as usize, grid.linear(grid.cell_of(&targets[t as usize])));
                seen[t as usize] = true;
            }
        }
        assert!(seen.iter().all(|&s| s), "every target in a group");
        assert!(one.ranges.iter().any(|&(a, b)| b - a >= 4), "crowded cells");
    }

    /// A whole evaluation on the fused pipeline, large enough for the parallel sorts of the
    /// particles and of the targets, is bit for bit the same with one worker and with three.
    #[test]
    fn an_evaluation_is_bit_identical_on_any_number_of_workers() {
        let n = 40_000;
        let coords = points(n, 11);
        let f: Vec<f64> = coords.chunks(2).map(|p| (3.0 * p[0]).sin() + p[1] * p[1]).collect();
        let set = ParticleSet::new(2, &coords)
            .unwrap()
            .with_volumes(vec![1.0 / n as f64; n])
            .unwrap();
        let dx = 1.0 / (n as f64).sqrt();
        let config = Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(1.6 * dx));
        let approx = Approximator::new(&set, config).unwrap();
        assert!(matches!(approx.path(), crate::approximator::Path::Pipeline { .. }));
        let run = |threads| pool(threads).install(|| approx.evaluate_at_particles(&[&f]).unwrap());
        let (one, three) = (run(1), run(3));
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
        assert_eq!(bits(&one.values), bits(&three.values));
        assert_eq!(bits(&one.estimates), bits(&three.estimates));
        assert_eq!(one.outcomes, three.outcomes);
        assert_eq!(one.neighbours, three.neighbours);
        assert_eq!(bits(&one.scales), bits(&three.scales));
        assert!((0..n).filter(|&t| one.status(t).is_ok()).count() > n * 9 / 10);
    }

    /// `d² < squared_limit(r)` must agree with `√(d²) < r` for every `d²`, in particular the
    /// few doubles around `r²` where rounding decides.
    #[test]
    fn the_squared_limit_is_the_square_root_test() {
        let mut radii = vec![1.0, 3.0, 0.1, 3.9 * 0.0039, 1e-150, 1e150, f64::MIN_POSITIVE * 1e3];
        let mut x = 0.123_456_789f64;
        for _ in 0..2000 {
            x = (x * 9_301.0 + 0.492_17).fract();
            radii.push(1e-3 + 10.0 * x);
        }
        for r in radii {
            let t = squared_limit(r);
            // Squared distances are never negative (r² may underflow to 0 for the tiniest radius).
            let mut d2 = (r * r).next_down().next_down().next_down().max(0.0);
            for _ in 0..7 {
                assert_eq!(d2 < t, d2.sqrt() < r, "r = {r:e}, d² = {d2:e}");
                d2 = d2.next_up();
            }
            assert!(t.sqrt() >= r && t.next_down().sqrt() < r, "r = {r:e}");
        }
    }
}
