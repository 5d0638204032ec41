//! What a backend reads of an `Approximator`: the particles, the configuration and the
//! per-target system. The backends (`pipeline.rs`, `fast_gauss.rs`, `chunks.rs`, the stencils,
//! the retries) take this instead of the `Approximator`, so that none of them imports it.

use crate::eval::config::Config;
use crate::search::neighbourhood::{self, GatherScratch, Neighbourhood};
use crate::search::particles::ParticleSet;
use crate::solve::system::SystemSpec;

/// One evaluation's fixed inputs, borrowed from the `Approximator` that checked them.
#[derive(Clone, Copy)]
pub(crate) struct Problem<'a> {
    pub particles: &'a ParticleSet,
    pub config: &'a Config,
    pub spec: &'a SystemSpec,
}

impl Problem<'_> {
    /// The kernel's support radius `R` (in units of `h`).
    pub fn support(&self) -> f64 {
        self.spec.kernel.support_radius()
    }

    /// Gathers the neighbourhood of `x` under the configured smoothing into `nb`.
    pub fn gather(&self, x: &[f64; 3], nb: &mut Neighbourhood, scratch: &mut GatherScratch) {
        neighbourhood::gather(self.particles, self.support(), self.config.smoothing, x, nb, scratch);
    }
}
