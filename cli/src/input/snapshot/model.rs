//! The format-neutral particle data every reader produces ([`Snapshot`] and its parts), the
//! formats, and which rows a process reads ([`Part`]); the smoothing-length conventions and the
//! volumes `m/ρ` are the library's (`ksph::conventions`). Below the readers and the dispatch in
//! `mod.rs`, which both build on it.

use crate::failure::Failure;
use ksph::conventions::ConventionError;
use ksph::{Error, KernelKind, ParticleSet};
use std::path::{Path, PathBuf};

/// The formats `--format` names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Csv,
    Npz,
    Swift,
    Gadget,
    Pysph,
}

impl Format {
    pub fn name(self) -> &'static str {
        match self {
            Format::Csv => "csv",
            Format::Npz => "npz",
            Format::Swift => "swift",
            Format::Gadget => "gadget",
            Format::Pysph => "pysph",
        }
    }

    pub fn is_hdf5(self) -> bool {
        matches!(self, Format::Swift | Format::Gadget | Format::Pysph)
    }
}

// The codes' conventions are the library's (`ksph::conventions`), shared with the Python package.
pub use ksph::conventions::{HConvention, Masses};

/// An attribute carried from the input to the output (numbers, integers or text).
#[derive(Clone, Debug, PartialEq)]
pub enum AttrValue {
    Float(Vec<f64>),
    Int(Vec<i64>),
    Text(String),
}

/// Named attributes, in file order.
pub type Attrs = Vec<(String, AttrValue)>;

/// One scalar field: its output name, values, where it came from (for messages), and the unit
/// attributes of its dataset (derivative columns get them adjusted, docs/formats.md).
#[derive(Clone, Debug)]
pub struct Field {
    pub name: String,
    pub values: Vec<f64>,
    pub source: String,
    pub units: Attrs,
}

/// A vector (or tensor-row) dataset read as components: `Velocities` (n × 3) becomes the fields
/// `Velocities_x`, `Velocities_y`, `Velocities_z`.
///
/// This is the hook for the vector operators (`--vector`, `divergence`, `curl`): `components`
/// are indices into [`Snapshot::fields`], in axis order, and `spatial` says whether there is one
/// component per axis (a vector the operators apply to).
#[derive(Clone, Debug, PartialEq)]
pub struct VectorField {
    pub name: String,
    pub components: Vec<usize>,
    pub spatial: bool,
}

/// Smoothing lengths as the file stores them.
#[derive(Clone, Debug)]
pub struct SmoothingLengths {
    pub values: Vec<f64>,
    pub convention: HConvention,
    /// `h column`, `dataset /PartType0/SmoothingLengths`: for notes and messages.
    pub source: String,
}

/// The particle data of one file, whatever its format; checked (finite coordinates and fields,
/// positive volumes and smoothing lengths, equal lengths) by the reader that made it.
#[derive(Debug)]
pub struct Snapshot {
    pub path: PathBuf,
    pub format: Format,
    /// The particle group read (`PartType0`, `fluid`), for HDF5.
    pub group: Option<String>,
    pub dim: usize,
    /// Row-major `n × dim`.
    pub coords: Vec<f64>,
    /// `ΔΩ_j` (`m/ρ` for snapshots, `vol` for CSV and `.npz`); `None`: 1 each.
    pub volumes: Option<Vec<f64>>,
    pub smoothing: Option<SmoothingLengths>,
    pub fields: Vec<Field>,
    /// Groups of `fields` read from one multi-column dataset (the hook for vector operators).
    pub vectors: Vec<VectorField>,
    /// The box's side per axis, from the header (SWIFT, GADGET `BoxSize`); its lower corner is
    /// the origin. The hook for periodic boxes, with [`Snapshot::periodic`].
    pub box_size: Option<Vec<f64>>,
    /// Whether the header says the box is periodic (`None`: the file does not say).
    pub periodic: Option<bool>,
    /// Header attributes carried to the output's `/Header`.
    pub header: Attrs,
    /// Unit-system attributes carried to the output's `/Units`.
    pub units: Attrs,
    /// The unit attributes of the coordinates' dataset (a derivative column divides by them).
    pub coordinate_units: Attrs,
    /// The simulation time, if the file says.
    pub time: Option<f64>,
    /// The CSV header line (for the messages about output column names).
    pub header_line: Option<u64>,
    /// For CSV, the line of each particle (messages that name a cell).
    pub locator: Option<crate::input::csv_input::Locator>,
    /// Said when the particle set is empty: where the rows would have been.
    pub(super) empty_hint: String,
    /// The rows of the file before the first one read (a part of an HDF5 snapshot, [`Part`]),
    /// added to the rows messages name.
    pub first_row: usize,
    /// What the reader decided that the file does not say (e.g. its dimension), printed once as a
    /// note on stderr.
    pub notes: Vec<String>,
}

impl Snapshot {
    /// An empty snapshot of `format` read from `path`, for the readers to fill.
    pub(super) fn new(path: &Path, format: Format, dim: usize) -> Snapshot {
        Snapshot {
            path: path.to_path_buf(),
            format,
            group: None,
            dim,
            coords: Vec::new(),
            volumes: None,
            smoothing: None,
            fields: Vec::new(),
            vectors: Vec::new(),
            box_size: None,
            periodic: None,
            header: Vec::new(),
            units: Vec::new(),
            coordinate_units: Vec::new(),
            time: None,
            header_line: None,
            locator: None,
            empty_hint: String::new(),
            first_row: 0,
            notes: Vec::new(),
        }
    }

    pub fn len(&self) -> usize {
        self.coords.len() / self.dim
    }

    pub fn field_names(&self) -> Vec<String> {
        self.fields.iter().map(|f| f.name.clone()).collect()
    }

    pub fn has_smoothing_lengths(&self) -> bool {
        self.smoothing.is_some()
    }

    /// A message about particle `index`'s cell `name`: at its CSV line and column, or by row in
    /// an array file.
    pub fn at_cell(&self, index: usize, name: &str, what: impl std::fmt::Display) -> Failure {
        match &self.locator {
            Some(l) => l.at_cell(index, name, what),
            None => Failure(format!(
                "{}, row {} ({name}): {what}",
                self.describe(),
                self.first_row + index
            )),
        }
    }

    /// `P.csv` or `snap.hdf5 (PartType0)`: the particles named in messages and notes.
    pub fn describe(&self) -> String {
        match &self.group {
            Some(g) => format!("{} ({g})", self.path.display()),
            None => self.path.display().to_string(),
        }
    }

    /// The message for a file (or, over processes, every part of it) without particles.
    pub fn empty_failure(&self) -> Failure {
        Failure(format!(
            "{}: {} ({})",
            self.path.display(),
            Error::EmptyParticleSet,
            self.empty_hint
        ))
    }

    /// The library's particle set, with the smoothing lengths converted to ksph's `h` for
    /// `kernel` when `use_h` (a flag may override them). Moves the arrays out of the snapshot:
    /// at 10⁷ particles a copy would cost what the whole output does.
    pub fn particle_set(&mut self, kernel: KernelKind, use_h: bool) -> Result<ParticleSet, Failure> {
        let file = self.path.display().to_string();
        let empty = self.empty_failure();
        let fail = |e: Error| match e {
            Error::EmptyParticleSet => Failure(empty.0.clone()),
            _ => Failure(format!("{file}: {e}")),
        };
        let mut set = ParticleSet::new(self.dim, &self.coords).map_err(fail)?;
        if let Some(v) = self.volumes.take() {
            set = set.with_volumes(v).map_err(fail)?;
        }
        if let Some(h) = self.smoothing.as_mut().filter(|_| use_h) {
            // The checks at reading made every stored value finite and > 0; a product that
            // under- or overflowed is named here, at its row.
            let stored = std::mem::take(&mut h.values);
            let values = h
                .convention
                .to_ksph(&stored, kernel, self.dim)
                .map_err(|e| match (e.row(), e) {
                    (_, ConventionError::Library(e)) => fail(e),
                    (Some(row), e) => Failure(format!("{file}, {}, row {}: {e}", h.source, self.first_row + row)),
                    (None, e) => Failure(format!("{file}, {}: {e}", h.source)),
                })?;
            set = set.with_smoothing_lengths(values).map_err(fail)?;
        }
        Ok(set)
    }
}

/// Which rows of a file this process reads: part `index` of `count` equal parts (rows
/// `index·n/count .. (index+1)·n/count` of `n`); one process reads the whole file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Part {
    pub index: usize,
    pub count: usize,
}

impl Part {
    /// Every row.
    pub const WHOLE: Part = Part { index: 0, count: 1 };

    /// The rows of this part among `n`.
    pub fn rows(self, n: usize) -> std::ops::Range<usize> {
        self.index * n / self.count..(self.index + 1) * n / self.count
    }
}
