//! Writing the results as CSV: the column names of docs/method.md §6, numbers in shortest
//! round-trip form (so that they parse back to the same `f64`), and empty cells wherever there
//! is no trustworthy number: a failed target's derivatives, plain SPH's rcond, the lambda of a
//! target whose weights were never formed. Nothing here ever writes `nan` or `inf` (docs/method.md
//! §9).

use crate::input::csv_input::AXES;
use ksph::{Column, Evaluation, MultiIndex, Vector, VectorColumn};
use rayon::prelude::*;
use std::io::{self, Write};

/// The columns that only some runs have, between `lambda` and `status`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Extra {
    /// `h_used` (`--support adaptive`): the smoothing length of each target's result.
    pub h_used: bool,
    /// `order_used` (`--fallback lower-order`): the order of each target's result.
    pub order_used: bool,
}

/// The vector fields and the columns each gets (docs/method.md §11).
pub struct VectorOutput<'a> {
    pub vectors: &'a [Vector],
    pub columns: &'a [VectorColumn],
}

/// The suffix of an output column's error-estimate column (`F_x` → `F_x_err`).
pub const ERR: &str = "_err";

/// The output header: coordinates, each field's columns, each vector's columns, the same again
/// with [`ERR`] (the error estimates), `rcond`, `lambda`, `fit_ratio`, `h_used` and `order_used`
/// when `extra` asks for them, `status`.
pub fn header(
    dim: usize,
    field_names: &[String],
    columns: &[Column],
    vectors: &VectorOutput,
    extra: Extra,
) -> Vec<String> {
    let mut names: Vec<String> = AXES[..dim].iter().map(|a| a.to_string()).collect();
    for field in field_names {
        names.extend(columns.iter().map(|c| c.name(field)));
    }
    for v in vectors.vectors {
        names.extend(vectors.columns.iter().map(|c| c.name(v.name(), dim)));
    }
    let values = names.len();
    for i in dim..values {
        let err = format!("{}{ERR}", names[i]);
        names.push(err);
    }
    names.push("rcond".into());
    names.push("lambda".into());
    names.push("fit_ratio".into());
    if extra.h_used {
        names.push("h_used".into());
    }
    if extra.order_used {
        names.push("order_used".into());
    }
    names.push("status".into());
    names
}

/// The first output column name that repeats an earlier one, e.g. a field `rho_x` next to the
/// derivative `rho_x` of a field `rho`: the output would be ambiguous.
pub fn repeated_name(header: &[String]) -> Option<&str> {
    let mut seen = std::collections::HashSet::new();
    header.iter().find(|n| !seen.insert(n.as_str())).map(String::as_str)
}

/// Appends `v` and a comma if `v` is finite; a non-finite value (which the library never
/// returns for an ok target, nor as the Laplacian of a column it was told of: that target is
/// non_finite) becomes an empty cell rather than text that looks like a number.
fn number(out: &mut Vec<u8>, buffer: &mut ryu::Buffer, v: f64) {
    if v.is_finite() {
        out.extend_from_slice(buffer.format_finite(v).as_bytes());
    }
    out.push(b',');
}

/// [`number`] of `v`, or an empty cell for `None`.
fn optional(out: &mut Vec<u8>, buffer: &mut ryu::Buffer, v: Option<f64>) {
    match v {
        Some(v) => number(out, buffer, v),
        None => out.push(b','),
    }
}

/// Where each column's parts are in an evaluation's rows (every part is kept: the request
/// asked for them).
fn positions(dim: usize, columns: &[Column], kept: &[MultiIndex]) -> Vec<Vec<usize>> {
    columns
        .iter()
        .map(|c| {
            c.parts(dim)
                .iter()
                .map(|a| kept.iter().position(|k| k == a).expect("the column's parts are kept"))
                .collect()
        })
        .collect()
}

/// Writes the header and one row per target: for each field, `columns` (a derivative as
/// computed; the Laplacian as the sum of its parts in [`Column::parts`] order, as
/// [`Column::value`] sums them), then each vector's columns ([`VectorColumn::value`], empty
/// where the target failed), then `rcond`, `lambda`, the cells `extra` asks for (the header
/// having those columns) and `status`.
#[allow(clippy::too_many_arguments)]
pub fn write<W: Write>(
    out: W,
    header: &[String],
    dim: usize,
    columns: &[Column],
    vectors: &VectorOutput,
    targets: &[f64],
    evaluation: &Evaluation,
    extra: Extra,
) -> io::Result<()> {
    write_part(out, Some(header), dim, columns, vectors, targets, evaluation, extra)
}

/// [`write()`] with the header optional: without it, one MPI rank's rows of the file
/// (`distributed.rs`).
///
/// The header goes through the csv crate (a name may need quotes); the rows are formatted
/// by hand, because no cell of theirs ever needs quoting (numbers in ryu's shortest form,
/// empty cells, status names) and the csv writer's per-field checks cost more than the
/// formatting. Rows are formatted in blocks on the rayon pool and written in order, so the
/// file is the same bytes for any number of threads.
#[allow(clippy::too_many_arguments)]
pub fn write_part<W: Write>(
    mut out: W,
    header: Option<&[String]>,
    dim: usize,
    columns: &[Column],
    vectors: &VectorOutput,
    targets: &[f64],
    evaluation: &Evaluation,
    extra: Extra,
) -> io::Result<()> {
    if let Some(header) = header {
        let mut names = csv::WriterBuilder::new().from_writer(Vec::new());
        names.write_record(header)?;
        out.write_all(&names.into_inner().map_err(|e| e.into_error())?)?;
    }
    let format = RowFormat {
        dim,
        positions: positions(dim, columns, evaluation.derivatives()),
        vectors,
        evaluation,
        extra,
    };
    let n = targets.len() / dim.max(1);
    // A few blocks per thread at a time: the text in memory stays a few megabytes whatever n is.
    let batch = ROWS_PER_BLOCK * 4 * rayon::current_num_threads();
    for start in (0..n).step_by(batch) {
        let end = (start + batch).min(n);
        let blocks: Vec<Vec<u8>> = (start..end)
            .into_par_iter()
            .step_by(ROWS_PER_BLOCK)
            .map(|first| {
                let last = (first + ROWS_PER_BLOCK).min(end);
                let mut text = Vec::with_capacity((last - first) * 24 * format.cells_per_row());
                let mut buffer = ryu::Buffer::new();
                for t in first..last {
                    format.row(&mut text, &mut buffer, t, &targets[t * dim..(t + 1) * dim]);
                }
                text
            })
            .collect();
        for text in blocks {
            out.write_all(&text)?;
        }
    }
    out.flush()
}

/// Rows formatted together, and written with one call.
const ROWS_PER_BLOCK: usize = 1024;

/// What every row needs to be formatted.
struct RowFormat<'a> {
    dim: usize,
    /// Per column, where its parts are in the evaluation's rows.
    positions: Vec<Vec<usize>>,
    vectors: &'a VectorOutput<'a>,
    evaluation: &'a Evaluation,
    extra: Extra,
}

impl RowFormat<'_> {
    /// About how many cells a row has (for the buffer's first size).
    fn cells_per_row(&self) -> usize {
        self.dim
            + 2 * (self.evaluation.n_fields() * self.positions.len()
                + self.vectors.vectors.len() * self.vectors.columns.len())
            + 6
    }

    /// Target `t`'s row, at `x`: for each field its columns, each vector's columns, `rcond`,
    /// `lambda`, the extra cells, `status` and the line end.
    fn row(&self, out: &mut Vec<u8>, buffer: &mut ryu::Buffer, t: usize, x: &[f64]) {
        let evaluation = self.evaluation;
        for &c in x {
            number(out, buffer, c);
        }
        for field in 0..evaluation.n_fields() {
            // Empty where the target failed or a part is above the order used (`--fallback`).
            for parts in &self.positions {
                let mut v = evaluation.get(t, field, parts[0]);
                for &i in &parts[1..] {
                    v = v.zip(evaluation.get(t, field, i)).map(|(a, b)| a + b);
                }
                optional(out, buffer, v);
            }
        }
        for v in self.vectors.vectors {
            for c in self.vectors.columns {
                optional(out, buffer, c.value(evaluation, self.dim, t, v));
            }
        }
        for field in 0..evaluation.n_fields() {
            for parts in &self.positions {
                let e = parts
                    .iter()
                    .try_fold(0.0, |s, &i| Some(s + evaluation.error_estimate(t, field, i)?));
                optional(out, buffer, e);
            }
        }
        for v in self.vectors.vectors {
            for c in self.vectors.columns {
                optional(out, buffer, c.error_estimate(evaluation, self.dim, t, v));
            }
        }
        optional(out, buffer, evaluation.rcond(t));
        optional(out, buffer, evaluation.lambda(t));
        optional(out, buffer, evaluation.fit_ratio(t));
        if self.extra.h_used {
            number(out, buffer, evaluation.scale(t));
        }
        if self.extra.order_used {
            // Writing to a Vec cannot fail.
            let _ = write!(out, "{},", evaluation.order_used(t));
        }
        out.extend_from_slice(evaluation.status(t).name().as_bytes());
        out.push(b'\n');
    }
}
