//! The per-target path, run in chunks: the targets go to the workers [`CHUNK`] at a time, each
//! worker with its own workspace and neighbourhood, and `progress` hears after every chunk.

use crate::eval::evaluation::Evaluation;
use crate::eval::problem::Problem;
use crate::search::neighbourhood::{GatherScratch, Neighbourhood};
use crate::solve::system::{self, Outcome, Workspace};
use rayon::prelude::*;

/// Targets handed to one worker at a time.
const CHUNK: usize = 256;

/// One chunk of targets and its output slices, as the parallel loop hands them out.
type ChunkItem<'a> = (
    usize,
    (
        ((&'a mut [Outcome], Option<(&'a mut [f64], &'a mut [f64])>), &'a mut [f64]),
        &'a mut [u32],
    ),
);

/// The general path: one gathered neighbourhood and one `system::solve` per target.
pub(crate) fn per_target(
    problem: Problem<'_>,
    targets: &[[f64; 3]],
    fields: &[&[f64]],
    progress: &(dyn Fn(usize) + Sync),
) -> Evaluation {
    let n = targets.len();
    let width = fields.len() * problem.spec.rows.len();
    let mut values = vec![0.0; n * width];
    let mut estimates = vec![f64::NAN; n * width];
    let mut outcomes = vec![
        Outcome::blank();
        n
    ];
    let mut scales = vec![0.0; n];
    let mut counts = vec![0u32; n];
    let done = std::sync::atomic::AtomicUsize::new(0);
    let run_chunk = |(c, (((outs, vals), scs), cnts)): ChunkItem<'_>,
                     state: &mut (Workspace, Neighbourhood, GatherScratch)| {
        let (ws, nb, scratch) = state;
        let (mut empty, mut none): ([f64; 0], [f64; 0]) = ([], []);
        let (vals, ests) = vals.unwrap_or((&mut empty[..], &mut none[..]));
        for (i, outcome) in outs.iter_mut().enumerate() {
            let x = &targets[c * CHUNK + i];
            problem.gather(x, nb, scratch);
            let out = &mut vals[i * width..(i + 1) * width];
            *outcome = system::solve_checked(nb, problem.spec, fields, ws, out);
            ests[i * width..(i + 1) * width].copy_from_slice(&ws.est);
            scs[i] = nb.scale;
            cnts[i] = nb.len() as u32;
        }
        let total = done.fetch_add(outs.len(), std::sync::atomic::Ordering::Relaxed) + outs.len();
        progress(total);
    };
    let init = || (Workspace::default(), Neighbourhood::default(), GatherScratch::default());
    let val_chunks: Vec<Option<(&mut [f64], &mut [f64])>> = if width == 0 {
        (0..n.div_ceil(CHUNK)).map(|_| None).collect()
    } else {
        values
            .chunks_mut(CHUNK * width)
            .zip(estimates.chunks_mut(CHUNK * width))
            .map(Some)
            .collect()
    };
    outcomes
        .par_chunks_mut(CHUNK)
        .zip(val_chunks)
        .zip(scales.par_chunks_mut(CHUNK))
        .zip(counts.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each_init(init, |state, item| run_chunk(item, state));
    Evaluation::new(
        problem.spec.kept(),
        fields.len(),
        (values, estimates),
        outcomes,
        scales,
        counts,
        problem.config.order,
    )
}
