//! `.npz` and `.npy` output (ndarray-npy). A `.npz` holds the target coordinates (`x`, `y`, `z`;
//! for a grid, the cell centres along each axis), one array per output column named as in the
//! CSV (`Density_x`; for a grid shaped like it, `[ny, nx]` or `[nz, ny, nx]`), `rcond`, `status`
//! (codes, see `status_legend`), `lambda` with `--lambda`, `h_used` with `--support adaptive`,
//! `order_used` with `--fallback`, and `attributes_json`: the run's
//! attributes as UTF-8 JSON bytes (`json.loads(bytes(f["attributes_json"]))`). A `.npy` holds one
//! quantity.

use super::results::{Results, status_code, status_legend};
use super::safe_file::reason;
use ndarray::{Array1, ArrayD, IxDyn};
use ndarray_npy::{NpzWriter, WritableElement, WriteNpyExt};
use std::fs::File;
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use zip::CompressionMethod;
use zip::write::SimpleFileOptions;

/// The file, but once a write failed every later byte is taken and dropped: a zip writer dropped
/// after a failure (a full disk) finalizes the archive again and prints that second failure on
/// stderr itself. The file is a temporary, removed on the failure anyway.
struct AfterError<'a> {
    file: &'a mut File,
    failed: bool,
}

impl Write for AfterError<'_> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if self.failed {
            return Ok(buf.len());
        }
        self.file.write(buf).inspect_err(|_| self.failed = true)
    }

    fn flush(&mut self) -> io::Result<()> {
        if self.failed {
            return Ok(());
        }
        self.file.flush().inspect_err(|_| self.failed = true)
    }
}

impl Seek for AfterError<'_> {
    fn seek(&mut self, to: SeekFrom) -> io::Result<u64> {
        self.file.seek(to)
    }
}

/// The array shape of per-target values: `[n]`, or the grid's (slowest axis first).
fn shape(r: &Results) -> Vec<usize> {
    match r.grid {
        Some(g) => g.array_shape(),
        None => vec![r.evaluation.len()],
    }
}

fn shaped<T: Clone>(r: &Results, values: Vec<T>) -> Result<ArrayD<T>, String> {
    ArrayD::from_shape_vec(IxDyn(&shape(r)), values).map_err(|e| e.to_string())
}

/// The run's attributes (and the status legend) as JSON text.
pub fn attributes_json(r: &Results) -> String {
    let mut map = serde_json::Map::new();
    for (k, v) in &r.info.pairs {
        map.insert(k.to_string(), serde_json::Value::String(v.clone()));
    }
    map.insert("status_codes".into(), status_legend().into());
    map.insert("no_data".into(), "NaN where status is not 0 (ok)".into());
    if let Some(g) = r.grid {
        map.insert("grid".into(), g.describe_json());
    }
    serde_json::Value::Object(map).to_string()
}

/// How each array goes into the archive: stored (as `numpy.savez`) or, with `--compress-npz`,
/// deflated (as `numpy.savez_compressed`); ZIP64 for an array of 4 GiB or more, which numpy
/// reads (a smaller one keeps the plain header every zip reader takes).
fn options(compress: bool, bytes: usize) -> SimpleFileOptions {
    let method = match compress {
        true => CompressionMethod::Deflated,
        false => CompressionMethod::Stored,
    };
    // The .npy header (at most a few hundred bytes) comes on top of the data.
    let large = bytes as u64 >= u64::from(u32::MAX) - 65_536;
    SimpleFileOptions::default()
        .compression_method(method)
        .large_file(large)
}

/// Writes the `.npz` archive. Every array is written from its values in one piece (the stored
/// zip entry only adds its CRC-32 on the way), so an uncompressed archive costs about what
/// copying its bytes costs; deflate is the slow part when `compress` asks for it.
pub fn write_npz(file: &mut File, r: &Results, compress: bool) -> Result<(), String> {
    let mut npz = NpzWriter::new_with_options(BufWriter::new(AfterError { file, failed: false }), options(compress, 0));
    let c = compress;
    let axes = ["x", "y", "z"];
    match r.grid {
        Some(g) => {
            for (a, centres) in g.axis_centres() {
                add(&mut npz, axes[a], &Array1::from(centres).into_dyn(), c)?;
            }
        }
        None => {
            for (a, name) in axes.iter().enumerate().take(r.dim) {
                let values: Vec<f64> = r.targets.chunks_exact(r.dim).map(|p| p[a]).collect();
                add(&mut npz, name, &Array1::from(values).into_dyn(), c)?;
            }
        }
    }
    for column in r.data().chain(r.estimates()) {
        add(&mut npz, column.name.as_str(), &shaped(r, column.values)?, c)?;
    }
    let n = r.evaluation.len();
    let rcond: Vec<f64> = (0..n).map(|t| r.evaluation.rcond(t).unwrap_or(f64::NAN)).collect();
    add(&mut npz, "rcond", &shaped(r, rcond)?, c)?;
    let status: Vec<u8> = (0..n).map(|t| status_code(r.evaluation.status(t))).collect();
    add(&mut npz, "status", &shaped(r, status)?, c)?;
    if (0..n).any(|t| r.evaluation.lambda(t).is_some()) {
        let lambda: Vec<f64> = (0..n).map(|t| r.evaluation.lambda(t).unwrap_or(f64::NAN)).collect();
        add(&mut npz, "lambda", &shaped(r, lambda)?, c)?;
    }
    if let Some(ratio) = r.fit_ratios() {
        add(&mut npz, "fit_ratio", &shaped(r, ratio)?, c)?;
    }
    if r.extra.h_used {
        let h: Vec<f64> = (0..n).map(|t| r.evaluation.scale(t)).collect();
        add(&mut npz, "h_used", &shaped(r, h)?, c)?;
    }
    if r.extra.order_used {
        let used: Vec<u32> = (0..n).map(|t| r.evaluation.order_used(t)).collect();
        add(&mut npz, "order_used", &shaped(r, used)?, c)?;
    }
    let json = attributes_json(r).into_bytes();
    add(&mut npz, "attributes_json", &Array1::from(json).into_dyn(), c)?;
    npz.finish().map_err(|e| reason(&e))?;
    Ok(())
}

/// Adds one array, stored or deflated as `compress` says.
fn add<W: Write + Seek, T: WritableElement>(
    npz: &mut NpzWriter<W>,
    name: &str,
    array: &ArrayD<T>,
    compress: bool,
) -> Result<(), String> {
    let bytes = array.len() * std::mem::size_of::<T>();
    npz.add_array_with_options(name, array, options(compress, bytes))
        .map_err(|e| reason(&e))
}

/// The one quantity (checked before the work) as an array of the targets' shape.
pub fn write_npy(file: &mut File, r: &Results) -> Result<(), String> {
    let column = r.data().next().ok_or("no quantity to write")?;
    shaped(r, column.values)?
        .write_npy(BufWriter::new(file))
        .map_err(|e| reason(&e))
}
