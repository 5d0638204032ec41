//! The result of evaluating fields at targets: every kept derivative of every field, with a
//! status and a reciprocal condition number per target.

use crate::multi_index::MultiIndex;
use crate::solve::system::Outcome;
use crate::status::Status;

/// Values and derivatives at many targets. A target that is not [`Status::Ok`] has no numbers:
/// every accessor returns `None` for it.
#[derive(Clone, Debug)]
pub struct Evaluation {
    pub(crate) derivatives: Vec<MultiIndex>,
    pub(crate) n_fields: usize,
    /// `values[(t * n_fields + f) * derivatives.len() + i]`; zero where the target failed.
    pub(crate) values: Vec<f64>,
    /// The error estimate (docs/method.md §12), laid out like `values`; NaN where there is none.
    pub(crate) estimates: Vec<f64>,
    pub(crate) outcomes: Vec<Outcome>,
    /// The scaling length `H` of each target (its smoothing length for fixed or adaptive `h`).
    pub(crate) scales: Vec<f64>,
    pub(crate) neighbours: Vec<u32>,
    /// The configured order `k`.
    pub(crate) order: u32,
    /// The order each target was solved at, when [`crate::Fallback::LowerOrder`] lowered any
    /// (`None`: every target at `order`).
    pub(crate) order_used: Option<Vec<u32>>,
}

impl Evaluation {
    /// The one constructor: `values` and the error estimates are `(target, field,
    /// derivative)`-major (the estimates NaN where there is none), every target at `order` (the
    /// lower-order fallback records its own orders afterwards).
    pub(crate) fn new(
        derivatives: Vec<MultiIndex>,
        n_fields: usize,
        (values, estimates): (Vec<f64>, Vec<f64>),
        outcomes: Vec<Outcome>,
        scales: Vec<f64>,
        neighbours: Vec<u32>,
        order: u32,
    ) -> Evaluation {
        debug_assert_eq!(values.len(), outcomes.len() * n_fields * derivatives.len());
        debug_assert_eq!(estimates.len(), values.len());
        debug_assert!(scales.len() == outcomes.len() && neighbours.len() == outcomes.len());
        Evaluation {
            derivatives,
            n_fields,
            values,
            estimates,
            outcomes,
            scales,
            neighbours,
            order,
            order_used: None,
        }
    }

    /// `self` with the order each target was solved at (`order_used[t] < order` where the
    /// lower-order fallback rescued target `t`); kept only if some target is below `order`. For
    /// the distributed layer, which receives the orders with the values.
    #[cfg(feature = "mpi")]
    pub(crate) fn with_orders_used(mut self, order_used: Vec<u32>) -> Evaluation {
        debug_assert_eq!(order_used.len(), self.outcomes.len());
        self.order_used = order_used.iter().any(|&k| k < self.order).then_some(order_used);
        self
    }

    /// Number of targets.
    pub fn len(&self) -> usize {
        self.outcomes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.outcomes.is_empty()
    }

    pub fn n_fields(&self) -> usize {
        self.n_fields
    }

    /// The kept derivatives, docs/method.md §6 order.
    pub fn derivatives(&self) -> &[MultiIndex] {
        &self.derivatives
    }

    pub fn status(&self, target: usize) -> Status {
        self.outcomes[target].status
    }

    /// `1/κ₁(Â)` of the target's system (0 when it could not be formed); `None` for plain SPH.
    pub fn rcond(&self, target: usize) -> Option<f64> {
        self.outcomes[target].rcond
    }

    /// The amplification indicator `Λ̂ = max_α H^{|α|} Σ_j |φ_{αj}|` of the target's stencil over
    /// the kept derivatives (docs/method.md §10): how much its weights can amplify errors in the
    /// data and the truncation error. Dimensionless; on healthy stencils below about `1.5 · 10^m`
    /// for a highest kept order `m` (docs/stability.md); above
    /// [`crate::Config::lambda_max`] the target is [`Status::UnstableStencil`]. `None` where no
    /// weights exist (too few neighbours, a singular or ill-conditioned system) and unless
    /// [`crate::Config::amplification`](crate::Config#structfield.amplification) is on.
    pub fn lambda(&self, target: usize) -> Option<f64> {
        self.outcomes[target].lambda
    }

    /// The fit ratio of the target (docs/method.md §12, [`Outcome::fit_ratio`]): the
    /// kernel-weighted RMS residual of the order-`k` fit at the neighbours over that of the
    /// order-`(k−1)` fit on the same neighbours (each floored at the rounding level
    /// `(n + 4M) ε κ₁ max_j|f_j|`), the largest over the fields. Below 1 where the higher order
    /// fits its own data better; above [`crate::Config::fit_ratio_max`] the target is
    /// [`Status::UnstableStencil`]. `None` at order 0, for plain SPH, on the fast Gauss path,
    /// without fields and where the system was not solved.
    pub fn fit_ratio(&self, target: usize) -> Option<f64> {
        self.outcomes[target].fit_ratio
    }

    /// The error estimate of kept derivative `i` of `field` at `target`, in the derivative's
    /// units (docs/method.md §12): for `|α| < k`, `|D^α f_k − D^α f_{k−1}|`, the difference of the
    /// order-`k` result and the order-`(k−1)` one on the same neighbours, kernel and `h` (an
    /// estimate of the lower order's error, so pessimistic for order `k` where the data are
    /// smooth); for `|α| = k` (no lower-order twin), `Λ̂_α max_j |r_j| / H^{|α|}`, the row's
    /// amplification times the largest residual of the order-`k` fit at the neighbours. `None`
    /// where [`Evaluation::get`] is `None`, for plain SPH, for `|α| = k` where `Λ̂` is not computed
    /// (it is off, or the fast Gauss path) and where the order-`(k−1)` block is singular.
    /// docs/stability.md ("The error estimate") measures how often the true error is within 10×.
    pub fn error_estimate(&self, target: usize, field: usize, i: usize) -> Option<f64> {
        self.get(target, field, i)?;
        let w = self.derivatives.len();
        let e = self.estimates[(target * self.n_fields + field) * w + i];
        e.is_finite().then_some(e)
    }

    /// [`Evaluation::error_estimate`] of `D^α f` of `field` at `target`, or `None` where `α` was
    /// not kept or there is no estimate.
    pub fn derivative_error_estimate(&self, target: usize, field: usize, alpha: MultiIndex) -> Option<f64> {
        let i = self.derivatives.iter().position(|&a| a == alpha)?;
        self.error_estimate(target, field, i)
    }

    /// Every error estimate as one array laid out like [`Evaluation::into_values`], NaN wherever
    /// [`Evaluation::error_estimate`] is `None`.
    pub fn error_estimates(&self) -> Vec<f64> {
        let w = self.derivatives.len();
        let mut all = self.estimates.clone();
        for (k, e) in all.iter_mut().enumerate() {
            let (target, i) = (k / (w * self.n_fields).max(1), k % w.max(1));
            if self.get(target, 0, i).is_none() || !e.is_finite() {
                *e = f64::NAN;
            }
        }
        all
    }

    /// The scaling length `H` of the target's system.
    pub fn scale(&self, target: usize) -> f64 {
        self.scales[target]
    }

    /// How many particles the target's kernel saw.
    pub fn neighbour_count(&self, target: usize) -> usize {
        self.neighbours[target] as usize
    }

    /// The order whose system gave the target its status, rcond and numbers: the configured
    /// order, or the lower order at which [`crate::Fallback::LowerOrder`] solved it. A target
    /// that failed at every order reports the configured order (and its status there).
    pub fn order_used(&self, target: usize) -> u32 {
        self.order_used.as_ref().map_or(self.order, |o| o[target])
    }

    /// How many targets were solved at an order below the configured one (by the fallback).
    pub fn lower_order_count(&self) -> usize {
        self.order_used
            .as_ref()
            .map_or(0, |o| o.iter().filter(|&&k| k < self.order).count())
    }

    /// All kept derivatives of `field` at `target`, or `None` if the target failed or (after a
    /// fallback to a lower order) some kept derivative is above the order used; then
    /// [`Evaluation::get`] and [`Evaluation::derivative`] give the ones that exist.
    pub fn row(&self, target: usize, field: usize) -> Option<&[f64]> {
        if !self.status(target).is_ok() {
            return None;
        }
        let used = self.order_used(target);
        if used < self.order && self.derivatives.iter().any(|a| a.degree() > used) {
            return None;
        }
        Some(self.raw_row(target, field))
    }

    /// Every number as one array in `(target, field, derivative)` order,
    /// `values[(t · n_fields + f) · derivatives().len() + i]`, with NaN wherever
    /// [`Evaluation::get`] is `None` (a target that is not ok, a derivative above the target's
    /// [`Evaluation::order_used`]). It takes the evaluation's own storage: no copy, for callers
    /// that hand the numbers on as one array (the Python package's NumPy arrays).
    ///
    /// ```
    /// use ksph::{Approximator, Config, KernelKind, ParticleSet, Smoothing};
    /// let x: Vec<f64> = (0..40).map(|i| i as f64 / 39.0).collect();
    /// let set = ParticleSet::new(1, &x)?.with_volumes(vec![1.0 / 39.0; 40])?;
    /// let approx = Approximator::new(&set, Config::new(KernelKind::WendlandC4, 1, Smoothing::Fixed(0.08)))?;
    /// let f: Vec<f64> = x.iter().map(|x| 3.0 * x - 1.0).collect();
    /// let eval = approx.evaluate(&[0.5, 7.0], &[&f])?; // 7.0 is far from every particle
    /// let values = eval.into_values(); // [f, f_x] at 0.5, then at 7.0
    /// assert!((values[0] - 0.5).abs() < 1e-12 && (values[1] - 3.0).abs() < 1e-12);
    /// assert!(values[2].is_nan() && values[3].is_nan());
    /// # Ok::<(), ksph::Error>(())
    /// ```
    pub fn into_values(mut self) -> Vec<f64> {
        let w = self.derivatives.len();
        let per_target = self.n_fields * w;
        if per_target == 0 {
            return self.values;
        }
        for (t, numbers) in self.values.chunks_exact_mut(per_target).enumerate() {
            if !self.outcomes[t].status.is_ok() {
                numbers.fill(f64::NAN);
                continue;
            }
            let used = self.order_used.as_ref().map_or(self.order, |u| u[t]);
            if used < self.order {
                for row in numbers.chunks_exact_mut(w) {
                    for (v, a) in row.iter_mut().zip(&self.derivatives) {
                        if a.degree() > used {
                            *v = f64::NAN;
                        }
                    }
                }
            }
        }
        self.values
    }

    fn raw_row(&self, target: usize, field: usize) -> &[f64] {
        let w = self.derivatives.len();
        let start = (target * self.n_fields + field) * w;
        &self.values[start..start + w]
    }

    /// Kept derivative `i` (in [`Evaluation::derivatives`] order) of `field` at `target`, or
    /// `None` if the target failed or the derivative is above [`Evaluation::order_used`].
    pub fn get(&self, target: usize, field: usize, i: usize) -> Option<f64> {
        if !self.status(target).is_ok() || self.derivatives[i].degree() > self.order_used(target) {
            return None;
        }
        Some(self.raw_row(target, field)[i])
    }

    /// `D^α f` of `field` at `target`, or `None` if the target failed, `α` was not kept or
    /// `|α|` is above [`Evaluation::order_used`].
    pub fn derivative(&self, target: usize, field: usize, alpha: MultiIndex) -> Option<f64> {
        let i = self.derivatives.iter().position(|&a| a == alpha)?;
        self.get(target, field, i)
    }

    /// The value `f` of `field` at `target`.
    pub fn value(&self, target: usize, field: usize) -> Option<f64> {
        self.derivative(target, field, MultiIndex::ZERO)
    }

    /// How many targets ended with each status, in [`Status::ALL`] order.
    pub fn status_counts(&self) -> Vec<(Status, usize)> {
        Status::ALL
            .iter()
            .map(|&s| (s, self.outcomes.iter().filter(|o| o.status == s).count()))
            .collect()
    }
}
