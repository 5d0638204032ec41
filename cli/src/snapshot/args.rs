//! The input flags of `ksph approx` (`--format`, `--type`, `--fields`), flattened into its
//! arguments, and the choice of a reader from them and the file itself.

use super::Format;
use super::content::{Content, sniff, unreadable};
use crate::Failure;
use clap::Args;
use std::path::Path;

/// How to read the particle file.
#[derive(Args, Debug, Default, Clone)]
pub struct InputArgs {
    /// The particle file's format: auto (default: by content, whatever the extension says: HDF5
    /// by its signature and then SWIFT, GADGET or PySPH by its groups, .npz by its zip header,
    /// UTF-8 text as CSV), csv, npz, swift, gadget, pysph.
    #[arg(long, value_name = "FORMAT", value_parser = ["auto", "csv", "npz", "swift", "gadget", "pysph"])]
    pub format: Option<String>,
    /// The particle group of an HDF5 snapshot: PartType0 (gas; the default for SWIFT and
    /// GADGET), or a PySPH particle array's name (default: the only one, or `fluid`).
    #[arg(long = "type", value_name = "GROUP")]
    pub particle_type: Option<String>,
    /// The fields to evaluate, comma-separated: datasets of the snapshot's group (a dataset of
    /// n × c values, like Velocities, becomes the fields Velocities_x, …), arrays of a .npz, or
    /// columns of a CSV (default: every column or array that is not a coordinate, vol, m, rho
    /// or h; required for HDF5).
    #[arg(long, value_name = "LIST")]
    pub fields: Option<String>,
}

impl InputArgs {
    /// `--fields` as names (empty entries dropped, so `a,,b` is `a,b`).
    pub fn field_list(&self) -> Option<Vec<String>> {
        self.fields.as_ref().map(|list| {
            list.split(',')
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(str::to_string)
                .collect()
        })
    }

    /// The format `--format` names, or the one the file shows.
    pub fn format(&self, path: &Path) -> Result<Format, Failure> {
        match self.format.as_deref() {
            Some("csv") => Ok(Format::Csv),
            Some("npz") => Ok(Format::Npz),
            Some("swift") => Ok(Format::Swift),
            Some("gadget") => Ok(Format::Gadget),
            Some("pysph") => Ok(Format::Pysph),
            // clap allows only the names above.
            _ => detect(path),
        }
    }
}

/// The format of `path` by its content (see `--format`): the extension only matters in the note
/// that says when it disagrees.
fn detect(path: &Path) -> Result<Format, Failure> {
    match sniff(path, "--particles")? {
        Content::Hdf5 => hdf5_layout(path),
        Content::Zip => Ok(Format::Npz),
        Content::Npy => Err(Failure(format!(
            "{}: a .npy file holds one array without names; particles need named arrays: save them \
             with numpy.savez as a .npz (x, y, z or coords, vol or m and rho, h, fields)",
            path.display()
        ))),
        Content::Text => Ok(Format::Csv),
        Content::Binary => Err(unreadable(
            path,
            "--particles",
            "an HDF5 snapshot, a .npz archive nor CSV text",
        )),
    }
}

#[cfg(feature = "hdf5")]
fn hdf5_layout(path: &Path) -> Result<Format, Failure> {
    super::hdf5::detect_layout(path)
}

#[cfg(not(feature = "hdf5"))]
fn hdf5_layout(path: &Path) -> Result<Format, Failure> {
    Err(super::no_hdf5(path))
}
