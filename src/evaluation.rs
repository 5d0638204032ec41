//! The result of evaluating fields at targets: every kept derivative of every field, with a
//! status and a reciprocal condition number per target.

use crate::multi_index::MultiIndex;
use crate::status::Status;
use crate::system::Outcome;

/// Values and derivatives at many targets. A target that is not [`Status::Ok`] has no numbers:
/// every accessor returns `None` for it.
#[derive(Clone, Debug)]
pub struct Evaluation {
    pub(crate) derivatives: Vec<MultiIndex>,
    pub(crate) n_fields: usize,
    /// `values[(t * n_fields + f) * derivatives.len() + i]`; zero where the target failed.
    pub(crate) values: Vec<f64>,
    pub(crate) outcomes: Vec<Outcome>,
    /// The scaling length `H` of each target (its smoothing length for fixed or adaptive `h`).
    pub(crate) scales: Vec<f64>,
    pub(crate) neighbours: Vec<u32>,
}

impl Evaluation {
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

    /// The kept derivatives, METHOD.md §6 order.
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

    /// The scaling length `H` of the target's system.
    pub fn scale(&self, target: usize) -> f64 {
        self.scales[target]
    }

    /// How many particles the target's kernel saw.
    pub fn neighbour_count(&self, target: usize) -> usize {
        self.neighbours[target] as usize
    }

    /// All kept derivatives of `field` at `target`, or `None` if the target failed.
    pub fn row(&self, target: usize, field: usize) -> Option<&[f64]> {
        if !self.status(target).is_ok() {
            return None;
        }
        let w = self.derivatives.len();
        let start = (target * self.n_fields + field) * w;
        Some(&self.values[start..start + w])
    }

    /// `D^α f` of `field` at `target`, or `None` if the target failed or `α` was not kept.
    pub fn derivative(&self, target: usize, field: usize, alpha: MultiIndex) -> Option<f64> {
        let i = self.derivatives.iter().position(|&a| a == alpha)?;
        self.row(target, field).map(|r| r[i])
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
