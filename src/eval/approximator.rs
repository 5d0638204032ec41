//! The public entry point: a particle set, a configuration, and evaluation of fields or stencils
//! at many targets in parallel.

pub use crate::eval::config::{Config, Fallback, MAX_ORDER, Support};
pub use crate::eval::path::Path;

/// Used by the distributed layer.
pub(crate) use crate::eval::inputs::check_fields;

use crate::error::{Error, Param};
use crate::eval::evaluation::Evaluation;
use crate::eval::inputs::target_points;
use crate::eval::problem::Problem;
use crate::eval::request::Column;
use crate::eval::stencil::Stencils;
use crate::eval::{chunks, retry};
use crate::kernel::Kernel;
use crate::multi_index::{self, MultiIndex};
use crate::search::neighbourhood::{GatherScratch, Neighbourhood, Smoothing};
use crate::search::particles::ParticleSet;
use crate::solve::system::{Backend, Method, SystemSpec};
use crate::status::Status;
use rayon::prelude::*;

/// Evaluates fields and derivatives over one particle set.
///
/// ```
/// use ksph::{Approximator, Config, KernelKind, ParticleSet, Smoothing};
///
/// // A 21 × 21 lattice on [0, 1]², with volumes Δx², sampling f = 1 + 2x + 3y².
/// let n = 21;
/// let dx = 1.0 / (n - 1) as f64;
/// let coords: Vec<f64> = (0..n * n)
///     .flat_map(|i| [(i % n) as f64 * dx, (i / n) as f64 * dx])
///     .collect();
/// let particles = ParticleSet::new(2, &coords)?.with_volumes(vec![dx * dx; n * n])?;
/// let f: Vec<f64> = coords.chunks(2).map(|p| 1.0 + 2.0 * p[0] + 3.0 * p[1] * p[1]).collect();
///
/// let config = Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(1.5 * dx));
/// let approx = Approximator::new(&particles, config)?;
/// // A target in the corner, where plain SPH is badly wrong: order 2 reproduces f exactly.
/// let eval = approx.evaluate(&[0.0, 1.0], &[&f])?;
/// let d = eval.row(0, 0).expect("status ok");
/// let (value, fx, fyy) = (d[0], d[1], d[5]);
/// assert!((value - 4.0).abs() < 1e-12 && (fx - 2.0).abs() < 1e-10 && (fyy - 6.0).abs() < 1e-8);
/// # Ok::<(), ksph::Error>(())
/// ```
pub struct Approximator<'p> {
    particles: &'p ParticleSet,
    config: Config,
    spec: SystemSpec,
    /// Decided once, here; every evaluation reads it ([`Approximator::path`]).
    path: Path,
}

impl<'p> Approximator<'p> {
    /// Validates `config` ([`Config::check`]) and then against `particles`: what needs their
    /// dimension (the neighbour count an order needs, the kept derivatives and columns, the
    /// vectors' components, the fast-Gauss plan), their smoothing lengths or their periodic box.
    pub fn new(particles: &'p ParticleSet, config: Config) -> Result<Approximator<'p>, Error> {
        config.check()?;
        let dim = particles.dim();
        let kernel = Kernel::new(config.kernel, dim, config.order)?;
        let unknowns = multi_index::count(dim, config.order);
        match config.smoothing {
            Smoothing::PerParticle if particles.smoothing_lengths().is_none() => {
                return Err(Error::MissingSmoothingLengths);
            }
            Smoothing::Adaptive { neighbours } => {
                let needed = if config.method == Method::PlainSph { 1 } else { unknowns };
                if neighbours < needed {
                    return Err(Error::TooFewNeighboursRequested {
                        requested: neighbours,
                        unknowns: needed,
                        order: config.order,
                        dim,
                    });
                }
            }
            _ => {}
        }
        if let Some(b) = particles.periodic_box() {
            let support = kernel.support_radius();
            match config.smoothing {
                Smoothing::Fixed(h) => b.check_support(|| "the smoothing length".into(), None, h, support * h)?,
                Smoothing::PerParticle => {
                    let hs = particles.smoothing_lengths().expect("checked above");
                    let (j, &h) = hs
                        .iter()
                        .enumerate()
                        .max_by(|a, b| a.1.total_cmp(b.1))
                        .expect("a particle set is not empty");
                    b.check_support(
                        || format!("the smoothing length of particle {j}"),
                        Some(("particle", j)),
                        h,
                        support * h,
                    )?;
                }
                // Per target, at evaluation (`check_adaptive_support`).
                _ => {}
            }
        }
        let rows = config.kept_rows(dim)?;
        if let Backend::FastGauss { tolerance } = config.backend {
            if particles.periodic_box().is_some() {
                return Err(Error::FastGaussConflict {
                    with: Param::PeriodicBox,
                    what: "periodic boxes",
                });
            }
            crate::fast_gauss::plan_for_order(tolerance, dim, config.order)?;
        }
        let mut spec = SystemSpec::new(kernel, config.order);
        spec.method = config.method;
        spec.backend = config.backend;
        spec.rcond_min = config.rcond_min;
        spec.rows = rows;
        spec.refine = config.refine;
        spec.lambda_max = config.lambda_max_for(&spec);
        // On by default where the path can compute it and it judges a correction: the fast Gauss
        // transform forms no weights (`Config::check` refused an explicit request), and plain SPH
        // (whose weights are the kernel's rows) computes it only when asked.
        let asked = config.amplification_asked || config.lambda_max.is_some();
        spec.amplification = config.amplification
            && match (config.backend, config.method) {
                (Backend::FastGauss { .. }, _) => false,
                (_, Method::PlainSph) => asked,
                _ => true,
            };
        spec.fit_ratio_max = config.fit_ratio_max_or_default();
        let path = Path::of(&config, dim);
        // The pipeline runs generated code only; `Path::of` reads that off the configuration.
        debug_assert!(!matches!(path, Path::Pipeline { .. }) || spec.uses_generated_code());
        Ok(Approximator {
            particles,
            config,
            spec,
            path,
        })
    }

    /// The evaluation path chosen for this configuration: the fused pipeline, per target or
    /// the fast Gauss transform ([`Path`]).
    pub fn path(&self) -> Path {
        self.path
    }

    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The per-target system specification.
    pub fn spec(&self) -> &SystemSpec {
        &self.spec
    }

    pub fn particles(&self) -> &ParticleSet {
        self.particles
    }

    /// The kept derivatives, docs/method.md §6 order.
    pub fn derivatives(&self) -> Vec<MultiIndex> {
        self.spec.kept()
    }

    /// Whether the systems run on generated code (otherwise on the reference path).
    pub fn uses_generated_code(&self) -> bool {
        self.spec.uses_generated_code()
    }

    /// The backends' view of this approximator.
    fn problem(&self) -> Problem<'_> {
        Problem {
            particles: self.particles,
            config: &self.config,
            spec: &self.spec,
        }
    }

    fn check_fields(&self, fields: &[&[f64]]) -> Result<(), Error> {
        check_fields(fields, self.particles.len())?;
        for v in &self.config.vectors {
            v.check(self.particles.dim(), Some(fields.len()))?;
        }
        Ok(())
    }

    pub(crate) fn targets(&self, targets: &[f64]) -> Result<Vec<[f64; 3]>, Error> {
        target_points(self.particles, targets)
    }

    /// In a periodic box with adaptive smoothing, refuses the first target whose support
    /// `R h` came out above half a period (docs/method.md §11), naming it. `scale(t)` is the
    /// target's `h`; a target that saw no particle formed no sum and is not refused.
    pub(crate) fn check_adaptive_support(&self, scales: impl Iterator<Item = (f64, usize)>) -> Result<(), Error> {
        let (Some(b), Smoothing::Adaptive { neighbours }) = (self.particles.periodic_box(), self.config.smoothing)
        else {
            return Ok(());
        };
        let support = self.spec.kernel.support_radius();
        for (t, (h, seen)) in scales.enumerate() {
            if seen > 0 {
                b.check_support(
                    || format!("the adaptive smoothing length of target {t} ({neighbours} neighbours)"),
                    Some(("target", t)),
                    h,
                    support * h,
                )?;
            }
        }
        Ok(())
    }

    /// Gathers the neighbourhood of `x` into `nb`.
    pub fn neighbourhood(&self, x: &[f64; 3], nb: &mut Neighbourhood) {
        self.problem().gather(x, nb, &mut GatherScratch::default());
    }

    /// Every kept derivative of every field at each target (row-major `n × dim` coordinates).
    pub fn evaluate(&self, targets: &[f64], fields: &[&[f64]]) -> Result<Evaluation, Error> {
        self.evaluate_with_progress(targets, fields, &|_| {})
    }

    /// [`Approximator::evaluate`] with the targets at the particles.
    pub fn evaluate_at_particles(&self, fields: &[&[f64]]) -> Result<Evaluation, Error> {
        let coords = self.particle_coordinates();
        self.evaluate(&coords, fields)
    }

    pub(crate) fn particle_coordinates(&self) -> Vec<f64> {
        let dim = self.particles.dim();
        self.particles
            .positions()
            .iter()
            .flat_map(|p| p[..dim].to_vec())
            .collect()
    }

    /// [`Approximator::evaluate`], calling `progress(done)` with the number of targets finished
    /// so far every few hundred targets (from any thread).
    pub fn evaluate_with_progress(
        &self,
        targets: &[f64],
        fields: &[&[f64]],
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<Evaluation, Error> {
        self.check_fields(fields)?;
        let targets = self.targets(targets)?;
        let mut eval = match self.path {
            Path::FastGauss { h, tolerance } => {
                let mut eval =
                    crate::eval::fast_gauss::evaluate(self.problem(), h, tolerance, &targets, fields, progress)?;
                self.check_columns(&mut eval);
                return Ok(eval);
            }
            Path::Pipeline { h } => crate::eval::pipeline::evaluate(self.problem(), h, &targets, fields, progress),
            Path::PerTarget => None,
        }
        .unwrap_or_else(|| chunks::per_target(self.problem(), &targets, fields, progress));
        self.check_adaptive_support((0..eval.len()).map(|t| (eval.scale(t), eval.neighbour_count(t))))?;
        if self.config.method == Method::Corrected && !matches!(self.config.smoothing, Smoothing::PerParticle) {
            retry::grow_support(self.problem(), &mut eval, &targets, fields);
        }
        if self.config.fallback == Fallback::LowerOrder && self.config.method == Method::Corrected {
            retry::lower_order(self.problem(), &mut eval, &targets, fields);
        }
        self.check_columns(&mut eval);
        Ok(eval)
    }

    /// Makes [`Status::NonFinite`] every ok target at which a column that sums derivatives
    /// ([`Config::columns`](struct.Config.html#structfield.columns), the Laplacian) is not
    /// finite for some field, though each part is: the sum is a number the caller reads
    /// ([`Column::value`]), and an overflowing result has no numbers (docs/method.md §9); the same
    /// for the columns of each vector ([`Config::vector_columns`](struct.Config.html#structfield.vector_columns),
    /// docs/method.md §11). The target keeps its rcond, as any overflow found after the solve does.
    fn check_columns(&self, eval: &mut Evaluation) {
        let dim = self.particles.dim();
        let sums: Vec<Column> = match &self.config.columns {
            Some(columns) => columns.iter().copied().filter(|c| c.parts(dim).len() > 1).collect(),
            None => Vec::new(),
        };
        let vectors = &self.config.vectors;
        let vector_columns = &self.config.vector_columns;
        if sums.is_empty() && (vectors.is_empty() || vector_columns.is_empty()) {
            return;
        }
        let overflowing: Vec<usize> = (0..eval.len())
            .into_par_iter()
            .filter(|&t| {
                (0..eval.n_fields()).any(|f| {
                    sums.iter()
                        .any(|c| c.value(eval, dim, t, f).is_some_and(|v| !v.is_finite()))
                }) || vectors.iter().any(|v| {
                    vector_columns
                        .iter()
                        .any(|c| c.sum(eval, dim, t, v).is_some_and(|x| !x.is_finite()))
                })
            })
            .collect();
        let width = eval.n_fields * eval.derivatives.len();
        for t in overflowing {
            eval.outcomes[t].status = Status::NonFinite;
            eval.values[t * width..(t + 1) * width].fill(0.0);
        }
    }

    /// Stencil weights (docs/method.md §5) at each target, for the kept derivatives. Not on the
    /// fast-Gauss backend, which forms no per-neighbour weights.
    pub fn stencils(&self, targets: &[f64]) -> Result<Stencils, Error> {
        if let Path::FastGauss { .. } = self.path {
            return Err(Error::FastGaussUnsupported {
                what: "stencils (it forms no per-neighbour weights)",
            });
        }
        let targets = self.targets(targets)?;
        let stencils = Stencils::build(self.problem(), &targets);
        self.check_adaptive_support((0..stencils.len()).map(|t| (stencils.scale(t), stencils.neighbour_count(t))))?;
        Ok(stencils)
    }

    /// [`Approximator::stencils`] with the targets at the particles.
    pub fn stencils_at_particles(&self) -> Result<Stencils, Error> {
        let coords = self.particle_coordinates();
        self.stencils(&coords)
    }
}
