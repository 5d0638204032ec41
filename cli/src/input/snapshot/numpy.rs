//! NumPy input (ndarray-npy): particles from a `.npz` archive of named arrays, with the names a
//! CSV file's columns have (`x`, `y`, `z` or one `coords` array of n × d; `vol`, or `m` and
//! `rho`; `h`; every other array a field, an n × c array as components), and targets from a
//! `.npy` array of n × d coordinates (or n values in 1-D) or a `.npz` with coordinates.

use super::checks::quoted;
use super::model::{Field, Format, HConvention, Masses, SmoothingLengths, Snapshot};
use crate::failure::Failure;
use crate::input::csv_input::AXES;
use ndarray::{ArrayD, IxDyn, OwnedRepr};
use ndarray_npy::{NpzReader, ReadNpyError, ReadNpyExt, ReadNpzError, ReadableElement};
use std::fs::File;
use std::path::Path;

/// The names that are not fields.
const RESERVED: [&str; 8] = ["x", "y", "z", "coords", "vol", "m", "rho", "h"];

/// An array read as `f64` whatever its numeric dtype, with its shape.
struct Array {
    values: Vec<f64>,
    shape: Vec<usize>,
}

/// The numeric dtypes NumPy writes, as `f64` (integers above 2^53 lose digits; they are ids, not
/// fields).
trait AsF64: Copy {
    fn as_f64(self) -> f64;

    /// The values in standard (C) order, whatever order the file had.
    fn values(a: ArrayD<Self>) -> Vec<f64> {
        a.iter().map(|&v| v.as_f64()).collect()
    }
}

macro_rules! as_f64 {
    ($($t:ty),*) => { $(impl AsF64 for $t { fn as_f64(self) -> f64 { self as f64 } })* };
}
as_f64!(f32, i64, i32, i16, i8, u64, u32, u16, u8);

impl AsF64 for f64 {
    fn as_f64(self) -> f64 {
        self
    }

    /// A C-order `float64` array (what NumPy writes unless asked otherwise) is taken as read, not
    /// copied.
    fn values(a: ArrayD<f64>) -> Vec<f64> {
        if a.is_standard_layout() {
            // The elements are `len` consecutive values from the offset (none for an empty array).
            let n = a.len();
            let (mut values, offset) = a.into_raw_vec_and_offset();
            values.drain(..offset.unwrap_or(0));
            values.truncate(n);
            return values;
        }
        a.iter().copied().collect()
    }
}

fn convert<T: AsF64>(a: ArrayD<T>) -> Array {
    Array {
        shape: a.shape().to_vec(),
        values: T::values(a),
    }
}

fn is_type_mismatch(e: &ReadNpyError) -> bool {
    matches!(e, ReadNpyError::WrongDescriptor(_))
}

/// The array `name` of an archive as `T`, or `None` if its dtype is another.
fn npz_as<T: ReadableElement>(r: &mut NpzReader<File>, name: &str) -> Result<Option<ArrayD<T>>, String> {
    match r.by_name::<OwnedRepr<T>, IxDyn>(name) {
        Ok(a) => Ok(Some(a)),
        Err(ReadNpzError::Npy(e)) if is_type_mismatch(&e) => Ok(None),
        Err(e) => Err(e.to_string()),
    }
}

/// The `.npy` file `path` as `T`, or `None` if its dtype is another.
fn npy_as<T: ReadableElement>(path: &Path) -> Result<Option<ArrayD<T>>, String> {
    let file = File::open(path).map_err(|e| e.to_string())?;
    match ArrayD::<T>::read_npy(file) {
        Ok(a) => Ok(Some(a)),
        Err(e) if is_type_mismatch(&e) => Ok(None),
        Err(e) => Err(e.to_string()),
    }
}

/// Tries each numeric dtype in turn with `$read::<T>($args)`.
macro_rules! read_any {
    ($read:ident $args:tt) => {{
        let mut found = None;
        read_any!(@try found, $read $args; f64, f32, i64, i32, i16, i8, u64, u32, u16, u8);
        found.ok_or_else(|| "not an array of numbers (its dtype is not an integer or float type)".to_string())
    }};
    (@try $found:ident, $read:ident $args:tt; $($t:ty),*) => {
        $(
            if $found.is_none()
                && let Some(a) = $read::<$t> $args?
            {
                $found = Some(convert(a));
            }
        )*
    };
}

fn read_npz_any(r: &mut NpzReader<File>, name: &str) -> Result<Array, String> {
    read_any!(npz_as(r, name))
}

fn read_npy_any(path: &Path) -> Result<Array, String> {
    read_any!(npy_as(path))
}

/// An open `.npz` archive and its array names.
struct Npz<'p> {
    path: &'p Path,
    reader: NpzReader<File>,
    names: Vec<String>,
}

impl<'p> Npz<'p> {
    fn open(path: &'p Path) -> Result<Npz<'p>, Failure> {
        let file = File::open(path).map_err(|e| Failure(format!("cannot read {}: {e}", path.display())))?;
        let mut reader =
            NpzReader::new(file).map_err(|e| Failure(format!("cannot read {} as .npz: {e}", path.display())))?;
        let names = reader
            .names()
            .map_err(|e| Failure(format!("cannot read {} as .npz: {e}", path.display())))?;
        Ok(Npz { path, reader, names })
    }

    fn has(&self, name: &str) -> bool {
        self.names.iter().any(|n| n == name)
    }

    fn read(&mut self, name: &str) -> Result<Array, Failure> {
        read_npz_any(&mut self.reader, name).map_err(|e| Failure(format!("{}, array {name}: {e}", self.path.display())))
    }

    /// An array of one value per row, `n` rows.
    fn read_vector(&mut self, name: &str, what: &str, n: Option<usize>) -> Result<Vec<f64>, Failure> {
        let a = self.read(name)?;
        if a.shape.len() != 1 {
            return Err(Failure(format!(
                "{}, array {name}: the {what} must be one value per particle (shape (n,)), found shape {:?}",
                self.path.display(),
                a.shape
            )));
        }
        if let Some(n) = n {
            self.check_rows(name, a.shape[0], n)?;
        }
        Ok(a.values)
    }

    fn check_rows(&self, name: &str, rows: usize, n: usize) -> Result<(), Failure> {
        if rows != n {
            return Err(Failure(format!(
                "{}, array {name}: {rows} rows, but the coordinates have {n}",
                self.path.display()
            )));
        }
        Ok(())
    }

    /// Coordinates: `coords` (n × d, or n in 1-D) or `x[, y[, z]]`; `(dim, row-major values)`.
    fn coordinates(&mut self) -> Result<(usize, Vec<f64>), Failure> {
        let file = self.path.display().to_string();
        if self.has("coords") {
            let a = self.read("coords")?;
            let (dim, ok) = match a.shape.as_slice() {
                [_] => (1, true),
                [_, d] => (*d, (1..=3).contains(d)),
                _ => (0, false),
            };
            if !ok {
                return Err(Failure(format!(
                    "{file}, array coords: coordinates must be n × d with d = 1, 2 or 3, found shape {:?}",
                    a.shape
                )));
            }
            super::checks::check_finite(self.path, 0, &a.values, dim, "array coords")?;
            return Ok((dim, a.values));
        }
        if !self.has("x") {
            return Err(Failure(format!(
                "{file}: no coordinates: the archive needs an array coords (n × d) or x[, y[, z]] (it has {})",
                quoted(&self.names)
            )));
        }
        let mut axes = Vec::new();
        for (i, axis) in AXES.iter().enumerate() {
            if !self.has(axis) {
                if let Some(extra) = AXES[i + 1..].iter().find(|a| self.has(a)) {
                    return Err(Failure(format!(
                        "{file}: the array {extra} without {axis} (coordinates are x, x,y or x,y,z)"
                    )));
                }
                break;
            }
            let n = axes.first().map(Vec::len);
            let values = self.read_vector(axis, "coordinate", n)?;
            super::checks::check_finite(self.path, 0, &values, 1, &format!("array {axis}"))?;
            axes.push(values);
        }
        let dim = axes.len();
        let n = axes[0].len();
        Ok((dim, (0..n).flat_map(|r| axes.iter().map(move |a| a[r])).collect()))
    }
}

/// Particles from a `.npz` archive.
pub fn read_particles(path: &Path, fields: Option<&[String]>) -> Result<Snapshot, Failure> {
    let mut npz = Npz::open(path)?;
    let (dim, coords) = npz.coordinates()?;
    let mut s = Snapshot::new(path, Format::Npz, dim);
    s.coords = coords;
    s.empty_hint = "the coordinate arrays are empty".into();
    let n = s.len();
    if npz.has("vol") {
        let v = npz.read_vector("vol", "volumes", Some(n))?;
        if let Some(row) = v.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(Failure(format!(
                "{}, array vol, row {row}: the volume {} is not a finite number > 0",
                path.display(),
                v[row]
            )));
        }
        s.volumes = Some(v);
    } else if npz.has("m") || npz.has("rho") {
        let m = npz.read_vector("m", "masses", Some(n))?;
        let rho = npz.read_vector("rho", "densities", Some(n))?;
        s.volumes = Some(super::checks::volumes_from(
            path,
            0,
            Masses::PerParticle(&m),
            "array m",
            &rho,
            "array rho",
        )?);
    }
    if npz.has("h") {
        let values = npz.read_vector("h", "smoothing lengths", Some(n))?;
        super::checks::check_smoothing_lengths(path, 0, &values, "array h")?;
        s.smoothing = Some(SmoothingLengths {
            values,
            convention: HConvention::Ksph,
            source: "array h".into(),
        });
    }
    let wanted: Vec<String> = match fields {
        Some(f) => f.to_vec(),
        None => npz
            .names
            .iter()
            .filter(|n| !RESERVED.contains(&n.as_str()))
            .cloned()
            .collect(),
    };
    for name in &wanted {
        if !npz.has(name) || RESERVED.contains(&name.as_str()) {
            let have: Vec<String> = npz
                .names
                .iter()
                .filter(|n| !RESERVED.contains(&n.as_str()))
                .cloned()
                .collect();
            return Err(Failure(format!(
                "--fields: {} has no field array {name:?} (its fields are {})",
                path.display(),
                quoted(&have)
            )));
        }
        let a = npz.read(name)?;
        let what = format!("array {name}");
        let columns = match a.shape.as_slice() {
            [_] => 1,
            [_, c] => *c,
            _ => {
                return Err(Failure(format!(
                    "{}, {what}: a field must be one value per particle (shape (n,)) or one row per particle \
                     (shape (n, c)), found shape {:?}",
                    path.display(),
                    a.shape
                )));
            }
        };
        npz.check_rows(name, a.shape[0], n)?;
        super::checks::check_finite(path, 0, &a.values, columns, &what)?;
        if a.shape.len() == 1 {
            s.fields.push(Field {
                name: name.clone(),
                values: a.values,
                source: what,
                units: Vec::new(),
            });
        } else {
            super::checks::push_components(&mut s, name, &a.values, columns, &what, &Vec::new());
        }
    }
    Ok(s)
}

/// Target coordinates from a `.npy` (n × dim, or n values when `dim` is 1) or `.npz` file
/// (arrays as for particles; `is_npz`: the caller found a zip archive), checked against the
/// particles' dimension.
pub fn read_targets(path: &Path, is_npz: bool, dim: usize, particles: &Path) -> Result<Vec<f64>, Failure> {
    let (found, coords) = if is_npz {
        Npz::open(path)?.coordinates()?
    } else {
        let a = read_npy_any(path).map_err(|e| Failure(format!("cannot read {} as .npy: {e}", path.display())))?;
        let found = match a.shape.as_slice() {
            [_] => 1,
            [_, d] if (1..=3).contains(d) => *d,
            _ => {
                return Err(Failure(format!(
                    "{}: target coordinates must be an array of n × d (d = 1, 2 or 3), found shape {:?}",
                    path.display(),
                    a.shape
                )));
            }
        };
        super::checks::check_finite(path, 0, &a.values, found, "the array")?;
        (found, a.values)
    };
    if found != dim {
        let e = ksph::Error::TargetDimension { expected: dim, found };
        return Err(Failure(format!(
            "{}: {e} (in {}); the coordinates must match",
            path.display(),
            particles.display()
        )));
    }
    Ok(coords)
}
