//! [`Approximator::evaluate`](crate::Approximator::evaluate) on the fast-Gauss backend ([`crate::fast_gauss`],
//! docs/fast-gauss.md): one transform of the particles' weights, then every target's moments
//! and solve, in parallel.

use crate::error::Error;
use crate::eval::evaluation::Evaluation;
use crate::eval::problem::Problem;
use crate::fast_gauss::solve::{Assembly, solve_one};
use crate::fast_gauss::{BatchScratch, GaussTransform};
use crate::multi_index;
use crate::solve::system::{FieldScale, Outcome};
use crate::status::Status;
use rayon::prelude::*;

/// One solved target: its index, outcome, sources seen and row of values.
type Solved = (usize, Outcome, u32, (Vec<f64>, Vec<f64>));

/// Targets evaluated together (sorted by cell, so that they share clusters).
const CHUNK: usize = 128;

/// [`Approximator::evaluate`](crate::Approximator::evaluate) on the fast-Gauss backend (checked by `Approximator::new`:
/// the uncut Gaussian, a fixed `h`, the corrected method).
pub(crate) fn evaluate(
    problem: Problem<'_>,
    h: f64,
    tolerance: f64,
    targets: &[[f64; 3]],
    fields: &[&[f64]],
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Evaluation, Error> {
    let Problem { particles, spec, .. } = problem;
    let dim = particles.dim();
    let k = spec.order;
    let sigma = spec.kernel.normalisation();
    let hd = h.powi(dim as i32);
    let base: Vec<f64> = particles.volumes().iter().map(|v| sigma * v / hd).collect();
    // One power of two per field for the whole set (the direct path takes one per target):
    // values near 1e±300 neither overflow nor underflow in the weights.
    let scales: Vec<FieldScale> = fields
        .iter()
        .map(|f| FieldScale::for_max(f.iter().fold(0.0, |m: f64, v| m.max(v.abs()))))
        .collect();
    let weighted: Vec<Vec<f64>> = fields
        .iter()
        .zip(&scales)
        .map(|(f, s)| f.iter().zip(&base).map(|(v, b)| v * s.down * b).collect())
        .collect();
    let mut weights: Vec<(&[f64], u32)> = vec![(&base, 2 * k)];
    weights.extend(weighted.iter().map(|w| (w.as_slice(), k)));
    let transform = GaussTransform::new(dim, particles.positions(), h, tolerance, &weights)?;
    let assembly = Assembly::new(dim, k);
    let n_s = multi_index::count(dim, 2 * k);
    let rows = &spec.rows;
    let width = fields.len() * rows.len();
    let n = targets.len();
    let mut values = vec![0.0; n * width];
    let mut outcomes = vec![Outcome::failed(Status::BadInput, 0.0); n];
    let mut counts = vec![0u32; n];
    // Targets near one another share clusters: batches of neighbours in the transform's grid.
    let mut order: Vec<usize> = (0..n).collect();
    order.par_sort_by_key(|&t| (transform.cell_of(&targets[t]), t));
    let done = std::sync::atomic::AtomicUsize::new(0);
    let width_m = transform.moment_count();
    let solved: Vec<Vec<Solved>> = order
        .par_chunks(CHUNK)
        .map_init(
            || (BatchScratch::default(), Vec::new(), Vec::new(), Vec::new()),
            |(scratch, points, moments, seen), chunk| {
                points.clear();
                points.extend(chunk.iter().map(|&t| targets[t]));
                moments.resize(chunk.len() * width_m, 0.0);
                seen.resize(chunk.len(), 0);
                transform.evaluate_batch(points, moments, seen, scratch);
                let rows = chunk
                    .iter()
                    .enumerate()
                    .map(|(i, &t)| {
                        let (mut out, mut est) = (vec![0.0; width], vec![f64::NAN; width]);
                        let mm = &moments[i * width_m..(i + 1) * width_m];
                        let outcome =
                            solve_one(&assembly, spec, mm.split_at(n_s), seen[i], h, &scales, (&mut out, &mut est));
                        if !outcome.status.is_ok() {
                            out.fill(0.0);
                            est.fill(f64::NAN);
                        }
                        (t, outcome, seen[i].min(u32::MAX as usize) as u32, (out, est))
                    })
                    .collect();
                let total = done.fetch_add(chunk.len(), std::sync::atomic::Ordering::Relaxed) + chunk.len();
                progress(total);
                rows
            },
        )
        .collect();
    let mut estimates = vec![f64::NAN; values.len()];
    for (t, outcome, count, (row, est)) in solved.into_iter().flatten() {
        outcomes[t] = outcome;
        counts[t] = count;
        values[t * width..(t + 1) * width].copy_from_slice(&row);
        estimates[t * width..(t + 1) * width].copy_from_slice(&est);
    }
    Ok(Evaluation::new(
        spec.kept(),
        fields.len(),
        (values, estimates),
        outcomes,
        vec![h; n],
        counts,
        k,
    ))
}
