//! Writing the results as CSV: the column names of docs/method.md §6, numbers in shortest
//! round-trip form (so that they parse back to the same `f64`), and empty cells wherever there
//! is no trustworthy number: a failed target's derivatives, plain SPH's rcond, the lambda of a
//! target whose weights were never formed. Nothing here ever writes `nan` or `inf` (docs/method.md
//! §9).

use super::csv_input::AXES;
use ksph::{Column, Evaluation, MultiIndex, Vector, VectorColumn};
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

/// The output header: coordinates, each field's columns, each vector's columns, `rcond`,
/// `lambda`, `h_used` and `order_used` when `extra` asks for them, `status`.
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
    names.push("rcond".into());
    names.push("lambda".into());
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

/// Writes `v` if it is finite; a non-finite value (which the library never returns for an ok
/// target, nor as the Laplacian of a column it was told of: that target is non_finite) becomes
/// an empty cell rather than text that looks like a number.
fn number<W: Write>(out: &mut csv::Writer<W>, buffer: &mut ryu::Buffer, v: f64) -> csv::Result<()> {
    if v.is_finite() {
        out.write_field(buffer.format_finite(v))
    } else {
        out.write_field("")
    }
}

/// [`number`] of `v`, or an empty cell for `None`.
fn optional<W: Write>(out: &mut csv::Writer<W>, buffer: &mut ryu::Buffer, v: Option<f64>) -> csv::Result<()> {
    match v {
        Some(v) => number(out, buffer, v),
        None => out.write_field(""),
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

/// [`write`] with the header optional: without it, one MPI rank's rows of the file
/// (`distributed.rs`).
#[allow(clippy::too_many_arguments)]
pub fn write_part<W: Write>(
    out: W,
    header: Option<&[String]>,
    dim: usize,
    columns: &[Column],
    vectors: &VectorOutput,
    targets: &[f64],
    evaluation: &Evaluation,
    extra: Extra,
) -> io::Result<()> {
    let mut out = csv::WriterBuilder::new().from_writer(out);
    if let Some(header) = header {
        out.write_record(header)?;
    }
    rows(&mut out, dim, columns, vectors, targets, evaluation, extra)
}

fn rows<W: Write>(
    out: &mut csv::Writer<W>,
    dim: usize,
    columns: &[Column],
    vectors: &VectorOutput,
    targets: &[f64],
    evaluation: &Evaluation,
    extra: Extra,
) -> io::Result<()> {
    let mut buffer = ryu::Buffer::new();
    let positions = positions(dim, columns, evaluation.derivatives());
    for (t, x) in targets.chunks_exact(dim).enumerate() {
        for &c in x {
            number(out, &mut buffer, c)?;
        }
        for field in 0..evaluation.n_fields() {
            // Empty where the target failed or a part is above the order used (`--fallback`).
            for parts in &positions {
                let mut v = evaluation.get(t, field, parts[0]);
                for &i in &parts[1..] {
                    v = v.zip(evaluation.get(t, field, i)).map(|(a, b)| a + b);
                }
                optional(out, &mut buffer, v)?;
            }
        }
        for v in vectors.vectors {
            for c in vectors.columns {
                match c.value(evaluation, dim, t, v) {
                    Some(x) => number(out, &mut buffer, x)?,
                    None => out.write_field("")?,
                }
            }
        }
        optional(out, &mut buffer, evaluation.rcond(t))?;
        optional(out, &mut buffer, evaluation.lambda(t))?;
        if extra.h_used {
            number(out, &mut buffer, evaluation.scale(t))?;
        }
        if extra.order_used {
            out.write_field(evaluation.order_used(t).to_string())?;
        }
        out.write_field(evaluation.status(t).name())?;
        out.write_record(None::<&[u8]>)?;
    }
    out.flush()?;
    Ok(())
}
