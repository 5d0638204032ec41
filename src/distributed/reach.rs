//! The reach: how far around each target's cell a rank must hold every particle, and the radius
//! the decomposition's grid is laid out for (docs/distributed.md, "The reach").

use crate::approximator::{Config, Support};
use crate::eval::path::Path;
use crate::neighbourhood::Smoothing;
use crate::periodic::PeriodicBox;
use crate::search::cells::{Grid, REACH};
use crate::search::particles::Frame;
use crate::solve::system::Method;

/// The support radius every target of the decomposition's grid must see around it, before the
/// neighbour count's second look.
pub(super) struct Reach {
    /// The radius the grid is laid out for (cells of `radius / 2`).
    pub radius: f64,
    /// Whether the grid must be the fused pipeline's (fixed `h`): then it is exactly that grid.
    pub pipeline: bool,
    /// Ghost cells around each target's cell.
    pub cells: usize,
}

/// How much farther than `R h` a target may look: the adaptive support's largest factor, else 1.
pub(super) fn support_factor(config: &Config) -> f64 {
    match config.support {
        Support::Adaptive { max_factor, .. } if config.method == Method::Corrected => max_factor,
        _ => 1.0,
    }
}

/// Whether every target is evaluated on the fused pipeline alone when its grid exists (fixed
/// `h`): then no path tests distances on the k-d tree and the pipeline's `REACH` cells suffice.
/// The approximator's own decision ([`Path::of`]), and no lower-order fallback (its retries
/// gather on the k-d tree).
fn pipeline_only(config: &Config, dim: usize) -> bool {
    matches!(Path::of(config, dim), Path::Pipeline { .. }) && config.fallback == crate::Fallback::None
}

/// The reach for `config` over the particles of `frame` (their global bounding box and count),
/// with `h_max` the largest per-particle smoothing length of the whole run.
pub(super) fn reach_for(
    config: &Config,
    support: f64,
    h_max: f64,
    frame: &Frame,
    dim: usize,
    periodic: Option<&PeriodicBox>,
) -> Reach {
    let factor = support_factor(config);
    // A little over the radius: the k-d tree paths find neighbours by distance, and the ghost
    // cells must cover that distance whatever the rounding of the cell index.
    let margin = 1.0 + 1e-9;
    match config.smoothing {
        Smoothing::Fixed(h) => {
            let radius = support * h;
            // Where the fused pipeline's grid exists it is the decomposition's, so that ghost
            // cells are its cells, whole (the pipeline reads the `REACH` cells around a target's
            // and sums them in cell order); one more cell covers the k-d tree path's distance
            // test whatever the rounding of the cell index, and a grown support reaches
            // `factor` times as far.
            let pipeline = Grid::layout(dim, radius, frame.lo, frame.hi, frame.len, periodic).is_some();
            let cells = if factor > 1.0 {
                (REACH as f64 * factor * margin).ceil() as usize + 1
            } else if pipeline && pipeline_only(config, dim) {
                REACH
            } else {
                REACH + 1
            };
            Reach {
                radius: if pipeline { radius } else { radius * margin },
                pipeline,
                cells,
            }
        }
        Smoothing::PerParticle => Reach {
            radius: support * h_max * margin,
            pipeline: false,
            cells: REACH + 1,
        },
        Smoothing::Adaptive { neighbours } => {
            // A first guess from the mean density (the second look corrects it): the radius of
            // a ball holding `N + 1` particles on average.
            let mut volume = 1.0;
            let mut extent = 0.0f64;
            for i in 0..dim {
                let l = periodic.and_then(|b| b.length(i)).unwrap_or(frame.hi[i] - frame.lo[i]);
                extent = extent.max(l);
                volume *= l;
            }
            let per = if volume > 0.0 {
                (volume / frame.len as f64 * (neighbours + 1) as f64).powf(1.0 / dim as f64)
            } else {
                extent / frame.len as f64 * (neighbours + 1) as f64
            };
            let radius = (per * factor).max(f64::MIN_POSITIVE.sqrt());
            Reach {
                radius,
                pipeline: false,
                cells: REACH + 1,
            }
        }
    }
}
