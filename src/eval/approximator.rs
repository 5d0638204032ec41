//! The public entry point: a particle set, a configuration, and evaluation of fields or stencils
//! at many targets in parallel.

pub use crate::eval::config::{Config, Fallback, MAX_ORDER, Support};
pub use crate::eval::path::Path;

use crate::error::{Error, Param};
use crate::eval::evaluation::Evaluation;
use crate::eval::request::Column;
use crate::eval::stencil::Stencils;
use crate::kernel::Kernel;
use crate::multi_index::{self, MultiIndex};
use crate::search::neighbourhood::{self, GatherScratch, Neighbourhood, Smoothing};
use crate::search::particles::{self, ParticleSet};
use crate::solve::system::{self, Backend, Method, Outcome, SystemSpec, Workspace};
use crate::status::Status;
use rayon::prelude::*;

/// Targets handed to one worker at a time.
const CHUNK: usize = 256;

/// One chunk of targets and its output slices, as the parallel loop hands them out.
type ChunkItem<'a> = (
    usize,
    (
        ((&'a mut [Outcome], Option<&'a mut [f64]>), &'a mut [f64]),
        &'a mut [u32],
    ),
);

/// Every field has one finite value per particle: the first that does not names the field and the
/// particle. Shared by the approximator and [`Stencils::apply`].
pub(crate) fn check_fields(fields: &[&[f64]], particles: usize) -> Result<(), Error> {
    for (f, field) in fields.iter().enumerate() {
        if field.len() != particles {
            return Err(Error::Length {
                what: format!("field {f}"),
                expected: particles,
                found: field.len(),
            });
        }
        if let Some((index, &value)) = field.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(Error::NonFinite {
                what: format!("the value of field {f}"),
                item: "particle",
                index,
                value,
            });
        }
    }
    Ok(())
}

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
        spec.amplification = config.amplification;
        let path = Path::choose(&config, &spec);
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

    fn check_fields(&self, fields: &[&[f64]]) -> Result<(), Error> {
        check_fields(fields, self.particles.len())?;
        for v in &self.config.vectors {
            v.check(self.particles.dim(), Some(fields.len()))?;
        }
        Ok(())
    }

    pub(crate) fn targets(&self, targets: &[f64]) -> Result<Vec<[f64; 3]>, Error> {
        let dim = self.particles.dim();
        if !targets.len().is_multiple_of(dim) {
            return Err(Error::TargetDimension {
                expected: dim,
                found: targets.len() % dim,
            });
        }
        let mut points = particles::points(dim, targets, "target")?;
        if let Some(b) = self.particles.periodic_box() {
            // A target stands for its images; the searches want the one in the box.
            points.iter_mut().for_each(|x| b.wrap_point(x));
        }
        Ok(points)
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
        neighbourhood::gather(
            self.particles,
            self.spec.kernel.support_radius(),
            self.config.smoothing,
            x,
            nb,
            &mut GatherScratch::default(),
        );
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
                let mut eval = crate::eval::fast_gauss::evaluate(self, h, tolerance, &targets, fields, progress)?;
                self.check_columns(&mut eval);
                return Ok(eval);
            }
            Path::Pipeline { h } => crate::eval::pipeline::evaluate(self, h, &targets, fields, progress),
            Path::PerTarget => None,
        }
        .unwrap_or_else(|| self.evaluate_per_target(&targets, fields, progress));
        self.check_adaptive_support((0..eval.len()).map(|t| (eval.scale(t), eval.neighbour_count(t))))?;
        if self.config.method == Method::Corrected && !matches!(self.config.smoothing, Smoothing::PerParticle) {
            self.grow_support(&mut eval, &targets, fields);
        }
        if self.config.fallback == Fallback::LowerOrder && self.config.method == Method::Corrected {
            self.lower_order(&mut eval, &targets, fields);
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

    /// The general path: one gathered neighbourhood and one `system::solve` per target.
    fn evaluate_per_target(
        &self,
        targets: &[[f64; 3]],
        fields: &[&[f64]],
        progress: &(dyn Fn(usize) + Sync),
    ) -> Evaluation {
        let n = targets.len();
        let width = fields.len() * self.spec.rows.len();
        let mut values = vec![0.0; n * width];
        let mut outcomes = vec![
            Outcome {
                status: crate::Status::Ok,
                rcond: None,
                lambda: None,
            };
            n
        ];
        let mut scales = vec![0.0; n];
        let mut counts = vec![0u32; n];
        let done = std::sync::atomic::AtomicUsize::new(0);
        let run_chunk = |(c, (((outs, vals), scs), cnts)): ChunkItem<'_>,
                         state: &mut (Workspace, Neighbourhood, GatherScratch)| {
            let (ws, nb, scratch) = state;
            let mut empty: [f64; 0] = [];
            let vals = vals.map_or(&mut empty[..], |v| v);
            for (i, outcome) in outs.iter_mut().enumerate() {
                let x = &targets[c * CHUNK + i];
                neighbourhood::gather(
                    self.particles,
                    self.spec.kernel.support_radius(),
                    self.config.smoothing,
                    x,
                    nb,
                    scratch,
                );
                let out = &mut vals[i * width..(i + 1) * width];
                *outcome = system::solve_checked(nb, &self.spec, fields, ws, out);
                scs[i] = nb.scale;
                cnts[i] = nb.len() as u32;
            }
            let total = done.fetch_add(outs.len(), std::sync::atomic::Ordering::Relaxed) + outs.len();
            progress(total);
        };
        let init = || (Workspace::default(), Neighbourhood::default(), GatherScratch::default());
        let val_chunks: Vec<Option<&mut [f64]>> = if width == 0 {
            (0..n.div_ceil(CHUNK)).map(|_| None).collect()
        } else {
            values.chunks_mut(CHUNK * width).map(Some).collect()
        };
        outcomes
            .par_chunks_mut(CHUNK)
            .zip(val_chunks)
            .zip(scales.par_chunks_mut(CHUNK))
            .zip(counts.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each_init(init, |state, item| run_chunk(item, state));
        Evaluation {
            derivatives: self.spec.kept(),
            n_fields: fields.len(),
            values,
            outcomes,
            scales,
            neighbours: counts,
            order: self.config.order,
            order_used: None,
        }
    }

    /// [`Support::Adaptive`]: re-solves the targets that failed for lack of neighbours, of
    /// conditioning or of stability with larger smoothing lengths, one gather and
    /// `system::solve` per target and factor (they are few; the targets that were ok are not
    /// touched).
    fn grow_support(&self, eval: &mut Evaluation, targets: &[[f64; 3]], fields: &[&[f64]]) {
        let factors = self.config.support.factors();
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
        let width = fields.len() * self.spec.rows.len();
        let support = self.spec.kernel.support_radius();
        let init = || (Workspace::default(), Neighbourhood::default(), GatherScratch::default());
        let cured: Vec<(usize, Outcome, Vec<f64>, f64, u32)> = failed
            .par_iter()
            .map_init(init, |(ws, nb, scratch), &t| {
                // The target's own h: the fixed one, or the adaptive one its neighbours gave.
                let h0 = match self.config.smoothing {
                    Smoothing::Fixed(h) => h,
                    _ => {
                        neighbourhood::gather(self.particles, support, self.config.smoothing, &targets[t], nb, scratch);
                        nb.scale
                    }
                };
                let mut out = vec![0.0; width];
                for &f in &factors {
                    // In a periodic box the support may not grow past half the box (docs/method.md §11).
                    if let Some(b) = self.particles.periodic_box()
                        && b.check_support(String::new, None, h0 * f, support * h0 * f).is_err()
                    {
                        break;
                    }
                    let smoothing = Smoothing::Fixed(h0 * f);
                    neighbourhood::gather(self.particles, support, smoothing, &targets[t], nb, scratch);
                    let outcome = system::solve_checked(nb, &self.spec, fields, ws, &mut out);
                    if outcome.status.is_ok() {
                        return Some((t, outcome, out, nb.scale, nb.len() as u32));
                    }
                }
                None
            })
            .flatten()
            .collect();
        for (t, outcome, row, scale, count) in cured {
            eval.outcomes[t] = outcome;
            eval.values[t * width..(t + 1) * width].copy_from_slice(&row);
            eval.scales[t] = scale;
            eval.neighbours[t] = count;
        }
    }

    /// [`Fallback::LowerOrder`]: re-solves the targets that failed for lack of neighbours or of
    /// conditioning at lower orders, one `system::solve` per target and order (they are few; the
    /// targets that were ok are not touched).
    fn lower_order(&self, eval: &mut Evaluation, targets: &[[f64; 3]], fields: &[&[f64]]) {
        let failed: Vec<usize> = (0..eval.len())
            .filter(|&t| matches!(eval.status(t), Status::IllConditioned | Status::TooFewNeighbours))
            .collect();
        if failed.is_empty() {
            return;
        }
        let dim = self.particles.dim();
        let kept = self.spec.kept();
        // Per lower order: its spec (keeping the kept derivatives that exist at that order) and
        // where each of its rows goes among the kept derivatives.
        let lower: Vec<(u32, SystemSpec, Vec<usize>)> = (0..self.config.order)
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
                let mut spec = SystemSpec::new(Kernel::new(self.config.kernel, dim, k).ok()?, k);
                spec.method = self.spec.method;
                spec.backend = self.spec.backend;
                spec.rcond_min = self.spec.rcond_min;
                spec.lambda_max = self.config.lambda_max_for(&spec);
                spec.amplification = self.spec.amplification;
                spec.refine = self.spec.refine;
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
        let rescued: Vec<(usize, u32, Outcome, Vec<f64>)> = failed
            .par_iter()
            .map_init(init, |(ws, nb, scratch, out), &t| {
                let support = self.spec.kernel.support_radius();
                neighbourhood::gather(self.particles, support, self.config.smoothing, &targets[t], nb, scratch);
                for (k, spec, positions) in &lower {
                    out.clear();
                    out.resize(nf * spec.rows.len(), 0.0);
                    let outcome = system::solve_checked(nb, spec, fields, ws, out);
                    if outcome.status.is_ok() {
                        // Derivatives above order k stay 0 and are never shown (`Evaluation::get`).
                        let mut row = vec![0.0; nf * width];
                        for f in 0..nf {
                            for (i, &p) in positions.iter().enumerate() {
                                row[f * width + p] = out[f * spec.rows.len() + i];
                            }
                        }
                        return Some((t, *k, outcome, row));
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
            .get_or_insert_with(|| vec![self.config.order; targets.len()]);
        for (t, k, outcome, row) in rescued {
            order_used[t] = k;
            eval.outcomes[t] = outcome;
            eval.values[t * nf * width..(t + 1) * nf * width].copy_from_slice(&row);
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
        let stencils = Stencils::build(self, &targets);
        self.check_adaptive_support((0..stencils.len()).map(|t| (stencils.scale(t), stencils.neighbour_count(t))))?;
        Ok(stencils)
    }

    /// [`Approximator::stencils`] with the targets at the particles.
    pub fn stencils_at_particles(&self) -> Result<Stencils, Error> {
        let coords = self.particle_coordinates();
        self.stencils(&coords)
    }
}
