//! The choice of a reader: the one `--format` names, or the one the file's content shows (and,
//! built without `hdf5`, the message for an HDF5 file).

use super::content::{Content, sniff, unreadable};
use super::model::Format;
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
    Err(no_hdf5(path))
}

/// The one message of a build without the `hdf5` feature given an HDF5 file: what to rebuild.
#[cfg(not(feature = "hdf5"))]
pub fn no_hdf5(path: &Path) -> Failure {
    Failure(format!(
        "{}: an HDF5 file (by its signature), and this ksph was built without HDF5 support: rebuild it \
         with the `hdf5` feature (`cargo install --path cli --features hdf5`; it needs the HDF5 C \
         library, on Debian `apt-get install libhdf5-dev pkg-config`), or convert the file to .npz or CSV",
        path.display()
    ))
}
