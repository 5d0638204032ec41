//! One process: the whole file read, the targets evaluated with a progress bar, any output format.

use super::checks::summary_of;
use super::driver::{Runner, Work};
use crate::failure::Failure;
use crate::flags::ApproxArgs;
use crate::input::snapshot::{self, Part, Snapshot};
use crate::output::progress::Progress;
use crate::output::timings::Timings;
use crate::output::{Destination, Results};
use ksph::{Error, Evaluation};

pub struct Local;

impl Runner for Local {
    type Out = Destination;

    fn refuse(&self, _: &ApproxArgs) -> Result<(), Failure> {
        Ok(())
    }

    fn agree<T>(&self, step: Result<T, Failure>) -> Result<T, Failure> {
        step
    }

    fn read(&self, args: &ApproxArgs) -> Result<Snapshot, Failure> {
        snapshot::read(&args.particles, &args.input, Part::WHOLE)
    }

    fn total(&self, mine: usize) -> usize {
        mine
    }

    fn part(&self) -> Part {
        Part::WHOLE
    }

    fn bounds(&self, mine: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
        mine
    }

    fn note(&self, text: &str) {
        eprintln!("{text}");
    }

    fn open(&self, args: &ApproxArgs, grid: bool, quantities: &[String]) -> Result<Destination, Failure> {
        let destination = Destination::open(args.out.as_deref(), grid, args.compress_npz)?;
        destination.check(quantities)?;
        Ok(destination)
    }

    fn evaluate(&self, work: &Work, failure_of: &dyn Fn(Error) -> Failure) -> Result<Evaluation, Failure> {
        let approximator = work
            .approximator
            .expect("one process with no particles stops at reading");
        let progress = Progress::new(work.targets.len() / work.dim);
        let evaluation = approximator
            .evaluate_with_progress(work.targets, work.fields, &|done| progress.update(done))
            .map_err(failure_of)?;
        progress.finish();
        Ok(evaluation)
    }

    fn summary(&self, evaluation: &Evaluation, fallback: bool) -> (String, bool) {
        let counts = evaluation.status_counts();
        let all_ok = counts.iter().all(|&(s, n)| s.is_ok() || n == 0);
        let summary = summary_of(&counts, evaluation.lower_order_count(), evaluation.len(), fallback);
        (summary, all_ok)
    }

    fn write(&self, out: Destination, results: &Results) -> Result<(), Failure> {
        out.write(results)
    }

    fn report(&self, summary: &str, timings: &Timings) {
        eprintln!("{summary}");
        timings.report();
    }
}
