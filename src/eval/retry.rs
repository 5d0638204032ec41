//! The retry policies, run after the first pass over the targets: [`Support::Adaptive`] (a wider
//! support where a target failed) and [`Fallback::LowerOrder`] (a lower order on the same
//! neighbourhood). Both re-solve only the targets that failed, one at a time.

#[cfg(doc)]
use crate::eval::config::{Fallback, Support};
use crate::eval::evaluation::Evaluation;
use crate::eval::problem::Problem;
use crate::kernel::Kernel;
use crate::multi_index;
use crate::search::neighbourhood::{self, GatherScratch, Neighbourhood, Smoothing};
use crate::solve::system::{self, Outcome, SystemSpec, Workspace};
use crate::status::Status;
use rayon::prelude::*;

/// [`Support::Adaptive`]: re-solves the targets that failed for lack of neighbours, of
/// conditioning or of stability with larger smoothing lengths, one gather and
/// `system::solve` per target and factor (they are few; the targets that were ok are not
/// touched).
pub(crate) fn grow_support(problem: Problem<'_>, eval: &mut Evaluation, targets: &[[f64; 3]], fields: &[&[f64]]) {
    let factors = problem.config.support.factors();
    if factors.is_empty() {
        return;
    }
    let failed: Vec<usize> = (0..eval.len())
        .filter(|&t| {
            matches!(
                eval.status(t),
                Status::IllConditioned | Status::TooFewNeighbours | Status::UnstableStencil
            )
        })
        .collect();
    let width = fields.len() * problem.spec.rows.len();
    let support = problem.spec.kernel.support_radius();
    let init = || (Workspace::default(), Neighbourhood::default(), GatherScratch::default());
    let cured: Vec<(usize, Outcome, (Vec<f64>, Vec<f64>), f64, u32)> = failed
        .par_iter()
        .map_init(init, |(ws, nb, scratch), &t| {
            // The target's own h: the fixed one, or the adaptive one its neighbours gave.
            let h0 = match problem.config.smoothing {
                Smoothing::Fixed(h) => h,
                _ => {
                    problem.gather(&targets[t], nb, scratch);
                    nb.scale
                }
            };
            let mut out = vec![0.0; width];
            for &f in &factors {
                // In a periodic box the support may not grow past half the box (docs/method.md §11).
                if let Some(b) = problem.particles.periodic_box()
                    && b.check_support(String::new, None, h0 * f, support * h0 * f).is_err()
                {
                    break;
                }
                let smoothing = Smoothing::Fixed(h0 * f);
                neighbourhood::gather(problem.particles, support, smoothing, &targets[t], nb, scratch);
                let outcome = system::solve_checked(nb, problem.spec, fields, ws, &mut out);
                if outcome.status.is_ok() {
                    return Some((t, outcome, (out, ws.est.clone()), nb.scale, nb.len() as u32));
                }
            }
            None
        })
        .flatten()
        .collect();
    for (t, outcome, (row, est), scale, count) in cured {
        eval.outcomes[t] = outcome;
        eval.values[t * width..(t + 1) * width].copy_from_slice(&row);
        eval.estimates[t * width..(t + 1) * width].copy_from_slice(&est);
        eval.scales[t] = scale;
        eval.neighbours[t] = count;
    }
}

/// [`Fallback::LowerOrder`]: re-solves the targets that failed for lack of neighbours or of
/// conditioning at lower orders, one `system::solve` per target and order (they are few; the
/// targets that were ok are not touched).
pub(crate) fn lower_order(problem: Problem<'_>, eval: &mut Evaluation, targets: &[[f64; 3]], fields: &[&[f64]]) {
    let failed: Vec<usize> = (0..eval.len())
        .filter(|&t| matches!(eval.status(t), Status::IllConditioned | Status::TooFewNeighbours))
        .collect();
    if failed.is_empty() {
        return;
    }
    let dim = problem.particles.dim();
    let kept = problem.spec.kept();
    // Per lower order: its spec (keeping the kept derivatives that exist at that order) and
    // where each of its rows goes among the kept derivatives.
    let lower: Vec<(u32, SystemSpec, Vec<usize>)> = (0..problem.config.order)
        .rev()
        .filter_map(|k| {
            let all = multi_index::up_to(dim, k);
            let (rows, positions): (Vec<usize>, Vec<usize>) = kept
                .iter()
                .enumerate()
                .filter_map(|(i, alpha)| all.iter().position(|a| a == alpha).map(|r| (r, i)))
                .unzip();
            if rows.is_empty() {
                return None;
            }
            let mut spec = SystemSpec::new(Kernel::new(problem.config.kernel, dim, k).ok()?, k);
            spec.method = problem.spec.method;
            spec.backend = problem.spec.backend;
            spec.rcond_min = problem.spec.rcond_min;
            spec.lambda_max = problem.config.lambda_max_for(&spec);
            spec.amplification = problem.spec.amplification;
            spec.fit_ratio_max = problem.spec.fit_ratio_max;
            spec.refine = problem.spec.refine;
            spec.rows = rows;
            Some((k, spec, positions))
        })
        .collect();
    let (nf, width) = (fields.len(), kept.len());
    let init = || {
        (
            Workspace::default(),
            Neighbourhood::default(),
            GatherScratch::default(),
            Vec::new(),
        )
    };
    let rescued: Vec<(usize, u32, Outcome, (Vec<f64>, Vec<f64>))> = failed
        .par_iter()
        .map_init(init, |(ws, nb, scratch, out), &t| {
            problem.gather(&targets[t], nb, scratch);
            for (k, spec, positions) in &lower {
                out.clear();
                out.resize(nf * spec.rows.len(), 0.0);
                let outcome = system::solve_checked(nb, spec, fields, ws, out);
                if outcome.status.is_ok() {
                    // Derivatives above order k stay 0 and are never shown (`Evaluation::get`).
                    let mut row = vec![0.0; nf * width];
                    let mut est = vec![f64::NAN; nf * width];
                    for f in 0..nf {
                        for (i, &p) in positions.iter().enumerate() {
                            row[f * width + p] = out[f * spec.rows.len() + i];
                            est[f * width + p] = ws.est[f * spec.rows.len() + i];
                        }
                    }
                    return Some((t, *k, outcome, (row, est)));
                }
            }
            None
        })
        .flatten()
        .collect();
    if rescued.is_empty() {
        return;
    }
    let order_used = eval
        .order_used
        .get_or_insert_with(|| vec![problem.config.order; targets.len()]);
    for (t, k, outcome, (row, est)) in rescued {
        order_used[t] = k;
        eval.outcomes[t] = outcome;
        eval.values[t * nf * width..(t + 1) * nf * width].copy_from_slice(&row);
        eval.estimates[t * nf * width..(t + 1) * nf * width].copy_from_slice(&est);
    }
}
