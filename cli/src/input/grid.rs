//! Regular grids of targets: `--grid 512x512 [--slice z=0.5] [--extent 0:1,0:1]`. The grid
//! spans the axes that are not sliced, in x, y, z order; its points are the centres of equal
//! cells covering the extent (default: the run's box, from `--box` or the snapshot's header, else
//! the particles' bounding box), so that a periodic box is covered without repeating a face. Targets are in
//! C order with x fastest: an array of shape `[ny, nx]` (or `[nz, ny, nx]`) in NumPy and HDF5,
//! and VTK's point order.

use crate::failure::Failure;
use crate::flags::grid::GridArgs;
use crate::input::snapshot::Snapshot;

const AXES: [&str; 3] = ["x", "y", "z"];

/// A regular grid over some axes of a `dim`-dimensional space, the others fixed by slices.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    pub dim: usize,
    /// The grid's axes (0 = x), increasing.
    pub axes: Vec<usize>,
    /// Points along each grid axis.
    pub counts: Vec<usize>,
    /// The extent along each grid axis.
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    /// `(axis, value)` of each sliced axis.
    pub slices: Vec<(usize, f64)>,
}

fn axis_of(name: &str, dim: usize, flag: &str) -> Result<usize, Failure> {
    match AXES[..dim].iter().position(|a| *a == name.trim()) {
        Some(a) => Ok(a),
        None => Err(Failure(format!(
            "{flag}: {name:?} is not an axis of these {dim}-D particles ({})",
            AXES[..dim].join(", ")
        ))),
    }
}

fn number(text: &str, flag: &str) -> Result<f64, Failure> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(Failure(format!("{flag}: {:?} is not a finite number", text.trim()))),
    }
}

impl Grid {
    /// The grid the flags ask for over the particles of `snapshot`; `known_box` is the box's
    /// range per axis where the run has one (`--box`, a periodic header box), `bounds` the
    /// particles' bounding box ([`bounding_box`], over every process).
    pub fn from_args(
        args: &GridArgs,
        snapshot: &Snapshot,
        known_box: Option<&[Option<(f64, f64)>]>,
        bounds: &[(f64, f64)],
    ) -> Result<Option<Grid>, Failure> {
        let Some(spec) = &args.grid else {
            return Ok(None);
        };
        let dim = snapshot.dim;
        let mut slices = Vec::new();
        for s in &args.slice {
            let flag = format!("--slice {s}");
            let Some((axis, value)) = s.split_once('=') else {
                return Err(Failure(format!("{flag}: give AXIS=VALUE, e.g. z=0.5")));
            };
            let axis = axis_of(axis, dim, &flag)?;
            if slices.iter().any(|&(a, _)| a == axis) {
                return Err(Failure(format!("{flag}: the axis {} is sliced twice", AXES[axis])));
            }
            slices.push((axis, number(value, &flag)?));
        }
        slices.sort_by_key(|&(a, _)| a);
        let axes: Vec<usize> = (0..dim).filter(|a| !slices.iter().any(|&(s, _)| s == *a)).collect();
        let flag = format!("--grid {spec}");
        let counts: Vec<usize> = spec
            .split(['x', 'X', '×'])
            .map(|c| match c.trim().parse::<usize>() {
                Ok(n) if n >= 1 => Ok(n),
                _ => Err(Failure(format!(
                    "{flag}: {c:?} is not a point count ≥ 1 (give e.g. 512x512)"
                ))),
            })
            .collect::<Result<_, _>>()?;
        if axes.is_empty() {
            return Err(Failure(format!(
                "{flag}: every axis is sliced; leave at least one to grid"
            )));
        }
        if counts.len() != axes.len() {
            let names: Vec<&str> = axes.iter().map(|&a| AXES[a]).collect();
            return Err(Failure(format!(
                "{flag}: {} count{} for the {} grid ax{} {} (the particles are {dim}-D{})",
                counts.len(),
                if counts.len() == 1 { "" } else { "s" },
                axes.len(),
                if axes.len() == 1 { "is" } else { "es" },
                names.join(", "),
                if slices.is_empty() {
                    ""
                } else {
                    ", less the sliced axes"
                }
            )));
        }
        let total = counts.iter().try_fold(1usize, |a, &c| a.checked_mul(c));
        if total.is_none_or(|t| t > u32::MAX as usize) {
            return Err(Failure(format!("{flag}: too many points")));
        }
        let (lower, upper) = match &args.extent {
            Some(text) => parse_extent(text, &axes)?,
            None => default_extent(snapshot, &axes, known_box, bounds),
        };
        Ok(Some(Grid {
            dim,
            axes,
            counts,
            lower,
            upper,
            slices,
        }))
    }

    pub fn len(&self) -> usize {
        self.counts.iter().product()
    }

    /// The cell size along grid axis `g`.
    pub fn spacing(&self, g: usize) -> f64 {
        (self.upper[g] - self.lower[g]) / self.counts[g] as f64
    }

    fn centre(&self, g: usize, i: usize) -> f64 {
        self.lower[g] + (i as f64 + 0.5) * self.spacing(g)
    }

    /// `(axis, cell centres)` along each grid axis.
    pub fn axis_centres(&self) -> Vec<(usize, Vec<f64>)> {
        self.axes
            .iter()
            .enumerate()
            .map(|(g, &a)| (a, (0..self.counts[g]).map(|i| self.centre(g, i)).collect()))
            .collect()
    }

    /// The array shape, slowest axis first: `[ny, nx]`.
    pub fn array_shape(&self) -> Vec<usize> {
        self.counts.iter().rev().copied().collect()
    }

    /// The targets, row-major `len × dim`, the first grid axis fastest.
    pub fn targets(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.len() * self.dim);
        let mut index = vec![0usize; self.axes.len()];
        for _ in 0..self.len() {
            let mut p = [0.0; 3];
            for &(a, v) in &self.slices {
                p[a] = v;
            }
            for (g, &a) in self.axes.iter().enumerate() {
                p[a] = self.centre(g, index[g]);
            }
            out.extend_from_slice(&p[..self.dim]);
            for (i, &count) in index.iter_mut().zip(&self.counts) {
                *i += 1;
                if *i < count {
                    break;
                }
                *i = 0;
            }
        }
        out
    }

    /// `z = 0.5`: the slices, for titles (empty without).
    pub fn slice_text(&self) -> String {
        self.slices
            .iter()
            .map(|&(a, v)| format!("{} = {v}", AXES[a]))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The grid's description in the `.npz` attributes.
    pub fn describe_json(&self) -> serde_json::Value {
        serde_json::json!({
            "axes": self.axes.iter().map(|&a| AXES[a]).collect::<Vec<_>>(),
            "counts": self.counts,
            "lower": self.lower,
            "upper": self.upper,
            "spacing": (0..self.axes.len()).map(|g| self.spacing(g)).collect::<Vec<_>>(),
            "points": "cell centres",
            "array_order": "C order, the last grid axis slowest (shape [ny, nx])",
            "slices": self.slices.iter().map(|&(a, v)| serde_json::json!({"axis": AXES[a], "value": v})).collect::<Vec<_>>(),
        })
    }
}

fn parse_extent(text: &str, axes: &[usize]) -> Result<(Vec<f64>, Vec<f64>), Failure> {
    let flag = format!("--extent {text}");
    let ranges: Vec<&str> = text.split(',').collect();
    if ranges.len() != axes.len() {
        return Err(Failure(format!(
            "{flag}: {} range{} for {} grid ax{} (give lo:hi per grid axis, e.g. 0:1,0:1)",
            ranges.len(),
            if ranges.len() == 1 { "" } else { "s" },
            axes.len(),
            if axes.len() == 1 { "is" } else { "es" }
        )));
    }
    let mut lower = Vec::new();
    let mut upper = Vec::new();
    for r in ranges {
        let Some((a, b)) = r.split_once(':') else {
            return Err(Failure(format!("{flag}: {r:?} is not a range lo:hi")));
        };
        let (a, b) = (number(a, &flag)?, number(b, &flag)?);
        if b <= a || !(b - a).is_finite() {
            return Err(Failure(format!("{flag}: the range {r:?} is empty (it needs lo < hi)")));
        }
        lower.push(a);
        upper.push(b);
    }
    Ok((lower, upper))
}

/// The run's box (`--box`, or a periodic header box), else the header's box (`[0, L]` per axis),
/// else the particles' bounding box (a degenerate axis widened by one unit so that the grid has a
/// size).
fn default_extent(
    snapshot: &Snapshot,
    axes: &[usize],
    known_box: Option<&[Option<(f64, f64)>]>,
    bounds: &[(f64, f64)],
) -> (Vec<f64>, Vec<f64>) {
    let mut lower = Vec::new();
    let mut upper = Vec::new();
    for &a in axes {
        let from_run = known_box.and_then(|b| b.get(a).copied().flatten());
        let from_header = snapshot
            .box_size
            .as_ref()
            .and_then(|b| b.get(a).copied())
            .filter(|&l| l.is_finite() && l > 0.0)
            .map(|l| (0.0, l));
        let (lo, hi) = match from_run.or(from_header) {
            Some(range) => range,
            None => {
                let (lo, hi) = bounds[a];
                if hi > lo { (lo, hi) } else { (lo - 0.5, lo + 0.5) }
            }
        };
        lower.push(lo);
        upper.push(hi);
    }
    (lower, upper)
}

/// The particles' lowest and highest coordinate per axis (`(∞, −∞)` where there are none).
pub fn bounding_box(snapshot: &Snapshot) -> Vec<(f64, f64)> {
    (0..snapshot.dim)
        .map(|a| {
            let values = snapshot.coords.chunks_exact(snapshot.dim).map(|p| p[a]);
            values.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)))
        })
        .collect()
}
