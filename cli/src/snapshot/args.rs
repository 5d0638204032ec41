//! The input flags of `ksph approx` (`--format`, `--type`, `--fields`), flattened into its
//! arguments, and the choice of a reader from them and the file itself.

use super::Format;
use crate::Failure;
use clap::Args;
use std::io::Read;
use std::path::Path;

/// The first bytes of every HDF5 file (the format's signature).
pub const HDF5_SIGNATURE: [u8; 8] = *b"\x89HDF\r\n\x1a\n";

/// How to read the particle file.
#[derive(Args, Debug, Default, Clone)]
pub struct InputArgs {
    /// The particle file's format: auto (default: .npz by extension, HDF5 by its signature and
    /// then SWIFT, GADGET or PySPH by its groups, anything else CSV), csv, npz, swift, gadget,
    /// pysph.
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

/// The format of `path` by its extension and first bytes (see `--format`).
fn detect(path: &Path) -> Result<Format, Failure> {
    let extension = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    match extension.as_deref() {
        Some("npz") => return Ok(Format::Npz),
        Some("npy") => {
            return Err(Failure(format!(
                "{}: a .npy file holds one array without names; particles need named arrays: save them \
                 with numpy.savez as a .npz (x, y, z or coords, vol or m and rho, h, fields)",
                path.display()
            )));
        }
        _ => {}
    }
    let mut head = [0u8; 8];
    let is_hdf5 = std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .is_ok()
        && head == HDF5_SIGNATURE;
    if !is_hdf5 {
        return Ok(Format::Csv);
    }
    hdf5_layout(path)
}

#[cfg(feature = "hdf5")]
fn hdf5_layout(path: &Path) -> Result<Format, Failure> {
    super::hdf5::detect_layout(path)
}

#[cfg(not(feature = "hdf5"))]
fn hdf5_layout(path: &Path) -> Result<Format, Failure> {
    Err(Failure(format!(
        "{}: an HDF5 file, but this build of ksph was made without the `hdf5` feature",
        path.display()
    )))
}
