//! Everything written. The results of `approx` in the input's world: CSV (stdout or a file),
//! `.npz`, `.npy` (one quantity), HDF5 and, for grids, VTK image data (`.vti`) and maps
//! (`image`), the format chosen by the extension of `--out`; the other subcommands' files:
//! `vtu` (audit), `tradeoff` (CSV, JSON, SVG), `plot` (SVG figures), `table` (text tables);
//! `progress` and `timings` on stderr. What the writers of `approx` get is in `results`, below
//! them and this file, which only chooses and opens. Every output is written as `safe_file` says:
//! a file under a temporary name beside its target (links followed) and renamed when complete, so
//! that a failed run leaves nothing that looks like a result; a device or pipe written through.
//!
//! In the array formats a target that is not ok has no numbers: its cells hold NaN, the arrays'
//! "no data" value, and its `status` entry says why (docs/formats.md).

// Without the `hdf5` feature the parts that only the HDF5 layouts use (unit attributes, header
// copies, the smoothing-length conventions of SWIFT and GADGET) are unused, not wrong.
#![cfg_attr(not(feature = "hdf5"), allow(dead_code, unused_imports))]

pub mod audit;
mod columns;
pub mod csv;
pub mod fonts;
#[cfg(feature = "hdf5")]
mod hdf5;
pub mod image;
mod info;
mod npz;
pub mod plot;
pub mod progress;
mod results;
pub mod safe_file;
pub mod table;
pub mod timings;
pub mod tradeoff;
mod vti;
pub mod vtu;

pub use results::{Results, RunInfo};
pub use safe_file::{Need, OutputFile};

use crate::failure::Failure;
use std::io::{BufWriter, Write};
use std::path::Path;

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

/// Where the results go: `--out`'s path in the format of its extension, or standard output
/// (CSV) without `--out` or with `--out -`. Written as [`safe_file`] says.
pub struct Destination {
    out: OutputFile,
    format: OutputFormat,
    /// `--compress-npz`: deflate the `.npz` arrays (stored otherwise).
    compress: bool,
}

impl Destination {
    /// Opens `--out` (before the work), checking that its format can hold this run's results;
    /// `compress`: `--compress-npz` (checked with the flags to go with a `.npz`).
    pub fn open(out: Option<&Path>, grid: bool, compress: bool) -> Result<Destination, Failure> {
        let path = match out {
            Some(p) if p != Path::new("-") => p,
            // `-` has no extension: CSV.
            _ => {
                return Ok(Destination {
                    out: OutputFile::stdout(Need::Stream)?,
                    format: OutputFormat::Csv,
                    compress: false,
                });
            }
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
        // A zip archive seeks; HDF5 is written by path; `.npy` takes a file.
        let need = match format {
            OutputFormat::Csv | OutputFormat::Vti => Need::Stream,
            OutputFormat::Npz | OutputFormat::Npy | OutputFormat::Hdf5 => Need::File,
        };
        Ok(Destination {
            out: OutputFile::create("--out", path, need)?,
            format,
            compress,
        })
    }

    /// Checks what can be checked before the work: `.npy` holds one quantity.
    pub fn check(&self, quantities: &[String]) -> Result<(), Failure> {
        if self.format == OutputFormat::Npy && quantities.len() != 1 {
            return Err(Failure(format!(
                "--out {}: a .npy file holds one quantity, and this run has {} ({}); choose one with --fields \
                 and --derivs, or write .npz, .h5 or .vti",
                self.out.path().display(),
                quantities.len(),
                quantities.join(", ")
            )));
        }
        Ok(())
    }

    /// Writes everything and puts it in place.
    pub fn write(self, results: &Results) -> Result<(), Failure> {
        let Destination {
            mut out,
            format,
            compress,
        } = self;
        let written = match format {
            OutputFormat::Csv => write_csv(BufWriter::new(&mut out), results).map_err(|e| e.to_string()),
            OutputFormat::Npz => out
                .file()
                .map_err(|e| e.to_string())
                .and_then(|f| npz::write_npz(f, results, compress)),
            OutputFormat::Npy => out
                .file()
                .map_err(|e| e.to_string())
                .and_then(|f| npz::write_npy(f, results)),
            OutputFormat::Vti => match results.grid {
                Some(grid) => vti::write(BufWriter::new(&mut out), results, grid).map_err(|e| e.to_string()),
                None => Err("VTK image data (.vti) holds a regular grid".into()),
            },
            #[cfg(feature = "hdf5")]
            OutputFormat::Hdf5 => hdf5::write(out.temp_path(), results).map_err(|e| hdf5_reason(&e, out.temp_path())),
            #[cfg(not(feature = "hdf5"))]
            OutputFormat::Hdf5 => Err("writing HDF5 needs the `hdf5` feature".into()),
        };
        written.map_err(|e| out.cannot(&e))?;
        out.commit()
    }
}

/// The reason of an HDF5 failure in one line: the system's message where the library gives an
/// errno (its own text spans lines, with a time stamp and the temporary's name), else its text on
/// one line without the temporary's name.
#[cfg(feature = "hdf5")]
fn hdf5_reason(e: &::hdf5::Error, temp: &Path) -> String {
    let text = e.to_string();
    let errno = text
        .split("errno = ")
        .nth(1)
        .and_then(|rest| rest.split(|c: char| !c.is_ascii_digit()).next())
        .and_then(|n| n.parse::<i32>().ok());
    match errno {
        Some(n) if n > 0 => std::io::Error::from_raw_os_error(n).to_string(),
        _ => text
            .replace(&temp.display().to_string(), "the file")
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" "),
    }
}

fn write_csv<W: Write>(mut out: W, r: &Results) -> std::io::Result<()> {
    crate::output::csv::write(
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
