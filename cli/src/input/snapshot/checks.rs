//! The checks and conversions the readers share: volumes from masses and densities and positive
//! smoothing lengths (the library's `ksph::conventions`, here with the file and dataset), finite
//! values (each naming the first bad row), the dimension of files
//! that do not state it, and multi-column datasets split into components.

use super::model::{Attrs, Field, Masses, Snapshot, VectorField};
use crate::failure::Failure;
use ksph::conventions::{self, ConventionError, Input};
use std::path::Path;

/// `"a", "b", "c"`.
pub fn quoted(names: &[String]) -> String {
    if names.is_empty() {
        return "none".into();
    }
    names.iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(", ")
}

/// The dimension of coordinates stored three per particle by a file that does not say its
/// dimension: trailing axes on which every particle has the same coordinate (`z = 0` in a 2-D run)
/// are dropped. Returns the dimension and `coords` cut to it.
pub fn drop_constant_axes(coords: Vec<f64>, stored: usize) -> (usize, Vec<f64>) {
    let constant = |axis: usize| {
        let mut values = coords.chunks_exact(stored).map(|p| p[axis]);
        let first = values.next();
        first.is_some() && values.all(|v| Some(v) == first)
    };
    let mut dim = stored;
    // At least one particle on each side: a lone particle says nothing about the dimension.
    while dim > 1 && coords.len() > stored && constant(dim - 1) {
        dim -= 1;
    }
    if dim == stored {
        return (dim, coords);
    }
    let cut = coords
        .chunks_exact(stored)
        .flat_map(|p| p[..dim].iter().copied())
        .collect();
    (dim, cut)
}

/// The note of a reader that dropped constant axes ([`drop_constant_axes`]): `missing` says what
/// the file lacks that would have stated the dimension.
pub fn lower_dimension_note(path: &Path, dim: usize, missing: &str) -> String {
    let axes = ["y", "z"][dim - 1..].join(" and ");
    format!(
        "ksph: note: {}: read as {dim}-D: {missing} and every particle has the same {axes} coordinate",
        path.display()
    )
}

/// The first row of `values` that is not finite: `(row, value)`.
pub fn first_non_finite(values: &[f64]) -> Option<(usize, f64)> {
    values.iter().position(|v| !v.is_finite()).map(|i| (i, values[i]))
}

/// Volumes `m/ρ` (`ksph::conventions::volumes`, which checks them entry by entry): `what_m` and
/// `what_rho` name the datasets (`dataset /PartType0/Masses`) in the message about the first bad
/// row.
pub fn volumes_from(
    file: &Path,
    first_row: usize,
    masses: Masses<'_>,
    what_m: &str,
    densities: &[f64],
    what_rho: &str,
) -> Result<Vec<f64>, Failure> {
    let file = file.display();
    conventions::volumes(masses, densities).map_err(|e| {
        let what = match e.input() {
            Input::Masses => what_m.to_string(),
            Input::Densities => what_rho.to_string(),
            _ => format!("{what_m} / {what_rho}"),
        };
        match e {
            ConventionError::Length { expected, found } => Failure(format!(
                "{file}: {what_m} has {expected} rows but {what_rho} has {found}"
            )),
            e => Failure(format!("{file}, {what}, row {}: {e}", first_row + e.row().unwrap_or(0))),
        }
    })
}

/// Checks stored smoothing lengths (finite, > 0; `ksph::conventions::check_smoothing_lengths`),
/// naming the first bad row.
pub fn check_smoothing_lengths(file: &Path, first_row: usize, values: &[f64], what: &str) -> Result<(), Failure> {
    conventions::check_smoothing_lengths(values).map_err(|e| {
        Failure(format!(
            "{}, {what}, row {}: {e}",
            file.display(),
            first_row + e.row().unwrap_or(0)
        ))
    })
}

/// Checks that a field or coordinate array has only finite values, naming the first bad row
/// (and column, for a multi-column dataset read row-major with `columns` per row).
pub fn check_finite(file: &Path, first_row: usize, values: &[f64], columns: usize, what: &str) -> Result<(), Failure> {
    match first_non_finite(values) {
        Some((i, v)) if columns > 1 => Err(Failure(format!(
            "{}, {what}, row {}, column {}: {v} is not a finite number",
            file.display(),
            first_row + i / columns,
            i % columns
        ))),
        Some((i, v)) => Err(Failure(format!(
            "{}, {what}, row {}: {v} is not a finite number",
            file.display(),
            first_row + i
        ))),
        None => Ok(()),
    }
}

/// The component suffixes of an `n × c` dataset: axis letters when there is one column per axis
/// (or three, the layout SWIFT and GADGET use whatever the dimension), else column numbers.
pub fn component_names(columns: usize) -> Vec<String> {
    if columns <= 3 {
        ["x", "y", "z"][..columns].iter().map(|s| s.to_string()).collect()
    } else {
        (0..columns).map(|c| c.to_string()).collect()
    }
}

/// Splits a row-major `n × c` dataset `name` into fields `name_x`, … (see [`component_names`]),
/// dropping trailing spatial components beyond `dim` when they are all exactly zero (SWIFT's 2-D
/// runs store three velocity components, the last one zero); records the group in `vectors`.
pub fn push_components(
    snapshot: &mut Snapshot,
    name: &str,
    values: &[f64],
    columns: usize,
    source: &str,
    units: &Attrs,
) {
    let n = values.len() / columns.max(1);
    let mut keep = columns;
    if columns == 3 && snapshot.dim < 3 {
        let zero_beyond = |c: usize| (0..n).all(|r| values[r * columns + c] == 0.0);
        if (snapshot.dim..3).all(zero_beyond) {
            keep = snapshot.dim;
        }
    }
    let names = component_names(columns);
    let mut components = Vec::new();
    for (c, suffix) in names.iter().enumerate().take(keep) {
        components.push(snapshot.fields.len());
        snapshot.fields.push(Field {
            name: format!("{name}_{suffix}"),
            values: (0..n).map(|r| values[r * columns + c]).collect(),
            source: format!("{source}, column {c}"),
            units: units.clone(),
        });
    }
    snapshot.vectors.push(VectorField {
        name: name.to_string(),
        spatial: keep == snapshot.dim,
        components,
    });
}
