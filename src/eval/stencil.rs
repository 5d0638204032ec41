//! Stencils (docs/method.md §5): factor each target's system once, keep the weights
//! `φ_{α j}` with `D^α f(x) = Σ_j φ_{α j} f_j`, and apply them to any number of fields.

use crate::error::Error;
use crate::eval::evaluation::Evaluation;
use crate::eval::problem::Problem;
use crate::multi_index::MultiIndex;
use crate::search::neighbourhood::{GatherScratch, Neighbourhood};
use crate::solve::system::{self, Outcome, Workspace};
use rayon::prelude::*;

/// Weights of every target, stored target after target: for target `t` with `n_t` neighbours,
/// `n_rows × n_t` weights, row-major.
#[derive(Clone, Debug)]
pub struct Stencils {
    derivatives: Vec<MultiIndex>,
    order: u32,
    n_particles: usize,
    /// `offsets[t]..offsets[t + 1]` indexes target `t`'s neighbours.
    offsets: Vec<usize>,
    neighbours: Vec<u32>,
    weights: Vec<f64>,
    outcomes: Vec<Outcome>,
    scales: Vec<f64>,
}

struct Part {
    counts: Vec<usize>,
    neighbours: Vec<u32>,
    weights: Vec<f64>,
    outcomes: Vec<Outcome>,
    scales: Vec<f64>,
}

impl Stencils {
    pub(crate) fn build(problem: Problem<'_>, targets: &[[f64; 3]]) -> Stencils {
        let Problem { particles, spec, .. } = problem;
        let parts: Vec<Part> = targets
            .par_chunks(256)
            .map_init(
                || {
                    (
                        Workspace::default(),
                        Neighbourhood::default(),
                        GatherScratch::default(),
                        Vec::new(),
                    )
                },
                |(ws, nb, scratch, w), chunk| {
                    let mut part = Part {
                        counts: Vec::with_capacity(chunk.len()),
                        neighbours: Vec::new(),
                        weights: Vec::new(),
                        outcomes: Vec::with_capacity(chunk.len()),
                        scales: Vec::with_capacity(chunk.len()),
                    };
                    for x in chunk {
                        problem.gather(x, nb, scratch);
                        let outcome = system::stencil_checked(nb, spec, ws, w);
                        part.counts.push(nb.len());
                        part.neighbours.extend_from_slice(&nb.index);
                        part.weights.extend_from_slice(w);
                        part.outcomes.push(outcome);
                        part.scales.push(nb.scale);
                    }
                    part
                },
            )
            .collect();
        let mut s = Stencils {
            derivatives: spec.kept(),
            order: spec.order,
            n_particles: particles.len(),
            offsets: vec![0],
            neighbours: Vec::new(),
            weights: Vec::new(),
            outcomes: Vec::with_capacity(targets.len()),
            scales: Vec::with_capacity(targets.len()),
        };
        for p in parts {
            for c in p.counts {
                let last = *s.offsets.last().expect("starts with 0");
                s.offsets.push(last + c);
            }
            s.neighbours.extend(p.neighbours);
            s.weights.extend(p.weights);
            s.outcomes.extend(p.outcomes);
            s.scales.extend(p.scales);
        }
        s
    }

    /// Number of targets.
    pub fn len(&self) -> usize {
        self.outcomes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.outcomes.is_empty()
    }

    /// The kept derivatives (the rows of each stencil).
    pub fn derivatives(&self) -> &[MultiIndex] {
        &self.derivatives
    }

    pub fn outcome(&self, target: usize) -> Outcome {
        self.outcomes[target]
    }

    /// The amplification indicator `Λ̂` of the target's weights ([`Evaluation::lambda`]):
    /// `max_α H^{|α|} Σ_j |φ_{αj}|` over the rows of [`Stencils::weights`], summed in neighbour
    /// order.
    pub fn lambda(&self, target: usize) -> Option<f64> {
        self.outcomes[target].lambda
    }

    /// The neighbours of `target` and its weights (`rows × neighbours`, row-major), or `None`
    /// when the target failed.
    pub fn weights(&self, target: usize) -> Option<(&[u32], &[f64])> {
        if !self.outcomes[target].status.is_ok() {
            return None;
        }
        let (a, b) = (self.offsets[target], self.offsets[target + 1]);
        let rows = self.derivatives.len();
        Some((&self.neighbours[a..b], &self.weights[a * rows..b * rows]))
    }

    /// The scaling length `H` of the target's system (`h` for fixed or adaptive smoothing).
    pub fn scale(&self, target: usize) -> f64 {
        self.scales[target]
    }

    /// How many particles the target's kernel saw.
    pub fn neighbour_count(&self, target: usize) -> usize {
        self.offsets[target + 1] - self.offsets[target]
    }

    /// Total number of stored weights (memory is 12 bytes each, neighbours included).
    pub fn stored_weights(&self) -> usize {
        self.weights.len()
    }

    /// The number of particles the weights refer to (the columns of `Stencils::to_csr`, feature
    /// `sparse`).
    pub fn n_particles(&self) -> usize {
        self.n_particles
    }

    /// `D^α f` of every field at every target: one pass over the weights whatever the number of
    /// fields (the fields are interleaved first, so each neighbour's values are adjacent).
    pub fn apply(&self, fields: &[&[f64]]) -> Result<Evaluation, Error> {
        crate::eval::inputs::check_fields(fields, self.n_particles)?;
        let nf = fields.len();
        let rows = self.derivatives.len();
        let mut interleaved = vec![0.0; self.n_particles * nf];
        for (f, field) in fields.iter().enumerate() {
            for (dst, &v) in interleaved[f..].iter_mut().step_by(nf.max(1)).zip(field.iter()) {
                *dst = v;
            }
        }
        let width = nf * rows;
        let mut values = vec![0.0; self.len() * width];
        if width > 0 {
            values
                .par_chunks_mut(width)
                .enumerate()
                .for_each_init(Vec::new, |acc, (t, out)| {
                    let Some((nbrs, w)) = self.weights(t) else { return };
                    apply_one(nbrs, w, rows, &interleaved, nf, acc);
                    // acc is (row, field); the evaluation is (field, row).
                    for i in 0..rows {
                        for f in 0..nf {
                            out[f * rows + i] = acc[i * nf + f];
                        }
                    }
                });
        }
        let mut outcomes = self.outcomes.clone();
        for (t, o) in outcomes.iter_mut().enumerate() {
            if o.status.is_ok() && values[t * width..(t + 1) * width].iter().any(|v| !v.is_finite()) {
                *o = Outcome::failed(crate::Status::NonFinite, o.rcond.unwrap_or(0.0));
                values[t * width..(t + 1) * width].fill(0.0);
            }
        }
        Ok(Evaluation::new(
            self.derivatives.clone(),
            nf,
            // Weights applied to data carry no error estimate (the fit at the data needs the
            // solve): NaN, `Evaluation::error_estimate` is `None`.
            {
                let none = vec![f64::NAN; values.len()];
                (values, none)
            },
            outcomes,
            self.scales.clone(),
            self.offsets.windows(2).map(|w| (w[1] - w[0]) as u32).collect(),
            self.order,
        ))
    }
}

/// `acc[i · nf + f] = Σ_j w[i · n + j] · values[nbrs[j] · nf + f]` for one target's stencil
/// (`rows × n` weights). The innermost loop runs along the fields, whose values are adjacent in
/// `values`: with the sums in registers for up to 16 fields (one field four rows at a time, more
/// row by row: [`fields_innermost`]), neighbour by neighbour beyond. Every sum runs over the
/// neighbours in order, as a dot product would, so the result does not depend on the number of
/// fields.
///
/// Compiled for AVX-512 too, where the processor has it: the loop along the fields then runs
/// eight at a time (mul and add stay separate, so every level rounds alike).
fn apply_one(nbrs: &[u32], w: &[f64], rows: usize, values: &[f64], nf: usize, acc: &mut Vec<f64>) {
    crate::simd::dispatch(ApplyOne(nbrs, w, rows, values, nf, acc))
}

/// [`apply_one`]'s arguments, run at AVX-512 or portable ([`crate::simd::dispatch`]).
struct ApplyOne<'a>(&'a [u32], &'a [f64], usize, &'a [f64], usize, &'a mut Vec<f64>);

impl crate::simd::WithIsa for ApplyOne<'_> {
    type Output = ();
    const LEVELS: crate::simd::Levels = crate::simd::Levels::AVX512_OR_PORTABLE;

    #[inline(always)]
    fn with<S: crate::simd::Isa>(self, _isa: S) {
        let ApplyOne(nbrs, w, rows, values, nf, acc) = self;
        apply_one_in(nbrs, w, rows, values, nf, acc)
    }
}

#[inline(always)]
fn apply_one_in(nbrs: &[u32], w: &[f64], rows: usize, values: &[f64], nf: usize, acc: &mut Vec<f64>) {
    acc.clear();
    acc.resize(rows * nf, 0.0);
    // A fixed field count unrolls the innermost loop into a few vector operations; the common
    // counts get their own copy, any other runs the same loop with a run-time length.
    macro_rules! fixed {
        ($($k:literal)*) => {
            match nf {
                $($k => fields_innermost::<$k>(nbrs, w, values, acc),)*
                _ => fields_innermost_dyn(nbrs, w, values, nf, acc),
            }
        };
    }
    fixed!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
}

/// The loop of [`apply_one`] for `NF` fields, the `NF` sums of a row held in registers. One
/// field runs the rows four (then two, then one) at a time while the neighbours go by once:
/// one row's sum alone waits on each addition before the next (bound by the adder's latency),
/// and four independent sums keep the adder busy (0.30 → 0.24 µs per 2-D, k = 2 target).
/// More fields run row by row: their own sums are independent already, and four rows of ten
/// were slower (0.85 → 1.16 µs). Either way each sum runs over the neighbours in order.
#[inline(always)]
fn fields_innermost<const NF: usize>(nbrs: &[u32], w: &[f64], values: &[f64], acc: &mut [f64]) {
    let n = nbrs.len();
    let rows = acc.len() / NF;
    let mut r = 0;
    while NF == 1 && rows - r >= 4 {
        rows_at_once::<NF, 4>(nbrs, &w[r * n..(r + 4) * n], values, &mut acc[r * NF..(r + 4) * NF]);
        r += 4;
    }
    if NF == 1 && rows - r >= 2 {
        rows_at_once::<NF, 2>(nbrs, &w[r * n..(r + 2) * n], values, &mut acc[r * NF..(r + 2) * NF]);
        r += 2;
    }
    while r < rows {
        rows_at_once::<NF, 1>(nbrs, &w[r * n..(r + 1) * n], values, &mut acc[r * NF..(r + 1) * NF]);
        r += 1;
    }
}

/// `R` rows of [`fields_innermost`]: `w` is their `R × n` weights, `acc` their `R × NF` sums.
#[inline(always)]
fn rows_at_once<const NF: usize, const R: usize>(nbrs: &[u32], w: &[f64], values: &[f64], acc: &mut [f64]) {
    let n = nbrs.len();
    let w: [&[f64]; R] = std::array::from_fn(|r| &w[r * n..(r + 1) * n]);
    let mut a = [[0.0; NF]; R];
    for (jj, &j) in nbrs.iter().enumerate() {
        let vals: &[f64; NF] = values[j as usize * NF..][..NF].try_into().expect("NF values");
        for (a, w) in a.iter_mut().zip(&w) {
            let wij = w[jj];
            for (a, &v) in a.iter_mut().zip(vals) {
                *a += wij * v;
            }
        }
    }
    for (out, a) in acc.chunks_exact_mut(NF).zip(&a) {
        out.copy_from_slice(a);
    }
}

/// [`fields_innermost`] for a field count known only at run time.
#[inline(always)]
fn fields_innermost_dyn(nbrs: &[u32], w: &[f64], values: &[f64], nf: usize, acc: &mut [f64]) {
    let n = nbrs.len();
    for (jj, &j) in nbrs.iter().enumerate() {
        let vals = &values[j as usize * nf..(j as usize + 1) * nf];
        for (i, a) in acc.chunks_exact_mut(nf).enumerate() {
            let wij = w[i * n + jj];
            for (a, &v) in a.iter_mut().zip(vals) {
                *a += wij * v;
            }
        }
    }
}
