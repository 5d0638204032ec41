//! What to compute ([`Config`], with [`Support`] and [`Fallback`]) and [`Config::check`], every
//! refusal that needs neither the particles nor their dimension. `Approximator::new` runs it
//! first and then the checks against the particle set (`approximator.rs`).

use crate::error::{Error, Param};
use crate::eval::request::{Column, Request, Vector, VectorColumn};
use crate::kernel::KernelKind;
use crate::multi_index::{self, MultiIndex};
use crate::search::neighbourhood::Smoothing;
use crate::solve::refine::Refinement;
use crate::solve::system::{self, Backend, DEFAULT_RCOND_MIN, Method, SystemSpec};

/// The highest order accepted (`M = 286` unknowns in 3-D); generated code covers the orders used
/// in practice and the reference path the rest.
pub const MAX_ORDER: u32 = 10;

/// What to compute: kernel, order, smoothing length, method and thresholds.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct Config {
    pub kernel: KernelKind,
    pub order: u32,
    pub smoothing: Smoothing,
    pub method: Method,
    pub backend: Backend,
    /// Targets whose `1/κ₁(Â)` is below this are [`crate::Status::IllConditioned`].
    pub rcond_min: f64,
    /// Where [`Config::amplification`](struct.Config.html#structfield.amplification) is on,
    /// targets whose amplification indicator `Λ̂` (docs/method.md §10) is above this are
    /// [`crate::Status::UnstableStencil`]. `None` (the default): [`system::default_lambda_max`] of
    /// the highest kept derivative order, `10^{m+1}`; `Some(f64::INFINITY)` reports `Λ̂` without
    /// judging it. Must be positive (the value row alone has `Λ̂ ≥ 1`: its weights sum to 1).
    pub lambda_max: Option<f64>,
    /// Compute the amplification indicator `Λ̂` at every target and judge it against
    /// `lambda_max` (on by default, where the path can compute it: the fast Gauss transform forms
    /// no per-neighbour weights and leaves it off unless asked, which it refuses; its cost is in
    /// docs/performance.md, "The amplification indicator"). Off
    /// ([`Config::amplification`](Config::amplification())`(false)`), no target is judged by `Λ̂`,
    /// [`Evaluation::lambda`](crate::Evaluation::lambda) is `None` and so is the error estimate
    /// of the top-degree derivatives.
    pub amplification: bool,
    /// Whether `amplification` was asked for ([`Config::amplification`](Config::amplification())
    /// or [`Config::lambda_max`](Config::lambda_max())) rather than left at its default: a path
    /// that cannot compute `Λ̂` refuses only a request.
    pub(crate) amplification_asked: bool,
    /// Targets whose fit ratio ([`Evaluation::fit_ratio`](crate::Evaluation::fit_ratio),
    /// docs/method.md §12) is above this are [`crate::Status::UnstableStencil`]. `None` (the
    /// default): [`system::DEFAULT_FIT_RATIO_MAX`]. Must be positive; `f64::INFINITY` judges
    /// nothing.
    pub fit_ratio_max: Option<f64>,
    /// The derivatives to keep (`None`: all up to `order`).
    pub derivatives: Option<Vec<MultiIndex>>,
    /// The columns the caller reads ([`crate::Request::columns`], [`Column::value`]; `None`: one
    /// per kept derivative). A column that sums derivatives (the Laplacian) is checked like a
    /// derivative: where the sum overflows `f64` though every part is finite, the target is
    /// [`Status::NonFinite`](crate::Status::NonFinite) and has no numbers (docs/method.md §9).
    /// Every part of every column must
    /// be kept.
    pub columns: Option<Vec<Column>>,
    /// The vector fields among the fields (docs/method.md §11): each names `dim` fields of an
    /// evaluation, its components in axis order. Checked when the `Approximator` is built (one
    /// component per axis, no field twice) and at evaluation (every component among the fields).
    pub vectors: Vec<Vector>,
    /// The columns the caller reads per vector ([`crate::Request::vector_columns`],
    /// [`VectorColumn::value`]): where one overflows `f64` though every term is finite, the
    /// target is [`Status::NonFinite`](crate::Status::NonFinite), as for
    /// [`Config::columns`](struct.Config.html#structfield.columns).
    /// Every term must be kept; a vector column needs at least one vector.
    pub vector_columns: Vec<VectorColumn>,
    /// One step of iterative refinement per solve ([`Refinement`]; off by default):
    /// [`Refinement::Compensated`] refines the solve of the assembled system,
    /// [`Refinement::Data`] the fit to the data (docs/stability.md, "Accuracy helpers"). Applies to
    /// [`Approximator::evaluate`](crate::Approximator::evaluate), not to stencils; plain SPH has
    /// no system to refine.
    pub refine: Refinement,
    /// What to do with targets that fail at `order` ([`Fallback::None`] by default).
    pub fallback: Fallback,
    /// Whether a failing target may see more particles ([`Support::Fixed`] by default).
    pub support: Support,
}

/// The cure at boundaries (docs/stability.md, "Adaptive support"): a target that is
/// `too_few_neighbors`, `ill_conditioned` or `unstable_stencil` is solved again with a larger
/// smoothing length, `h · growth^i` for `i = 1, 2, …` while `growth^i ≤ max_factor`, and keeps the
/// first that is `ok` ([`Evaluation::scale`](crate::Evaluation::scale) is then the `h` used). A
/// wider support sees more
/// particles, which is what a target at a face or corner lacks; it also widens the truncation
/// error by `growth^{i(k+1)}`, which is why it is opt-in and bounded.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[non_exhaustive]
pub enum Support {
    /// One smoothing length per target, as the [`Smoothing`] says (the default).
    #[default]
    Fixed,
    /// Grow `h` at failing targets, by `growth > 1` per step up to `max_factor` times the original
    /// (`Support::adaptive()`: 1.25 and 2). Applies to [`Smoothing::Fixed`] and
    /// [`Smoothing::Adaptive`] (whose per-target `h` grows), to
    /// [`Approximator::evaluate`](crate::Approximator::evaluate) and
    /// not to plain SPH or stencils.
    Adaptive { growth: f64, max_factor: f64 },
}

impl Support {
    /// `Adaptive { growth: 1.25, max_factor: 2.0 }`: at most three retries (1.25, 1.5625, 1.95).
    pub fn adaptive() -> Support {
        Support::Adaptive {
            growth: 1.25,
            max_factor: 2.0,
        }
    }

    /// The factors to try, in order.
    pub(crate) fn factors(self) -> Vec<f64> {
        match self {
            Support::Fixed => Vec::new(),
            Support::Adaptive { growth, max_factor } => {
                let mut out = Vec::new();
                let mut f = growth;
                while f <= max_factor * (1.0 + 1e-12) && out.len() < 64 {
                    out.push(f);
                    f *= growth;
                }
                out
            }
        }
    }
}

/// What to do with a target whose system fails at the configured order.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum Fallback {
    /// Report the failure (the default, strict).
    #[default]
    None,
    /// Retry targets that are `ill_conditioned` or `too_few_neighbors` at order `k` at orders
    /// `k − 1, …, 0` (never below the lowest kept derivative), on the same neighbourhood, and keep
    /// the first that is `ok`: its status, rcond and derivatives, with the kept derivatives above
    /// it absent ([`Evaluation::order_used`](crate::Evaluation::order_used),
    /// [`Evaluation::get`](crate::Evaluation::get)). A target that fails at every
    /// order keeps its status at `k`. `non_finite` targets are not retried (a lower order would
    /// hide an overflow, not cure it). Applies to
    /// [`Approximator::evaluate`](crate::Approximator::evaluate), not to stencils,
    /// and not to plain SPH, whose only failure (no neighbour at all) no order cures.
    LowerOrder,
}

impl Config {
    /// Corrected SPH of order `order`, all derivatives, default threshold.
    pub fn new(kernel: KernelKind, order: u32, smoothing: Smoothing) -> Config {
        Config {
            kernel,
            order,
            smoothing,
            method: Method::Corrected,
            backend: Backend::Auto,
            rcond_min: DEFAULT_RCOND_MIN,
            lambda_max: None,
            amplification: true,
            amplification_asked: false,
            fit_ratio_max: None,
            derivatives: None,
            columns: None,
            vectors: Vec::new(),
            vector_columns: Vec::new(),
            refine: Refinement::None,
            fallback: Fallback::None,
            support: Support::Fixed,
        }
    }

    /// See [`Config::amplification`](struct.Config.html#structfield.amplification).
    pub fn amplification(mut self, on: bool) -> Config {
        self.amplification = on;
        self.amplification_asked = on;
        self
    }

    /// See [`Config::fit_ratio_max`](struct.Config.html#structfield.fit_ratio_max).
    pub fn fit_ratio_max(mut self, fit_ratio_max: f64) -> Config {
        self.fit_ratio_max = Some(fit_ratio_max);
        self
    }

    /// The threshold on the fit ratio: the configured one or the default.
    pub(crate) fn fit_ratio_max_or_default(&self) -> f64 {
        self.fit_ratio_max.unwrap_or(system::DEFAULT_FIT_RATIO_MAX)
    }

    /// See [`Support`].
    pub fn support(mut self, support: Support) -> Config {
        self.support = support;
        self
    }

    pub fn method(mut self, method: Method) -> Config {
        self.method = method;
        self
    }

    pub fn backend(mut self, backend: Backend) -> Config {
        self.backend = backend;
        self
    }

    pub fn rcond_min(mut self, rcond_min: f64) -> Config {
        self.rcond_min = rcond_min;
        self
    }

    /// See [`Config::lambda_max`](struct.Config.html#structfield.lambda_max); also turns the
    /// amplification indicator on.
    pub fn lambda_max(mut self, lambda_max: f64) -> Config {
        self.lambda_max = Some(lambda_max);
        self.amplification = true;
        self.amplification_asked = true;
        self
    }

    pub fn derivatives(mut self, derivatives: Vec<MultiIndex>) -> Config {
        self.derivatives = Some(derivatives);
        self
    }

    /// See [`Config::columns`](struct.Config.html#structfield.columns).
    pub fn columns(mut self, columns: Vec<Column>) -> Config {
        self.columns = Some(columns);
        self
    }

    /// See [`Config::vectors`](struct.Config.html#structfield.vectors) and
    /// [`Config::vector_columns`](struct.Config.html#structfield.vector_columns).
    pub fn vectors(mut self, vectors: Vec<Vector>, columns: Vec<VectorColumn>) -> Config {
        self.vectors = vectors;
        self.vector_columns = columns;
        self
    }

    /// See [`Config::refine`](struct.Config.html#structfield.refine); `true` means
    /// [`Refinement::Compensated`].
    pub fn refine(mut self, refine: impl Into<Refinement>) -> Config {
        self.refine = refine.into();
        self
    }

    pub fn fallback(mut self, fallback: Fallback) -> Config {
        self.fallback = fallback;
        self
    }

    /// Every refusal that needs neither particles nor their dimension: the order (at most
    /// [`MAX_ORDER`], at most the kernel's smoothness), a fixed `h` finite and > 0, `rcond_min` in
    /// [0, 1), `lambda_max` > 0, `fit_ratio_max` > 0, an adaptive support's growth and limit, vector columns without
    /// vectors, and what the fast-Gauss backend admits (tolerance, kernel, order, and none of the
    /// options it cannot serve). [`Approximator::new`](crate::Approximator::new) runs it first;
    /// [`Error::parameter`] names the culprit.
    pub fn check(&self) -> Result<(), Error> {
        if self.order > MAX_ORDER {
            return Err(Error::OrderTooHigh {
                order: self.order,
                max: MAX_ORDER,
            });
        }
        if let Some(smoothness) = self.kernel.smoothness()
            && self.order > smoothness
        {
            return Err(Error::OrderAboveSmoothness {
                kernel: self.kernel.name(),
                order: self.order,
                smoothness,
            });
        }
        if let Smoothing::Fixed(h) = self.smoothing
            && !(h.is_finite() && h > 0.0)
        {
            return Err(Error::BadSmoothingLength { value: h });
        }
        if !(0.0..1.0).contains(&self.rcond_min) {
            return Err(Error::BadThreshold { value: self.rcond_min });
        }
        if let Support::Adaptive { growth, max_factor } = self.support
            && !(growth > 1.0 && growth.is_finite() && max_factor >= growth && max_factor.is_finite())
        {
            return Err(Error::BadSupportGrowth { growth, max_factor });
        }
        if let Some(value) = self.lambda_max
            && (value.is_nan() || value <= 0.0)
        {
            return Err(Error::BadLambdaThreshold { value });
        }
        if let Some(value) = self.fit_ratio_max
            && (value.is_nan() || value <= 0.0)
        {
            return Err(Error::BadFitRatioThreshold { value });
        }
        if let Some(column) = self.vector_columns.first()
            && self.vectors.is_empty()
        {
            return Err(Error::NeedsVector {
                name: column.operator().into(),
            });
        }
        if let Backend::FastGauss { tolerance } = self.backend {
            self.check_fast_gauss(tolerance)?;
        }
        Ok(())
    }

    /// What `Backend::FastGauss` needs of the configuration (docs/fast-gauss.md, "What it
    /// serves"): a tolerance in (0, 1), the uncut Gaussian, an order it serves, a fixed `h`, and
    /// none of the options that need per-neighbour weights. Whether it serves the order at that
    /// tolerance depends on the dimension, and periodic boxes on the particles: both are checked
    /// by `Approximator::new`.
    fn check_fast_gauss(&self, tolerance: f64) -> Result<(), Error> {
        crate::fast_gauss::check_tolerance(tolerance)?;
        if self.kernel != KernelKind::GaussianUncut {
            return Err(Error::FastGaussKernel {
                kernel: self.kernel.name(),
                hint: crate::fast_gauss::kernel_hint(self.kernel),
            });
        }
        crate::fast_gauss::check_order(self.order, tolerance)?;
        let conflict = |with, what| Err(Error::FastGaussConflict { with, what });
        match self.smoothing {
            Smoothing::Fixed(_) => {}
            Smoothing::Adaptive { .. } => return conflict(Param::Neighbours, crate::fast_gauss::ONE_WIDTH_ONLY),
            _ => return conflict(Param::SmoothingLengths, crate::fast_gauss::ONE_WIDTH_ONLY),
        }
        if self.method != Method::Corrected {
            return conflict(Param::Method, "plain SPH (it serves the corrected method)");
        }
        if self.amplification && (self.amplification_asked || self.lambda_max.is_some()) {
            let with = if self.lambda_max.is_some() {
                Param::LambdaMax
            } else {
                Param::Amplification
            };
            return conflict(with, "the amplification indicator (it forms no per-neighbour weights)");
        }
        if self.fit_ratio_max.is_some() {
            return conflict(Param::FitRatioMax, "the fit ratio (it forms no residuals at the neighbours)");
        }
        if self.refine != Refinement::None {
            return conflict(Param::Refine, "iterative refinement");
        }
        if self.fallback != Fallback::None {
            return conflict(Param::Fallback, "the lower-order fallback");
        }
        if self.support != Support::Fixed {
            return conflict(Param::Support, "adaptive support");
        }
        Ok(())
    }

    /// The rows of the system to keep (positions among `multi_index::up_to(dim, order)`),
    /// checking what needs the dimension: every kept derivative exists at the order, every part
    /// of every column and every term of every vector column is kept, each vector has one
    /// component per axis.
    pub(crate) fn kept_rows(&self, dim: usize) -> Result<Vec<usize>, Error> {
        let all = multi_index::up_to(dim, self.order);
        let rows = match &self.derivatives {
            None => (0..all.len()).collect(),
            Some(wanted) => wanted
                .iter()
                .map(|alpha| {
                    all.iter().position(|a| a == alpha).ok_or_else(|| Error::BadDerivative {
                        name: format!("{} (order {} is above {})", alpha.letters(), alpha.degree(), self.order),
                        dim,
                    })
                })
                .collect::<Result<Vec<usize>, _>>()?,
        };
        let kept: Vec<MultiIndex> = rows.iter().map(|&r| all[r]).collect();
        let not_kept = |alpha: MultiIndex, column: String| Error::BadDerivative {
            name: format!("{} (column {column} needs it and it is not kept)", alpha.letters()),
            dim,
        };
        for column in self.columns.iter().flatten() {
            if let Some(alpha) = column.parts(dim).into_iter().find(|a| !kept.contains(a)) {
                return Err(not_kept(alpha, column.name("f")));
            }
        }
        for v in &self.vectors {
            v.check(dim, None)?;
        }
        for column in &self.vector_columns {
            column.check(dim)?;
            if let Some((_, alpha, _)) = column.terms(dim).into_iter().find(|t| !kept.contains(&t.1)) {
                return Err(not_kept(alpha, column.name(self.vectors[0].name(), dim)));
            }
        }
        Ok(rows)
    }

    /// The threshold on `Λ̂` for `spec`'s kept rows: the configured one, or the default of the
    /// highest kept order.
    pub(crate) fn lambda_max_for(&self, spec: &SystemSpec) -> f64 {
        self.lambda_max.unwrap_or_else(|| {
            let highest = spec.kept().iter().map(|a| a.degree()).max().unwrap_or(0);
            system::default_lambda_max(highest)
        })
    }
}

// `Request`'s constructors of a `Config` live here, so that request.rs, below the configuration,
// does not import it.
impl Request {
    /// A [`Config`] that keeps only the requested rows, at [`Request::order_with`]`(order)`, and
    /// knows the columns: a target whose Laplacian overflows `f64` is `non_finite`
    /// ([`Config::columns`](crate::Config#structfield.columns)). A request with a vector operator
    /// needs its vectors: [`Request::config_with_vectors`].
    pub fn config(
        &self,
        kernel: KernelKind,
        order: Option<u32>,
        smoothing: Smoothing,
        dim: usize,
    ) -> Result<Config, Error> {
        self.config_with_vectors(kernel, order, smoothing, dim, Vec::new())
    }

    /// [`Request::config`] for fields among which `vectors` are vector fields: the vector
    /// operators asked for get columns per vector, and a target where one overflows `f64` is
    /// `non_finite` ([`Config::vector_columns`](crate::Config#structfield.vector_columns)). A
    /// vector operator without any vector is an [`Error::NeedsVector`]; vectors without a vector
    /// operator are only checked.
    ///
    /// ```
    /// use ksph::{KernelKind, Request, Smoothing, Vector};
    /// let r: Request = "divergence,curl".parse()?;
    /// let vel = Vector::new("vel", &[0, 1]);
    /// let config = r.config_with_vectors(KernelKind::WendlandC4, None, Smoothing::Fixed(0.1), 2,
    /// vec![vel])?;
    /// assert_eq!(config.order, 1);
    /// let names: Vec<String> = config.vector_columns.iter().map(|c| c.name("vel", 2)).collect();
    /// assert_eq!(names, ["vel_divergence", "vel_curl"]);
    /// # Ok::<(), ksph::Error>(())
    /// ```
    pub fn config_with_vectors(
        &self,
        kernel: KernelKind,
        order: Option<u32>,
        smoothing: Smoothing,
        dim: usize,
        vectors: Vec<Vector>,
    ) -> Result<Config, Error> {
        let order = self.order_with(order)?;
        let vector_columns = self.vector_columns(dim)?;
        if let (Some(q), true) = (self.vector_operator(), vectors.is_empty()) {
            return Err(Error::NeedsVector { name: q.name() });
        }
        for v in &vectors {
            v.check(dim, None)?;
        }
        Ok(Config::new(kernel, order, smoothing)
            .derivatives(self.derivatives(dim)?)
            .columns(self.columns(dim)?)
            .vectors(vectors, vector_columns))
    }
}
