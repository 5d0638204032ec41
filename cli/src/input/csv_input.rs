//! Reading the particle and target CSV files. Everything a file can get wrong is found here,
//! before any work, and reported once with the file, the line (the header is line 1) and the
//! column, because the library only sees numbers and can say "particle 41" at best.

use crate::failure::Failure;
use csv::{ReaderBuilder, StringRecord, Trim};
use ksph::{Error, ParticleSet};
use std::fmt;
use std::path::Path;

mod plain;

/// The coordinate columns, in axis order.
pub const AXES: [&str; 3] = ["x", "y", "z"];

/// Where in a file something is: `P.csv, line 4, column 2 (vol)`.
struct Location<'a> {
    file: &'a Path,
    line: Option<u64>,
    /// 0-based index and name.
    column: Option<(usize, &'a str)>,
}

impl fmt::Display for Location<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ", line {line}")?;
        }
        match self.column {
            Some((i, "")) => write!(f, ", column {}", i + 1),
            Some((i, name)) => write!(f, ", column {} ({name})", i + 1),
            None => Ok(()),
        }
    }
}

fn fail(file: &Path, line: Option<u64>, column: Option<(usize, &str)>, what: impl fmt::Display) -> Failure {
    Failure(format!("{}: {what}", Location { file, line, column }))
}

/// A file read as a header and rows, with the cells of the wanted columns parsed.
struct Table {
    header_line: u64,
    names: Vec<String>,
    /// Per column: its values (one per row) if the column was wanted.
    columns: Vec<Option<Vec<f64>>>,
    /// The line of each row, for messages about rows found bad later (by the library).
    lines: Vec<u64>,
}

impl Table {
    fn column(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    fn take(&mut self, index: usize) -> Vec<f64> {
        self.columns[index].take().expect("the column was wanted")
    }

    fn rows(&self) -> usize {
        self.lines.len()
    }
}

/// Line numbers from the csv reader's byte positions. The reader's own line count goes wrong
/// after blank lines and CRLF endings, and a record's byte position is the end of the previous
/// record (before any blank lines), so the line is counted here: skip the line-ending bytes that
/// follow the position, then count the newlines before it. Positions only grow, so counting
/// picks up where it stopped.
struct Lines<'d> {
    data: &'d [u8],
    counted_to: usize,
    newlines: u64,
    /// One MPI rank's share (`distributed.rs`): the bytes are the header and the share, and
    /// `skipped` lines of the file lie between them, at byte `gap`.
    gap: usize,
    skipped: u64,
}

impl<'d> Lines<'d> {
    fn new(data: &'d [u8]) -> Lines<'d> {
        Lines {
            data,
            counted_to: 0,
            newlines: 0,
            gap: usize::MAX,
            skipped: 0,
        }
    }

    fn line_at(&mut self, position: Option<&csv::Position>) -> u64 {
        let mut b = position.map_or(0, |p| p.byte() as usize).min(self.data.len());
        while b < self.data.len() && matches!(self.data[b], b'\n' | b'\r') {
            b += 1;
        }
        if b >= self.counted_to {
            self.newlines += self.data[self.counted_to..b].iter().filter(|&&c| c == b'\n').count() as u64;
            self.counted_to = b;
        }
        self.newlines + 1 + if b >= self.gap { self.skipped } else { 0 }
    }
}

fn csv_failure(file: &Path, lines: &mut Lines, e: &csv::Error) -> Failure {
    match e.kind() {
        csv::ErrorKind::Io(io) => Failure(format!("cannot read {}: {io}", file.display())),
        csv::ErrorKind::Utf8 { pos, err } => fail(
            file,
            Some(lines.line_at(pos.as_ref())),
            Some((err.field(), "")),
            "the cell is not valid UTF-8",
        ),
        _ => Failure(format!("{}: {e}", file.display())),
    }
}

/// A finite number, or why the cell is not one. Rust's parser accepts `nan`, `inf` and
/// `infinity` (and turns `1e999` into infinity); none of them is a usable value.
fn parse_cell(cell: &str) -> Result<f64, String> {
    if cell.is_empty() {
        return Err("the cell is empty".into());
    }
    match cell.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!("{cell:?} is not a finite number")),
        Err(_) => Err(format!("{cell:?} is not a number")),
    }
}

/// Reads `file`, checks the header (no empty or repeated names) and the cell count of every
/// row, and parses the cells of the columns `wanted` says yes to.
fn read_table(file: &Path, wanted: &dyn Fn(&str) -> bool) -> Result<Table, Failure> {
    // Read whole, so that line numbers can be counted from the bytes (see `Lines`).
    let data = std::fs::read(file).map_err(|e| Failure(format!("cannot read {}: {e}", file.display())))?;
    parse_table(file, &data, wanted)
}

/// [`read_table`] on bytes already read; `file` only names them in messages.
fn parse_table(file: &Path, data: &[u8], wanted: &dyn Fn(&str) -> bool) -> Result<Table, Failure> {
    parse_share(file, data, wanted, Lines::new(data))
}

/// [`parse_table`] with the line numbers `lines_of` counts (a share's, `ParticleFile::share`).
fn parse_share(file: &Path, data: &[u8], wanted: &dyn Fn(&str) -> bool, lines_of: Lines) -> Result<Table, Failure> {
    parse_rows(file, data, wanted, lines_of, true)
}

/// [`parse_share`], the rows read by the fast path for plain files when `try_plain` says so
/// (the fuzz tests compare the two paths).
fn parse_rows(
    file: &Path,
    data: &[u8],
    wanted: &dyn Fn(&str) -> bool,
    mut lines_of: Lines,
    try_plain: bool,
) -> Result<Table, Failure> {
    let mut reader = ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(Trim::All)
        .from_reader(data);
    let mut record = StringRecord::new();
    let header_found = reader
        .read_record(&mut record)
        .map_err(|e| csv_failure(file, &mut lines_of, &e))?;
    if !header_found {
        return Err(Failure(format!(
            "{}: the file is empty (it needs a header line)",
            file.display()
        )));
    }
    let header_line = lines_of.line_at(record.position());
    let mut names: Vec<String> = record.iter().map(str::to_string).collect();
    if let Some(first) = names.first_mut() {
        // A byte-order mark from a spreadsheet export is not part of the first name.
        if let Some(rest) = first.strip_prefix('\u{feff}') {
            *first = rest.trim().to_string();
        }
    }
    for (i, name) in names.iter().enumerate() {
        if name.is_empty() {
            return Err(fail(file, Some(header_line), Some((i, "")), "empty column name"));
        }
        if let Some(first) = names[..i].iter().position(|n| n == name) {
            return Err(fail(
                file,
                Some(header_line),
                Some((i, name)),
                format_args!("duplicate column name {name:?} (also column {})", first + 1),
            ));
        }
    }
    let wanted: Vec<bool> = names.iter().map(|n| wanted(n)).collect();
    let body = plain::Body {
        data,
        start: reader.position().byte() as usize,
        gap: lines_of.gap,
        skipped: lines_of.skipped,
    };
    let plain::Rows { columns, lines } = match try_plain.then(|| plain::rows(&body, names.len(), &wanted)).flatten() {
        Some(rows) => rows,
        None => csv_rows(file, &mut reader, &names, &wanted, &mut lines_of)?,
    };
    Ok(Table {
        header_line,
        names,
        columns,
        lines,
    })
}

/// The rows after the header, read by the csv reader: the path for any file that is not plain
/// (see `plain`), which finds and names what is wrong with it.
fn csv_rows(
    file: &Path,
    reader: &mut csv::Reader<&[u8]>,
    names: &[String],
    wanted: &[bool],
    lines_of: &mut Lines,
) -> Result<plain::Rows, Failure> {
    let mut record = StringRecord::new();
    let mut columns: Vec<Option<Vec<f64>>> = wanted.iter().map(|&w| w.then(Vec::new)).collect();
    let mut lines = Vec::new();
    loop {
        match reader.read_record(&mut record) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => return Err(csv_failure(file, lines_of, &e)),
        }
        let line = lines_of.line_at(record.position());
        if record.len() != names.len() {
            return Err(fail(
                file,
                Some(line),
                None,
                format_args!(
                    "{} cell{}, but the header has {} columns",
                    record.len(),
                    if record.len() == 1 { "" } else { "s" },
                    names.len()
                ),
            ));
        }
        for (i, (cell, column)) in record.iter().zip(&mut columns).enumerate() {
            if let Some(values) = column {
                let v = parse_cell(cell).map_err(|why| fail(file, Some(line), Some((i, &names[i])), why))?;
                values.push(v);
            }
        }
        lines.push(line);
    }
    Ok(plain::Rows { columns, lines })
}

/// The dimension set by the coordinate columns, and their indices: x → 1-D, x, y → 2-D,
/// x, y, z → 3-D.
fn coordinate_columns(file: &Path, table: &Table) -> Result<Vec<usize>, Failure> {
    let found: Vec<Option<usize>> = AXES.iter().map(|a| table.column(a)).collect();
    let line = Some(table.header_line);
    let Some(x) = found[0] else {
        return Err(fail(
            file,
            line,
            None,
            format_args!(
                "no coordinate column \"x\" (the header has {}; coordinates are x, x,y or x,y,z)",
                // Quoted, so that odd bytes in a name show as escapes.
                table
                    .names
                    .iter()
                    .map(|n| format!("{n:?}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    };
    let mut indices = vec![x];
    for axis in 1..3 {
        match (found[axis], indices.len() == axis) {
            (Some(i), true) => indices.push(i),
            (Some(i), false) => {
                return Err(fail(
                    file,
                    line,
                    Some((i, AXES[axis])),
                    format_args!("coordinate column {:?} without {:?}", AXES[axis], AXES[axis - 1]),
                ));
            }
            (None, _) => {}
        }
    }
    Ok(indices)
}

/// Row-major `n × dim` coordinates from the coordinate columns.
fn interleave(table: &mut Table, axes: &[usize]) -> Vec<f64> {
    let columns: Vec<Vec<f64>> = axes.iter().map(|&i| table.take(i)).collect();
    (0..table.rows())
        .flat_map(|r| columns.iter().map(move |c| c[r]))
        .collect()
}

/// The `vol` and `h` columns of a particle file, checked.
pub struct CheckedColumns {
    pub volumes: Option<Vec<f64>>,
    pub smoothing_lengths: Option<Vec<f64>>,
}

/// Where each particle of a CSV file was: its line, and the column names (for messages that name
/// a cell after the file's columns have been moved into a snapshot).
#[derive(Clone, Debug)]
pub struct Locator {
    file: std::path::PathBuf,
    lines: Vec<u64>,
    names: Vec<String>,
}

impl Locator {
    /// A failure about particle `index`'s cell in the column `name` (a coordinate, `vol`, `h`),
    /// located by file, line and column.
    pub fn at_cell(&self, index: usize, name: &str, what: impl fmt::Display) -> Failure {
        let column = self
            .names
            .iter()
            .position(|n| n == name)
            .map(|c| (c, self.names[c].as_str()));
        fail(&self.file, self.lines.get(index).copied(), column, what)
    }
}

/// The contents of a particle file.
pub struct ParticleFile<'a> {
    file: &'a Path,
    pub dim: usize,
    /// Row-major `n × dim`.
    pub coords: Vec<f64>,
    volumes: Option<(usize, Vec<f64>)>,
    /// The `h` column: its index and values.
    smoothing_lengths: Option<(usize, Vec<f64>)>,
    pub field_names: Vec<String>,
    pub fields: Vec<Vec<f64>>,
    lines: Vec<u64>,
    names: Vec<String>,
    pub header_line: u64,
}

impl<'a> ParticleFile<'a> {
    /// Reads coordinates, `vol`, `h` and every other column as a field, in file order.
    pub fn read(file: &'a Path) -> Result<ParticleFile<'a>, Failure> {
        Self::from_table(file, read_table(file, &|_| true)?)
    }

    /// [`ParticleFile::read`] on the bytes of a file; `file` only names them in messages.
    #[cfg(test)]
    pub fn parse(file: &'a Path, data: &[u8]) -> Result<ParticleFile<'a>, Failure> {
        Self::from_table(file, parse_table(file, data, &|_| true)?)
    }

    /// [`ParticleFile::read`] on one MPI rank's share of a file: `data` is the file's header
    /// line, ending at byte `gap`, followed by the share's lines, and `skipped` lines of the file
    /// lie between them (messages give the file's line numbers).
    #[cfg(feature = "mpi")]
    pub fn share(file: &'a Path, data: &[u8], gap: usize, skipped: u64) -> Result<ParticleFile<'a>, Failure> {
        let mut lines = Lines::new(data);
        (lines.gap, lines.skipped) = (gap, skipped);
        Self::from_table(file, parse_share(file, data, &|_| true, lines)?)
    }

    fn from_table(file: &'a Path, mut table: Table) -> Result<ParticleFile<'a>, Failure> {
        let axes = coordinate_columns(file, &table)?;
        let coords = interleave(&mut table, &axes);
        let volumes = table.column("vol").map(|i| (i, table.take(i)));
        let smoothing_lengths = table.column("h").map(|i| (i, table.take(i)));
        let mut field_names = Vec::new();
        let mut fields = Vec::new();
        for i in 0..table.names.len() {
            if let Some(values) = table.columns[i].take() {
                field_names.push(table.names[i].clone());
                fields.push(values);
            }
        }
        Ok(ParticleFile {
            file,
            dim: axes.len(),
            coords,
            volumes,
            smoothing_lengths,
            field_names,
            fields,
            lines: table.lines,
            names: table.names,
            header_line: table.header_line,
        })
    }

    /// Where each particle was, kept after the columns are moved out ([`Locator::at_cell`]).
    pub fn locator(&self) -> Locator {
        Locator {
            file: self.file.to_path_buf(),
            lines: self.lines.clone(),
            names: self.names.clone(),
        }
    }

    pub fn has_smoothing_lengths(&self) -> bool {
        self.smoothing_lengths.is_some()
    }

    /// Takes the `vol` and `h` columns out, checked with the library's rules (each `> 0`; the
    /// cells were finite when parsed) and its messages, at the file's line and column: the
    /// snapshot path's form of [`ParticleFile::particle_set`].
    pub fn checked_columns(&mut self) -> Result<CheckedColumns, Failure> {
        let check = |column: &Option<(usize, Vec<f64>)>, error: fn(usize, f64) -> Error| {
            if let Some((c, values)) = column
                && let Some(index) = values.iter().position(|&v| v <= 0.0)
            {
                let e = error(index, values[index]);
                return Err(fail(
                    self.file,
                    self.lines.get(index).copied(),
                    Some((*c, &self.names[*c])),
                    &e,
                ));
            }
            Ok(())
        };
        check(&self.volumes, |index, value| Error::NonPositiveVolume { index, value })?;
        check(&self.smoothing_lengths, |index, value| {
            Error::NonPositiveSmoothingLength { index, value }
        })?;
        Ok(CheckedColumns {
            volumes: self.volumes.take().map(|(_, v)| v),
            smoothing_lengths: self.smoothing_lengths.take().map(|(_, h)| h),
        })
    }

    /// The library's particle set. The library validates volumes and smoothing lengths; its
    /// errors name a particle index, which is turned back into the file's line and column.
    /// The `h` column is checked even when a flag overrides it: a bad file is bad input.
    pub fn particle_set(&self) -> Result<ParticleSet, Failure> {
        let file = self.file;
        let context = |e: Error| {
            let at = |index: usize, column: usize| {
                fail(
                    file,
                    self.lines.get(index).copied(),
                    Some((column, &self.names[column])),
                    &e,
                )
            };
            match (&e, &self.volumes, &self.smoothing_lengths) {
                (Error::EmptyParticleSet, _, _) => fail(
                    file,
                    None,
                    None,
                    format_args!("{e} (the file has a header but no rows)"),
                ),
                (Error::NonPositiveVolume { index, .. }, Some((column, _)), _) => at(*index, *column),
                (Error::NonPositiveSmoothingLength { index, .. }, _, Some((column, _))) => at(*index, *column),
                _ => fail(file, None, None, &e),
            }
        };
        let mut set = ParticleSet::new(self.dim, &self.coords).map_err(context)?;
        if let Some((_, v)) = &self.volumes {
            set = set.with_volumes(v.clone()).map_err(context)?;
        }
        if let Some((_, h)) = &self.smoothing_lengths {
            set = set.with_smoothing_lengths(h.clone()).map_err(context)?;
        }
        Ok(set)
    }
}

/// The coordinates (row-major `n × dim`) of a target file of dimension `dim`; other columns
/// are ignored (but every row must still have the header's number of cells).
pub fn read_targets(file: &Path, dim: usize, particles: &Path) -> Result<Vec<f64>, Failure> {
    targets_from_table(file, read_table(file, &|name| AXES.contains(&name))?, dim, particles)
}

fn targets_from_table(file: &Path, mut table: Table, dim: usize, particles: &Path) -> Result<Vec<f64>, Failure> {
    let axes = coordinate_columns(file, &table)?;
    if axes.len() != dim {
        let e = Error::TargetDimension {
            expected: dim,
            found: axes.len(),
        };
        return Err(fail(
            file,
            Some(table.header_line),
            None,
            format_args!("{e} (in {}); the coordinate columns must match", particles.display()),
        ));
    }
    Ok(interleave(&mut table, &axes))
}

/// Fuzzing of this reader (proptest, in `cargo test`).
#[cfg(test)]
mod fuzz;

#[cfg(test)]
mod tests {
    use super::parse_cell;

    #[test]
    fn cells_that_rust_parses_but_are_not_values() {
        for bad in ["nan", "NaN", "inf", "-inf", "+infinity", "Infinity", "1e999", "-1e400"] {
            assert!(parse_cell(bad).is_err(), "{bad}");
        }
        for (good, v) in [
            ("1", 1.0),
            ("-2.5e-3", -2.5e-3),
            (".5", 0.5),
            ("1e-400", 0.0),
            ("+3", 3.0),
        ] {
            assert_eq!(parse_cell(good), Ok(v));
        }
        assert!(parse_cell("").unwrap_err().contains("empty"));
        assert!(parse_cell("1,5").unwrap_err().contains("not a number"));
    }
}
