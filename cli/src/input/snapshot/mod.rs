//! Particle input in the formats SPH codes write: CSV (the `csv_input` reader), `.npz`, and HDF5
//! snapshots of SWIFT, GADGET and PySPH (feature `hdf5`). Every reader produces one
//! format-neutral [`Snapshot`]: coordinates, volumes `ΔΩ = m/ρ`, smoothing lengths with the
//! convention they were stored in, fields (vector datasets as named components), the box and its
//! periodicity, and the header and unit attributes that the output carries on. Every check of the
//! file happens here, so that a bad value is reported once with the file, the dataset and the
//! first bad row (docs/formats.md lists every convention and its source).
//!
//! The types live in `model` and the checks the readers share in `checks`, below the readers;
//! this file only dispatches to them (`read`, `read_targets`) and reads CSV through `csv_input`.

// Without the `hdf5` feature the parts that only the HDF5 layouts use (unit attributes, header
// copies, the smoothing-length conventions of SWIFT and GADGET) are unused, not wrong.
#![cfg_attr(not(feature = "hdf5"), allow(dead_code, unused_imports))]

mod checks;
pub mod content;
mod format;
#[cfg(feature = "hdf5")]
mod gadget;
#[cfg(feature = "hdf5")]
pub mod hdf5;
mod model;
mod numpy;
#[cfg(feature = "hdf5")]
mod pysph;
#[cfg(feature = "hdf5")]
mod swift;

pub use format::format_of;
pub use model::{AttrValue, Attrs, Format, HConvention, Part, Snapshot};

use self::checks::quoted;
use self::model::{Field, SmoothingLengths};
use crate::failure::Failure;
use crate::flags::input::InputArgs;
use crate::input::csv_input::ParticleFile;
use std::path::Path;

/// Reads the particle file `path` as `args` say (`--format`, `--type`, `--fields`); of an HDF5
/// snapshot only the rows of `part` (the other formats are read whole).
pub fn read(path: &Path, args: &InputArgs, part: Part) -> Result<Snapshot, Failure> {
    #[cfg(not(feature = "hdf5"))]
    let _ = part;
    let format = format_of(args, path)?;
    if args.particle_type.is_some() && !format.is_hdf5() {
        return Err(Failure(format!(
            "--type {}: {} is not an HDF5 snapshot (only those have particle types)",
            args.particle_type.as_deref().unwrap_or_default(),
            path.display()
        )));
    }
    let fields = args.field_list();
    let mut snapshot = match format {
        Format::Csv => from_csv(path)?,
        Format::Npz => numpy::read_particles(path, fields.as_deref())?,
        #[cfg(feature = "hdf5")]
        Format::Swift => swift::read(path, part, args.particle_type.as_deref(), fields.as_deref())?,
        #[cfg(feature = "hdf5")]
        Format::Gadget => gadget::read(path, part, args.particle_type.as_deref(), fields.as_deref())?,
        #[cfg(feature = "hdf5")]
        Format::Pysph => pysph::read(path, part, args.particle_type.as_deref(), fields.as_deref())?,
        #[cfg(not(feature = "hdf5"))]
        Format::Swift | Format::Gadget | Format::Pysph => return Err(format::no_hdf5(path)),
    };
    if format == Format::Csv
        && let Some(names) = &fields
    {
        select_fields(&mut snapshot, names)?;
    }
    Ok(snapshot)
}

/// Target coordinates from `--targets`: `.npy`, `.npz` or CSV, by content.
pub fn read_targets(path: &Path, dim: usize, particles: &Path) -> Result<Vec<f64>, Failure> {
    use content::Content;
    match content::sniff(path, "--targets")? {
        kind @ (Content::Npy | Content::Zip) => numpy::read_targets(path, kind == Content::Zip, dim, particles),
        Content::Text => crate::input::csv_input::read_targets(path, dim, particles),
        Content::Hdf5 => Err(Failure(format!(
            "--targets {}: an HDF5 file; targets are read from CSV, .npy or .npz (or use --grid)",
            path.display()
        ))),
        Content::Binary => Err(content::unreadable(path, "--targets", "a .npy, a .npz nor CSV text")),
    }
}

/// Keeps only the listed fields of a CSV file, in the order listed.
fn select_fields(snapshot: &mut Snapshot, names: &[String]) -> Result<(), Failure> {
    let mut all: Vec<Option<Field>> = std::mem::take(&mut snapshot.fields).into_iter().map(Some).collect();
    for name in names {
        let found = all.iter().position(|f| f.as_ref().is_some_and(|f| &f.name == name));
        match found {
            Some(i) => snapshot.fields.push(all[i].take().expect("found above")),
            None => {
                let have: Vec<String> = all.iter().flatten().map(|f| f.name.clone()).collect();
                return Err(Failure(format!(
                    "--fields: {} has no field column {name:?} (its fields are {}; each is listed once)",
                    snapshot.path.display(),
                    quoted(&have)
                )));
            }
        }
    }
    Ok(())
}

/// A CSV particle file as a snapshot: the CSV reader's checks and messages (line and column),
/// volumes and `h` checked here with the library's rules so that its messages stay the same.
fn from_csv(path: &Path) -> Result<Snapshot, Failure> {
    from_particle_file(path, ParticleFile::read(path)?)
}

/// One MPI rank's share of a CSV particle file ([`ParticleFile::share`]), as a snapshot, with the
/// fields `args` selects.
#[cfg(feature = "mpi")]
pub fn csv_share(path: &Path, args: &InputArgs, data: &[u8], gap: usize, skipped: u64) -> Result<Snapshot, Failure> {
    let mut snapshot = from_particle_file(path, ParticleFile::share(path, data, gap, skipped)?)?;
    if let Some(names) = &args.field_list() {
        select_fields(&mut snapshot, names)?;
    }
    Ok(snapshot)
}

fn from_particle_file(path: &Path, mut file: ParticleFile) -> Result<Snapshot, Failure> {
    let checked = file.checked_columns()?;
    let mut s = Snapshot::new(path, Format::Csv, file.dim);
    s.header_line = Some(file.header_line);
    s.locator = Some(file.locator());
    s.empty_hint = "the file has a header but no rows".into();
    s.volumes = checked.volumes;
    s.smoothing = checked.smoothing_lengths.map(|values| SmoothingLengths {
        values,
        convention: HConvention::Ksph,
        source: "h column".into(),
    });
    s.fields = file
        .field_names
        .iter()
        .zip(file.fields)
        .map(|(name, values)| Field {
            name: name.clone(),
            values,
            source: format!("column {name}"),
            units: Vec::new(),
        })
        .collect();
    s.coords = file.coords;
    Ok(s)
}
