//! Writing results in the input's world: CSV (stdout or a file), `.npz`, `.npy` (one quantity),
//! HDF5 and, for grids, VTK image data (`.vti`). The format is chosen by the extension of
//! `--out`. Every file is written under a temporary name beside the target and renamed when it
//! is complete, so that a failed run leaves nothing that looks like a result.
//!
//! In the array formats a target that is not ok has no numbers: its cells hold NaN, the arrays'
//! "no data" value, and its `status` entry says why (docs/formats.md).

// Without the `hdf5` feature the parts that only the HDF5 layouts use (unit attributes, header
// copies, the smoothing-length conventions of SWIFT and GADGET) are unused, not wrong.
#![cfg_attr(not(feature = "hdf5"), allow(dead_code, unused_imports))]

mod columns;
#[cfg(feature = "hdf5")]
mod hdf5;
mod info;
mod npz;
mod vti;

pub use columns::{ColumnData, column_data, derivative_units};

use super::Failure;
use super::grid::Grid;
use super::snapshot::Snapshot;
use ksph::{Column, Evaluation, Status};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use tempfile::NamedTempFile;

/// The formats `--out` can name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputFormat {
    Csv,
    Npz,
    Npy,
    Hdf5,
    Vti,
}

impl OutputFormat {
    /// By extension: `.npz`, `.npy`, `.h5`/`.hdf5`/`.he5`, `.vti`; anything else is CSV.
    pub fn of(path: &Path) -> OutputFormat {
        let extension = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match extension.as_deref() {
            Some("npz") => OutputFormat::Npz,
            Some("npy") => OutputFormat::Npy,
            Some("h5" | "hdf5" | "he5") => OutputFormat::Hdf5,
            Some("vti") => OutputFormat::Vti,
            _ => OutputFormat::Csv,
        }
    }
}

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
    pub vectors: &'a super::csv_output::VectorOutput<'a>,
    /// The optional columns (`h_used`, `order_used`).
    pub extra: super::csv_output::Extra,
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
}

/// A file being written under a temporary name in the target's folder; [`Atomic::commit`]
/// renames it, dropping it removes it.
pub struct Atomic {
    temp: NamedTempFile,
    path: PathBuf,
}

impl Atomic {
    /// Creates the temporary file at once, so that an unwritable folder fails before any work.
    pub fn create(path: &Path) -> Result<Atomic, Failure> {
        let cannot = |e: &dyn std::fmt::Display| Failure(format!("cannot write {}: {e}", path.display()));
        if path.is_dir() {
            return Err(cannot(&"it is a folder"));
        }
        let folder = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
        let prefix = format!(".{name}.");
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(".part");
        // The permissions a plain `File::create` gives under the usual umask, not 0600.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            builder.permissions(std::fs::Permissions::from_mode(0o644));
        }
        if !folder.is_dir() {
            return Err(cannot(&format_args!("the folder {} does not exist", folder.display())));
        }
        // tempfile's message ends with the temporary name, which the user never asked for.
        let temp = builder.tempfile_in(folder).map_err(|e| {
            let message = e.to_string();
            cannot(&message.split(" at path ").next().unwrap_or_default())
        })?;
        Ok(Atomic {
            temp,
            path: path.to_path_buf(),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn temp_path(&self) -> &Path {
        self.temp.path()
    }

    pub fn file(&mut self) -> &mut File {
        self.temp.as_file_mut()
    }

    /// Flushes to disk and renames the file to its name.
    pub fn commit(self) -> Result<(), Failure> {
        let path = self.path;
        let cannot = |e: &dyn std::fmt::Display| Failure(format!("cannot write {}: {e}", path.display()));
        self.temp.as_file().sync_all().map_err(|e| cannot(&e))?;
        self.temp.persist(&path).map_err(|e| cannot(&e.error))?;
        Ok(())
    }
}

/// Where the results go: stdout (CSV), or a file of the format its extension names.
pub enum Destination {
    Stdout,
    File(Atomic, OutputFormat),
}

impl Destination {
    /// Opens `--out` (before the work), checking that its format can hold this run's results.
    pub fn open(out: Option<&Path>, grid: bool) -> Result<Destination, Failure> {
        let Some(path) = out else {
            return Ok(Destination::Stdout);
        };
        let format = OutputFormat::of(path);
        if format == OutputFormat::Vti && !grid {
            return Err(Failure(format!(
                "--out {}: VTK image data (.vti) holds a regular grid; give --grid, or write .csv, .npz or .h5",
                path.display()
            )));
        }
        #[cfg(not(feature = "hdf5"))]
        if format == OutputFormat::Hdf5 {
            return Err(Failure(format!(
                "--out {}: writing HDF5 needs the `hdf5` feature, which this build of ksph was made without",
                path.display()
            )));
        }
        Ok(Destination::File(Atomic::create(path)?, format))
    }

    /// Checks what can be checked before the work: `.npy` holds one quantity.
    pub fn check(&self, quantities: &[String]) -> Result<(), Failure> {
        if let Destination::File(a, OutputFormat::Npy) = self
            && quantities.len() != 1
        {
            return Err(Failure(format!(
                "--out {}: a .npy file holds one quantity, and this run has {} ({}); choose one with --fields \
                 and --derivs, or write .npz, .h5 or .vti",
                a.path().display(),
                quantities.len(),
                quantities.join(", ")
            )));
        }
        Ok(())
    }

    /// Writes everything and, for a file, renames it into place.
    pub fn write(self, results: &Results) -> Result<(), Failure> {
        match self {
            Destination::Stdout => {
                let stdout = std::io::stdout().lock();
                match write_csv(BufWriter::new(stdout), results) {
                    Ok(()) => Ok(()),
                    // The reader went away (`ksph approx … | head`): not an error of ours.
                    Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
                    Err(e) => Err(Failure(format!("cannot write to stdout: {e}"))),
                }
            }
            Destination::File(mut atomic, format) => {
                let shown = atomic.path().display().to_string();
                let cannot = |e: &dyn std::fmt::Display| Failure(format!("cannot write {shown}: {e}"));
                match format {
                    OutputFormat::Csv => {
                        let file = atomic.file();
                        write_csv(BufWriter::new(file), results).map_err(|e| cannot(&e))?;
                    }
                    OutputFormat::Npz => npz::write_npz(atomic.file(), results).map_err(|e| cannot(&e))?,
                    OutputFormat::Npy => npz::write_npy(atomic.file(), results).map_err(|e| cannot(&e))?,
                    OutputFormat::Vti => {
                        let grid = results.grid.expect("checked at open: .vti needs a grid");
                        vti::write(BufWriter::new(atomic.file()), results, grid).map_err(|e| cannot(&e))?;
                    }
                    #[cfg(feature = "hdf5")]
                    OutputFormat::Hdf5 => hdf5::write(atomic.temp_path(), results).map_err(|e| cannot(&e))?,
                    #[cfg(not(feature = "hdf5"))]
                    OutputFormat::Hdf5 => unreachable!("refused at open"),
                }
                atomic.commit()
            }
        }
    }
}

fn write_csv<W: Write>(mut out: W, r: &Results) -> std::io::Result<()> {
    super::csv_output::write(
        &mut out,
        r.header,
        r.dim,
        r.columns,
        r.vectors,
        r.targets,
        r.evaluation,
        r.extra,
    )?;
    out.flush()
}
