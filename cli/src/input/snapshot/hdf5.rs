//! What the three HDF5 layouts share: opening a file, finding a group or dataset (a missing one
//! is reported with what is there instead), reading a dataset of one or several columns as
//! `f64` (HDF5 converts `float32` and integers, and decodes SWIFT's lossy n-bit filters), reading
//! attributes of any numeric or string type, and telling the layouts apart.

use super::checks::{drop_constant_axes, lower_dimension_note, quoted};
use super::model::{AttrValue, Attrs, Format, Part, Snapshot};
use crate::failure::Failure;
use hdf5::types::{FixedAscii, FixedUnicode, TypeDescriptor, VarLenAscii, VarLenUnicode};
use hdf5::{Dataset, Group, Location};
use std::cell::Cell;
use std::path::{Path, PathBuf};

/// An open HDF5 file and its name for messages.
pub struct H5 {
    pub file: hdf5::File,
    pub path: PathBuf,
    /// The rows of every per-particle dataset this process reads.
    part: Part,
    /// The rows before the part, once a dataset has said how many there are (messages name rows
    /// of the file).
    first_row: Cell<usize>,
}

/// The longest fixed-length string attribute read (longer ones are cut there).
const MAX_TEXT: usize = 4096;

impl H5 {
    /// Opens `path` to read the rows of `part` of each per-particle dataset.
    pub fn open(path: &Path, part: Part) -> Result<H5, Failure> {
        let file =
            hdf5::File::open(path).map_err(|e| Failure(format!("cannot read {} as HDF5: {e}", path.display())))?;
        Ok(H5 {
            file,
            path: path.to_path_buf(),
            part,
            first_row: Cell::new(0),
        })
    }

    /// The rows of the file before the first one read.
    pub fn first_row(&self) -> usize {
        self.first_row.get()
    }

    fn name(&self) -> String {
        self.path.display().to_string()
    }

    /// The group at `path` (`/PartType0`, `particles/fluid/arrays`).
    pub fn group(&self, path: &str) -> Result<Group, Failure> {
        if let Ok(g) = self.file.group(path) {
            return Ok(g);
        }
        // Name the deepest group that exists, and what it holds.
        let parts: Vec<&str> = path.split('/').filter(|p| !p.is_empty()).collect();
        let mut at = String::new();
        for p in &parts {
            let next = format!("{at}/{p}");
            if self.file.group(&next).is_err() {
                break;
            }
            at = next;
        }
        if at.is_empty() {
            at = "/".into();
        }
        let members = self.file.group(&at).and_then(|g| g.member_names()).unwrap_or_default();
        Err(Failure(format!(
            "{}: no group /{} (the group {at} has {})",
            self.name(),
            parts.join("/"),
            quoted(&members)
        )))
    }

    /// Whether `group` has a member `name`.
    pub fn has(group: &Group, name: &str) -> bool {
        group.link_exists(name)
    }

    /// The dataset `name` of `group`; a missing one is named with the datasets that are there.
    pub fn dataset(&self, group: &Group, name: &str) -> Result<Dataset, Failure> {
        if Self::has(group, name)
            && let Ok(d) = group.dataset(name)
        {
            return Ok(d);
        }
        let datasets: Vec<String> = group
            .datasets()
            .unwrap_or_default()
            .iter()
            .map(|d| last_part(&d.name()))
            .collect();
        Err(Failure(format!(
            "{}: the group {} has no dataset {name:?} (it has {})",
            self.name(),
            group.name(),
            quoted(&datasets)
        )))
    }

    /// A dataset as row-major `f64` values and its number of columns: 1 for a vector of `n`
    /// values, `c` for an `n × c` array. Anything else (a scalar, three or more axes, a type that
    /// is not a number) is an error naming the dataset.
    pub fn read_table(&self, d: &Dataset) -> Result<(Vec<f64>, usize), Failure> {
        let shape = d.shape();
        let columns = match shape.as_slice() {
            [_] => 1,
            [_, c] => *c,
            _ => {
                return Err(Failure(format!(
                    "{}, dataset {}: expected one value per particle (shape (n,)) or one row per particle \
                     (shape (n, c)), found shape {shape:?}",
                    self.name(),
                    d.name()
                )));
            }
        };
        let is_number = matches!(
            d.dtype().and_then(|t| t.to_descriptor()),
            Ok(TypeDescriptor::Float(_) | TypeDescriptor::Integer(_) | TypeDescriptor::Unsigned(_))
        );
        if !is_number {
            return Err(Failure(format!(
                "{}, dataset {}: not a numeric dataset",
                self.name(),
                d.name()
            )));
        }
        let cannot = |e: hdf5::Error| Failure(format!("cannot read {}, dataset {}: {e}", self.name(), d.name()));
        let values = if self.part == Part::WHOLE {
            d.read_raw::<f64>().map_err(cannot)?
        } else {
            let rows = self.part.rows(shape[0]);
            self.first_row.set(rows.start);
            if shape.len() == 1 {
                d.read_slice_1d::<f64, _>(rows).map_err(cannot)?.into_iter().collect()
            } else {
                d.read_slice_2d::<f64, _>((rows, ..))
                    .map_err(cannot)?
                    .into_iter()
                    .collect()
            }
        };
        Ok((values, columns))
    }

    /// A dataset that must hold one value per particle (shape `(n,)`), e.g. masses.
    pub fn read_vector(&self, d: &Dataset, what: &str) -> Result<Vec<f64>, Failure> {
        let (values, columns) = self.read_table(d)?;
        if columns != 1 || d.ndim() != 1 {
            return Err(Failure(format!(
                "{}, dataset {}: the {what} must be one value per particle (shape (n,)), found shape {:?}",
                self.name(),
                d.name(),
                d.shape()
            )));
        }
        Ok(values)
    }

    /// A per-particle dataset of `group` whose length must be `n` (the coordinates' rows).
    pub fn read_vector_of(&self, group: &Group, name: &str, what: &str, n: usize) -> Result<Vec<f64>, Failure> {
        let d = self.dataset(group, name)?;
        let values = self.read_vector(&d, what)?;
        self.check_rows(&d, values.len(), n)?;
        Ok(values)
    }

    /// The dataset has `rows` rows but the coordinates `n`: an error naming both.
    pub fn check_rows(&self, d: &Dataset, rows: usize, n: usize) -> Result<(), Failure> {
        if rows != n {
            return Err(Failure(format!(
                "{}, dataset {}: {rows} rows, but the coordinates have {n}",
                self.name(),
                d.name()
            )));
        }
        Ok(())
    }

    /// The requested fields of `group` (or, with none requested, an error listing the datasets:
    /// ksph cannot guess which of a snapshot's many datasets are fields worth differentiating).
    pub fn read_fields(&self, s: &mut Snapshot, group: &Group, fields: Option<&[String]>) -> Result<(), Failure> {
        let Some(fields) = fields else {
            let datasets: Vec<String> = group
                .datasets()
                .unwrap_or_default()
                .iter()
                .map(|d| last_part(&d.name()))
                .collect();
            return Err(Failure(format!(
                "{}: give the fields to evaluate with --fields (the group {} has {})",
                self.name(),
                group.name(),
                quoted(&datasets)
            )));
        };
        let n = s.len();
        for name in fields {
            let d = self.dataset(group, name)?;
            let (values, columns) = self.read_table(&d)?;
            let what = format!("dataset {}", d.name());
            self.check_rows(&d, values.len() / columns.max(1), n)?;
            super::checks::check_finite(&self.path, self.first_row(), &values, columns, &what)?;
            let units = attributes(&d);
            if columns == 1 && d.ndim() == 1 {
                s.fields.push(super::model::Field {
                    name: name.clone(),
                    values,
                    source: what,
                    units,
                });
            } else {
                super::checks::push_components(s, name, &values, columns, &what, &units);
            }
        }
        Ok(())
    }

    /// Coordinates from an `n × 3` (or `n × d`) dataset, as row-major `n × dim`.
    /// The positions of the particle group `group_name` (`PartType0`, …, as SWIFT and GADGET
    /// name them) as a new snapshot of `format`, with the group for its other datasets. `stated`
    /// is the dimension the file records; where it records none, the file holds three coordinates
    /// whatever the run's dimension, so constant trailing axes are dropped and a note says why
    /// (`unstated`).
    pub fn positions(
        &self,
        path: &Path,
        format: Format,
        group_name: &str,
        stated: Option<usize>,
        unstated: &str,
    ) -> Result<(Snapshot, Group), Failure> {
        let group = self.group(group_name)?;
        let coordinates = self.dataset(&group, "Coordinates")?;
        let (dim, coords) = match stated {
            Some(dim) => (dim, self.read_coordinates(&coordinates, dim)?),
            None => drop_constant_axes(self.read_coordinates(&coordinates, 3)?, 3),
        };
        let mut s = Snapshot::new(path, format, dim);
        s.group = Some(group_name.to_string());
        s.empty_hint = format!("the group /{group_name} has no particles");
        if stated.is_none() && dim < 3 {
            s.notes.push(lower_dimension_note(path, dim, unstated));
        }
        s.coords = coords;
        s.coordinate_units = attributes(&coordinates);
        Ok((s, group))
    }

    pub fn read_coordinates(&self, d: &Dataset, dim: usize) -> Result<Vec<f64>, Failure> {
        let (values, columns) = self.read_table(d)?;
        if d.ndim() != 2 || columns < dim {
            return Err(Failure(format!(
                "{}, dataset {}: coordinates must be one row of at least {dim} per particle (shape (n, {dim}) \
                 or (n, 3)), found shape {:?}",
                self.name(),
                d.name(),
                d.shape()
            )));
        }
        let what = format!("dataset {}", d.name());
        let n = values.len() / columns;
        let coords: Vec<f64> = (0..n)
            .flat_map(|r| (0..dim).map(move |c| (r, c)))
            .map(|(r, c)| values[r * columns + c])
            .collect();
        super::checks::check_finite(&self.path, self.first_row(), &coords, dim, &what)?;
        Ok(coords)
    }
}

/// `/PartType0/Masses` → `Masses`.
pub fn last_part(path: &str) -> String {
    path.rsplit('/').next().unwrap_or(path).to_string()
}

/// One attribute's value, if it is numbers or text (others are skipped).
fn read_attr(a: &hdf5::Attribute) -> Option<AttrValue> {
    let descriptor = a.dtype().ok()?.to_descriptor().ok()?;
    match descriptor {
        TypeDescriptor::Float(_) => a.read_raw::<f64>().ok().map(AttrValue::Float),
        TypeDescriptor::Integer(_) | TypeDescriptor::Unsigned(_) | TypeDescriptor::Boolean => {
            a.read_raw::<i64>().ok().map(AttrValue::Int)
        }
        TypeDescriptor::FixedAscii(_) => a
            .read_raw::<FixedAscii<MAX_TEXT>>()
            .ok()
            .map(|v| AttrValue::Text(join_text(v.iter().map(|s| s.as_str())))),
        TypeDescriptor::FixedUnicode(_) => a
            .read_raw::<FixedUnicode<MAX_TEXT>>()
            .ok()
            .map(|v| AttrValue::Text(join_text(v.iter().map(|s| s.as_str())))),
        TypeDescriptor::VarLenAscii => a
            .read_raw::<VarLenAscii>()
            .ok()
            .map(|v| AttrValue::Text(join_text(v.iter().map(|s| s.as_str())))),
        TypeDescriptor::VarLenUnicode => a
            .read_raw::<VarLenUnicode>()
            .ok()
            .map(|v| AttrValue::Text(join_text(v.iter().map(|s| s.as_str())))),
        _ => None,
    }
}

fn join_text<'a>(parts: impl Iterator<Item = &'a str>) -> String {
    parts.collect::<Vec<_>>().join(", ")
}

/// Every attribute of a group or dataset that is numbers or text, in name order.
pub fn attributes(location: &Location) -> Attrs {
    let mut names = location.attr_names().unwrap_or_default();
    names.sort();
    names
        .into_iter()
        .filter_map(|n| {
            let value = location.attr(&n).ok().and_then(|a| read_attr(&a))?;
            Some((n, value))
        })
        .collect()
}

/// The attributes of the group at `path`, or none if it is not there.
pub fn group_attributes(file: &hdf5::File, path: &str) -> Attrs {
    file.group(path).map(|g| attributes(&g)).unwrap_or_default()
}

/// A numeric attribute as numbers.
pub fn numbers(attrs: &Attrs, name: &str) -> Option<Vec<f64>> {
    attrs.iter().find(|(n, _)| n == name).and_then(|(_, v)| match v {
        AttrValue::Float(x) => Some(x.clone()),
        AttrValue::Int(x) => Some(x.iter().map(|&i| i as f64).collect()),
        // Parameters are stored as text by SWIFT ("1", "0.5").
        AttrValue::Text(t) => t.split(',').map(|p| p.trim().parse().ok()).collect(),
    })
}

/// A text attribute.
pub fn text<'a>(attrs: &'a Attrs, name: &str) -> Option<&'a str> {
    attrs.iter().find(|(n, _)| n == name).and_then(|(_, v)| match v {
        AttrValue::Text(t) => Some(t.as_str()),
        _ => None,
    })
}

/// Which code wrote an HDF5 file: SWIFT says so in `Header/Code`; PySPH keeps its particles in
/// `/particles/NAME/arrays`; GADGET (and SWIFT-like files without the `Code`) has `/Header` and
/// `/PartTypeN` groups.
pub fn detect_layout(path: &Path) -> Result<Format, Failure> {
    let h5 = H5::open(path, Part::WHOLE)?;
    let header = group_attributes(&h5.file, "Header");
    if text(&header, "Code").is_some_and(|c| c.trim() == "SWIFT") {
        return Ok(Format::Swift);
    }
    if h5.file.group("particles").is_ok() {
        return Ok(Format::Pysph);
    }
    let members = h5.file.member_names().unwrap_or_default();
    if h5.file.group("Header").is_ok() && members.iter().any(|m| m.starts_with("PartType")) {
        return Ok(Format::Gadget);
    }
    Err(Failure(format!(
        "{}: an HDF5 file of no layout ksph knows (not SWIFT: no Header/Code \"SWIFT\"; not PySPH: no \
         /particles; not GADGET: no /Header with /PartTypeN groups; it has {}); give --format swift, \
         gadget or pysph if it is one",
        path.display(),
        quoted(&members)
    )))
}
