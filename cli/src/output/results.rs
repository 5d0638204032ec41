//! What a writer of `approx`'s results gets ([`Results`], [`RunInfo`]) and the status codes the
//! array formats share. Below the writers and the dispatch in `mod.rs`, which both build on it.

use super::columns::{ColumnData, column_data, degree};
use super::csv::{Extra, VectorOutput};
use crate::input::grid::Grid;
use crate::input::snapshot::Snapshot;
use ksph::{Column, Evaluation, Status};

/// The status codes of the array formats: the index in [`Status::ALL`].
pub fn status_code(s: Status) -> u8 {
    Status::ALL.iter().position(|&x| x == s).unwrap_or(0) as u8
}

/// `0 ok, 1 too_few_neighbors, …`: the meaning of the codes, written beside them.
pub fn status_legend() -> String {
    Status::ALL
        .iter()
        .enumerate()
        .map(|(i, s)| format!("{i} {}", s.name()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// What the array formats say about the run (HDF5 root attributes, `.npz` JSON, `.vti` field
/// data).
pub struct RunInfo {
    pub pairs: Vec<(&'static str, String)>,
}

/// Everything a writer needs.
pub struct Results<'a> {
    pub dim: usize,
    pub snapshot: &'a Snapshot,
    pub field_names: &'a [String],
    pub columns: &'a [Column],
    /// The CSV header (coordinates, columns, rcond, lambda, `h_used` with the adaptive support,
    /// `order_used` with the fallback, status).
    pub header: &'a [String],
    /// Row-major `n × dim`.
    pub targets: &'a [f64],
    /// `Some` when the targets are a grid (their order is the grid's, x fastest).
    pub grid: Option<&'a Grid>,
    /// The targets are the particles themselves.
    pub at_particles: bool,
    pub evaluation: &'a Evaluation,
    /// The vector fields and their columns (docs/method.md §11).
    pub vectors: &'a VectorOutput<'a>,
    /// The optional columns (`h_used`, `order_used`).
    pub extra: Extra,
    pub info: RunInfo,
}

impl Results<'_> {
    /// The group (HDF5) the results go in: the particle type's name when the targets are its
    /// particles, `Grid` or `Targets` otherwise.
    pub fn group_name(&self) -> String {
        match (self.grid, self.at_particles, &self.snapshot.group) {
            (Some(_), _, _) => "Grid".into(),
            (None, true, Some(g)) => g.clone(),
            (None, true, None) => "Particles".into(),
            (None, false, _) => "Targets".into(),
        }
    }

    /// Every output column (field × column, then vector × vector column) with its name and
    /// values (NaN: no data).
    pub fn data(&self) -> impl Iterator<Item = ColumnData> + '_ {
        let fields = self.field_names.iter().enumerate().flat_map(move |(f, name)| {
            self.columns
                .iter()
                .map(move |&c| column_data(self.evaluation, self.dim, f, name, c))
        });
        let vectors = self.vectors.vectors.iter().flat_map(move |v| {
            self.vectors.columns.iter().map(move |&c| ColumnData {
                name: c.name(v.name(), self.dim),
                // The units of a vector column are those of its first component's derivative.
                field: v.components()[0],
                degree: 1,
                values: (0..self.evaluation.len())
                    .map(|t| c.value(self.evaluation, self.dim, t, v).unwrap_or(f64::NAN))
                    .collect(),
            })
        });
        fields.chain(vectors)
    }

    /// The error estimate of every output column, in [`Results::data`]'s order, named with
    /// [`super::csv::ERR`] (`Density_x_err`) and in the column's units (NaN: no estimate).
    pub fn estimates(&self) -> impl Iterator<Item = ColumnData> + '_ {
        let fields = self.field_names.iter().enumerate().flat_map(move |(f, name)| {
            // Only the estimates: the column's own values are not computed again.
            self.columns.iter().map(move |&c| ColumnData {
                name: format!("{}{}", c.name(name), super::csv::ERR),
                field: f,
                degree: degree(c),
                values: c.error_estimates(self.evaluation, self.dim, f),
            })
        });
        let vectors = self.vectors.vectors.iter().flat_map(move |v| {
            self.vectors.columns.iter().map(move |&c| ColumnData {
                name: format!("{}{}", c.name(v.name(), self.dim), super::csv::ERR),
                field: v.components()[0],
                degree: 1,
                values: (0..self.evaluation.len())
                    .map(|t| c.error_estimate(self.evaluation, self.dim, t, v).unwrap_or(f64::NAN))
                    .collect(),
            })
        });
        fields.chain(vectors)
    }

    /// The fit ratio of every target (NaN: none), or `None` when no target has one.
    pub fn fit_ratios(&self) -> Option<Vec<f64>> {
        let n = self.evaluation.len();
        (0..n).any(|t| self.evaluation.fit_ratio(t).is_some()).then(|| {
            (0..n)
                .map(|t| self.evaluation.fit_ratio(t).unwrap_or(f64::NAN))
                .collect()
        })
    }
}
