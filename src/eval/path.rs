//! Which evaluation path a configuration runs on, decided once when the `Approximator` is built.

use crate::eval::config::Config;
use crate::search::neighbourhood::Smoothing;
use crate::solve::refine::Refinement;
use crate::solve::system::{Backend, Method, SystemSpec};

/// How [`Approximator::evaluate`](crate::Approximator::evaluate) computes its targets
/// ([`Approximator::path`](crate::Approximator::path)). Stencils always gather per target.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum Path {
    /// The fused cell-list pipeline at one fixed `h` (corrected method on generated code, no
    /// refinement against the data); where its cell grid would be too sparse, per target instead.
    Pipeline { h: f64 },
    /// One gathered neighbourhood and one `system::solve` per target: every other configuration.
    PerTarget,
    /// The fast Gauss transform's moments at one fixed `h`, then the per-target solve.
    FastGauss { h: f64, tolerance: f64 },
}

impl Path {
    /// The path of `config` with the system `spec` (`Config::check` has passed).
    pub(crate) fn choose(config: &Config, spec: &SystemSpec) -> Path {
        match (config.backend, config.smoothing, config.method) {
            (Backend::FastGauss { tolerance }, Smoothing::Fixed(h), _) => Path::FastGauss { h, tolerance },
            // Refinement against the data reads each neighbourhood twice: the per-target path,
            // which keeps it in a batch, does that cheaper than the fused pipeline.
            (_, Smoothing::Fixed(h), Method::Corrected)
                if config.refine != Refinement::Data && spec.uses_generated_code() =>
            {
                Path::Pipeline { h }
            }
            _ => Path::PerTarget,
        }
    }
}
