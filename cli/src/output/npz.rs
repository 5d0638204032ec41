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
use ndarray_npy::{NpzWriter, WriteNpyExt};
use std::fs::File;
use std::io::{self, BufWriter, Seek, SeekFrom, Write};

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

pub fn write_npz(file: &mut File, r: &Results) -> Result<(), String> {
    let e = |e: ndarray_npy::WriteNpzError| reason(&e);
    let mut npz = NpzWriter::new_compressed(BufWriter::new(AfterError { file, failed: false }));
    let axes = ["x", "y", "z"];
    match r.grid {
        Some(g) => {
            for (a, centres) in g.axis_centres() {
                npz.add_array(axes[a], &Array1::from(centres)).map_err(e)?;
            }
        }
        None => {
            for (a, name) in axes.iter().enumerate().take(r.dim) {
                let c: Vec<f64> = r.targets.chunks_exact(r.dim).map(|p| p[a]).collect();
                npz.add_array(*name, &Array1::from(c)).map_err(e)?;
            }
        }
    }
    for column in r.data().chain(r.estimates()) {
        npz.add_array(column.name.as_str(), &shaped(r, column.values)?)
            .map_err(e)?;
    }
    let n = r.evaluation.len();
    let rcond: Vec<f64> = (0..n).map(|t| r.evaluation.rcond(t).unwrap_or(f64::NAN)).collect();
    npz.add_array("rcond", &shaped(r, rcond)?).map_err(e)?;
    let status: Vec<u8> = (0..n).map(|t| status_code(r.evaluation.status(t))).collect();
    npz.add_array("status", &shaped(r, status)?).map_err(e)?;
    if (0..n).any(|t| r.evaluation.lambda(t).is_some()) {
        let lambda: Vec<f64> = (0..n).map(|t| r.evaluation.lambda(t).unwrap_or(f64::NAN)).collect();
        npz.add_array("lambda", &shaped(r, lambda)?).map_err(e)?;
    }
    if let Some(ratio) = r.fit_ratios() {
        npz.add_array("fit_ratio", &shaped(r, ratio)?).map_err(e)?;
    }
    if r.extra.h_used {
        let h: Vec<f64> = (0..n).map(|t| r.evaluation.scale(t)).collect();
        npz.add_array("h_used", &shaped(r, h)?).map_err(e)?;
    }
    if r.extra.order_used {
        let used: Vec<u32> = (0..n).map(|t| r.evaluation.order_used(t)).collect();
        npz.add_array("order_used", &shaped(r, used)?).map_err(e)?;
    }
    let json = attributes_json(r).into_bytes();
    npz.add_array("attributes_json", &Array1::from(json)).map_err(e)?;
    npz.finish().map_err(e)?;
    Ok(())
}

/// The one quantity (checked before the work) as an array of the targets' shape.
pub fn write_npy(file: &mut File, r: &Results) -> Result<(), String> {
    let column = r.data().next().ok_or("no quantity to write")?;
    shaped(r, column.values)?
        .write_npy(BufWriter::new(file))
        .map_err(|e| reason(&e))
}
