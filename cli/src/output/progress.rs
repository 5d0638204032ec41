//! The progress bar of long runs, on stderr. It exists only for a person watching a terminal:
//! it is hidden when stderr is a file or a pipe (so logs and tests see just the summary) and
//! for runs too small to need it.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Runs with fewer targets than this finish in well under a second: no bar.
const MIN_TARGETS: usize = 20_000;

pub struct Progress {
    bar: Option<ProgressBar>,
    /// The highest count reported: workers report out of order, and the bar must not go back.
    high: AtomicUsize,
}

impl Progress {
    pub fn new(targets: usize) -> Progress {
        let bar = (targets >= MIN_TARGETS && std::io::stderr().is_terminal()).then(|| {
            let style = ProgressStyle::with_template("ksph: {bar:40} {pos}/{len} targets, {eta} left")
                .unwrap_or_else(|_| ProgressStyle::default_bar());
            ProgressBar::with_draw_target(Some(targets as u64), ProgressDrawTarget::stderr()).with_style(style)
        });
        Progress {
            bar,
            high: AtomicUsize::new(0),
        }
    }

    /// Called by the library's workers with the number of targets finished so far.
    pub fn update(&self, done: usize) {
        if let Some(bar) = &self.bar
            && self.high.fetch_max(done, Ordering::Relaxed) < done
        {
            bar.set_position(done as u64);
        }
    }

    /// Removes the bar, so that the summary line stands alone.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
