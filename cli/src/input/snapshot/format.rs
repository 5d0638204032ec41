//! The choice of a reader: the one `--format` names, or the one the file's content shows.

use super::Format;
use super::content::{Content, sniff, unreadable};
use crate::failure::Failure;
use crate::flags::input::InputArgs;
use std::path::Path;

/// The format `--format` names, or the one the file shows.
pub fn format_of(args: &InputArgs, path: &Path) -> Result<Format, Failure> {
    match args.format.as_deref() {
        Some("csv") => Ok(Format::Csv),
        Some("npz") => Ok(Format::Npz),
        Some("swift") => Ok(Format::Swift),
        Some("gadget") => Ok(Format::Gadget),
        Some("pysph") => Ok(Format::Pysph),
        // clap allows only the names above.
        _ => detect(path),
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
