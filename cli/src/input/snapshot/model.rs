//! The format-neutral particle data every reader produces ([`Snapshot`] and its parts), the
//! formats and smoothing-length conventions, and which rows a process reads ([`Part`]). Below the
//! readers and the dispatch in `mod.rs`, which both build on it.

use crate::failure::Failure;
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

/// How a file's smoothing lengths relate to ksph's `h` (docs/method.md §7: `K(z; h) = σ_d h^{-d}
/// w(|z|/h)`, support `R h`), docs/formats.md for the sources.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HConvention {
    /// The value is ksph's `h` (CSV `h` column, `.npz` `h`, PySPH `h`).
    Ksph,
    /// The value is twice the kernel's standard deviation σ, `σ² = (1/d) ∫ |u|² W du` (SWIFT,
    /// after Dehnen & Aly 2012): ksph's `h` with the same σ is `value / (2 √μ₂)`, `μ₂` the
    /// kernel's second moment in units of `h²`.
    TwiceSigma,
    /// The value is the kernel's support radius (GADGET): ksph's `h` with the same support is
    /// `value / R`.
    Support,
}

impl HConvention {
    /// The factor that turns a stored value into ksph's `h` for `kernel` in `dim` dimensions.
    pub fn factor(self, kernel: KernelKind, dim: usize) -> Result<f64, Error> {
        Ok(match self {
            HConvention::Ksph => 1.0,
            HConvention::TwiceSigma => 1.0 / (2.0 * ksph::audit::second_moment(kernel, dim)?.sqrt()),
            HConvention::Support => 1.0 / kernel.support_radius(),
        })
    }

    /// The text of the output's `h_convention` attribute.
    pub fn describe(self, kernel: KernelKind, dim: usize) -> String {
        let factor = self.factor(kernel, dim).unwrap_or(f64::NAN);
        match self {
            HConvention::Ksph => "the file's h is ksph's h".into(),
            HConvention::TwiceSigma => format!(
                "the file's smoothing length is twice the kernel's standard deviation (SWIFT); \
                 ksph h = {factor:.9} × it, which gives {} the same sigma",
                kernel.name()
            ),
            HConvention::Support => format!(
                "the file's smoothing length is the kernel's support radius (GADGET); ksph h = \
                 it / {} (the support radius of {} in units of h)",
                kernel.support_radius(),
                kernel.name()
            ),
        }
    }
}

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
            let factor = h.convention.factor(kernel, self.dim).map_err(fail)?;
            let values: Vec<f64> = std::mem::take(&mut h.values).into_iter().map(|v| v * factor).collect();
            // The checks at reading made every stored value finite and > 0; a product that
            // under- or overflowed is named here.
            if let Some((row, &v)) = values.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v > 0.0)) {
                return Err(Failure(format!(
                    "{file}, {}, row {}: the smoothing length converted to ksph's h ({v:e}) is not a finite number > 0",
                    h.source,
                    self.first_row + row
                )));
            }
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

/// Particle masses: one per particle, or one for all (GADGET's `MassTable`).
#[derive(Clone, Copy)]
pub enum Masses<'a> {
    PerParticle(&'a [f64]),
    One(f64),
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SWIFT's `kernel_gamma = H/h` (support radius over its smoothing length, src/kernel_hydro.h,
    /// from Dehnen & Aly 2012, Table 1): with `h = 2σ` it is `R/(2√μ₂)` for ksph's kernel of the
    /// same shape, an independent check of the second moment and of the convention. The exact
    /// values, `R/(2√μ₂)` with `μ₂ = ∫q^{d+1}w / (d ∫q^{d−1}w)` integrated piecewise by SymPy
    /// (12 digits; e.g. √3, √(10/3), √6 in closed form), must be matched to rounding (the
    /// quadrature is exact for the polynomial pieces); SWIFT's printed constants agree with them
    /// to 1.6e-6 (its 2-D quintic 2.158131 against 2.1581298, Wendland C4 2.171239 against
    /// 2.1712406), which bounds how closely SWIFT's own files can be matched.
    #[test]
    fn twice_sigma_matches_swift_kernel_gamma() {
        let table = [
            (KernelKind::CubicSpline, 1, 1.732051, 1.73205080757),
            (KernelKind::CubicSpline, 2, 1.778002, 1.77800177800),
            (KernelKind::CubicSpline, 3, 1.825742, 1.82574185835),
            (KernelKind::QuinticSpline, 1, 2.121321, 2.12132034356),
            (KernelKind::QuinticSpline, 2, 2.158131, 2.15812982914),
            (KernelKind::QuinticSpline, 3, 2.195775, 2.19577516413),
            (KernelKind::WendlandC2, 2, 1.897367, 1.89736659610),
            (KernelKind::WendlandC2, 3, 1.936492, 1.93649167310),
            (KernelKind::WendlandC4, 2, 2.171239, 2.17124059337),
            (KernelKind::WendlandC4, 3, 2.207940, 2.20794021658),
            (KernelKind::WendlandC6, 2, 2.415230, 2.41522945770),
            (KernelKind::WendlandC6, 3, 2.449490, 2.44948974278),
        ];
        for (kernel, dim, swift, exact) in table {
            // ksph h = factor × SWIFT h, support R h = H, so H/h_SWIFT = R · factor.
            let ours = kernel.support_radius() * HConvention::TwiceSigma.factor(kernel, dim).unwrap();
            // The exact values are printed to 12 digits (half a unit: 5e-12).
            assert!(
                (ours - exact).abs() <= 5e-12 + 1e-13 * exact,
                "{kernel:?} d={dim}: {ours} vs {exact}"
            );
            assert!(
                (ours - swift).abs() <= 2e-6,
                "{kernel:?} d={dim}: {ours} vs SWIFT's {swift}"
            );
        }
    }

    #[test]
    fn support_and_ksph_conventions() {
        assert_eq!(HConvention::Ksph.factor(KernelKind::Gaussian, 2).unwrap(), 1.0);
        assert_eq!(HConvention::Support.factor(KernelKind::WendlandC4, 3).unwrap(), 0.5);
        assert_eq!(
            HConvention::Support.factor(KernelKind::QuinticSpline, 3).unwrap(),
            1.0 / 3.0
        );
    }
}
