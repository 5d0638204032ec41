//! The particle set: positions, volumes, optional smoothing lengths, and the spatial index built
//! over them on first use (the fused pipeline for one fixed `h` never needs it: it sorts the
//! particles into a cell list of its own), and an optional periodic box. Everything is validated
//! here, so later stages never see bad input.

use crate::error::Error;
use crate::search::index::SpatialIndex;
use crate::search::periodic::PeriodicBox;
use rayon::prelude::*;

/// Particles `x_j` with volumes `ΔΩ_j > 0` and, optionally, their own smoothing lengths `h_j`.
#[derive(Debug)]
pub struct ParticleSet {
    dim: usize,
    positions: Vec<[f64; 3]>,
    volumes: Vec<f64>,
    smoothing_lengths: Option<Vec<f64>>,
    max_smoothing_length: f64,
    periodic: Option<PeriodicBox>,
    /// The frame the cell list is laid out in, when this set is one rank's share of a larger set
    /// (`ksph::distributed`); `None`: this set's own bounding box and size.
    frame: Option<Frame>,
    index: std::sync::OnceLock<SpatialIndex>,
}

/// The bounding box and particle count a cell list is laid out from (`cells.rs`): those of the
/// whole particle set, on a rank that holds part of it, so that every rank's grid has the
/// single-process grid's origin, cell size and cell count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Frame {
    pub lo: [f64; 3],
    pub hi: [f64; 3],
    pub len: usize,
    /// The cells of the whole grid this rank stores, `(first, count)` per axis
    /// (`Grid::windowed`): the cell list's memory follows the rank's region, not the whole run's.
    pub window: Option<([usize; 3], [usize; 3])>,
}

/// Checks a flat row-major `n × dim` coordinate array and returns padded points.
pub(crate) fn points(dim: usize, coords: &[f64], item: &'static str) -> Result<Vec<[f64; 3]>, Error> {
    if !(1..=3).contains(&dim) {
        return Err(Error::Dimension { dim });
    }
    if !coords.len().is_multiple_of(dim) {
        return Err(Error::Length {
            what: format!("the {item} coordinates ({dim} per {item})"),
            expected: coords.len().div_ceil(dim) * dim,
            found: coords.len(),
        });
    }
    // On every worker: the first bad coordinate (the leftmost, whatever the thread count), then
    // the copy.
    if let Some(at) = coords
        .par_iter()
        .with_min_len(MIN_LEN)
        .position_first(|v| !v.is_finite())
    {
        return Err(Error::NonFinite {
            what: format!("coordinate {}", ['x', 'y', 'z'][at % dim]),
            item,
            index: at / dim,
            value: coords[at],
        });
    }
    Ok(coords
        .par_chunks_exact(dim)
        .with_min_len(MIN_LEN)
        .map(|c| {
            let mut p = [0.0; 3];
            p[..dim].copy_from_slice(c);
            p
        })
        .collect())
}

/// Items per task at least in the checks and copies here (each item is a few instructions).
const MIN_LEN: usize = 1 << 12;

/// The first index at which `v` fails `ok` (the leftmost, on every worker).
fn first_bad(v: &[f64], ok: impl Fn(f64) -> bool + Sync) -> Option<usize> {
    v.par_iter().with_min_len(MIN_LEN).position_first(|&x| !ok(x))
}

impl ParticleSet {
    /// Particles from a row-major `n × dim` coordinate array, each with volume 1.
    ///
    /// ```
    /// let p = ksph::ParticleSet::new(2, &[0.0, 0.0, 1.0, 0.0, 0.0, 1.0]).unwrap();
    /// assert_eq!((p.len(), p.dim()), (3, 2));
    /// ```
    pub fn new(dim: usize, coords: &[f64]) -> Result<ParticleSet, Error> {
        let positions = points(dim, coords, "particle")?;
        if positions.is_empty() {
            return Err(Error::EmptyParticleSet);
        }
        if positions.len() > u32::MAX as usize {
            return Err(Error::Length {
                what: "the particle set (at most 2^32 − 1 particles)".into(),
                expected: u32::MAX as usize,
                found: positions.len(),
            });
        }
        Ok(ParticleSet {
            dim,
            volumes: (0..positions.len())
                .into_par_iter()
                .with_min_len(MIN_LEN)
                .map(|_| 1.0)
                .collect(),
            positions,
            smoothing_lengths: None,
            max_smoothing_length: 0.0,
            periodic: None,
            frame: None,
            index: std::sync::OnceLock::new(),
        })
    }

    /// Sets the volumes `ΔΩ_j`; each must be finite and `> 0`.
    pub fn with_volumes(mut self, volumes: Vec<f64>) -> Result<ParticleSet, Error> {
        self.check_len("the volumes", volumes.len())?;
        if let Some(index) = first_bad(&volumes, |v| v.is_finite() && v > 0.0) {
            let value = volumes[index];
            if !value.is_finite() {
                return Err(Error::NonFinite {
                    what: "volume".into(),
                    item: "particle",
                    index,
                    value,
                });
            }
            return Err(Error::NonPositiveVolume { index, value });
        }
        self.volumes = volumes;
        Ok(self)
    }

    /// Sets per-particle smoothing lengths `h_j` (the kernel of particle `j` uses `h_j`); each
    /// must be finite and `> 0`.
    pub fn with_smoothing_lengths(mut self, h: Vec<f64>) -> Result<ParticleSet, Error> {
        self.check_len("the smoothing lengths", h.len())?;
        if let Some(index) = first_bad(&h, |v| v.is_finite() && v > 0.0) {
            let value = h[index];
            if !value.is_finite() {
                return Err(Error::NonFinite {
                    what: "smoothing length".into(),
                    item: "particle",
                    index,
                    value,
                });
            }
            return Err(Error::NonPositiveSmoothingLength { index, value });
        }
        // The largest of positive finite numbers: the same in any grouping.
        self.max_smoothing_length = h.par_iter().with_min_len(MIN_LEN).copied().reduce(|| 0.0, f64::max);
        self.smoothing_lengths = Some(h);
        Ok(self)
    }

    /// Makes the particles live in a periodic box (docs/method.md §11): every search then wraps
    /// around the box's periodic axes, every offset is the nearest image, and a support `R h`
    /// above half a period is refused when the `Approximator` is built (or, for adaptive `h`, at
    /// evaluation). The box must have the particles' dimension, and every particle must lie in
    /// the closed box along each periodic axis: the first that does not is an
    /// [`Error::OutsideBox`] naming it and the axis ([`PeriodicBox::wrap`] moves data that drifted
    /// out back in). Targets may lie anywhere: each stands for its image inside the box.
    ///
    /// ```
    /// use ksph::{ParticleSet, PeriodicBox};
    /// let b = PeriodicBox::new(&[0.0], &[1.0])?;
    /// let p = ParticleSet::new(1, &[0.0, 0.25, 0.5, 0.75])?.with_periodic_box(b.clone())?;
    /// assert_eq!(p.periodic_box(), Some(&b));
    /// # Ok::<(), ksph::Error>(())
    /// ```
    pub fn with_periodic_box(mut self, periodic: PeriodicBox) -> Result<ParticleSet, Error> {
        if periodic.dim() != self.dim {
            return Err(Error::BadBox {
                what: format!(
                    "it is {}-dimensional but the particles are {}-dimensional",
                    periodic.dim(),
                    self.dim
                ),
            });
        }
        periodic.check_positions(&self.positions)?;
        self.periodic = Some(periodic);
        Ok(self)
    }

    /// Lays the cell list out in `frame` rather than in this set's own bounding box and size
    /// (`ksph::distributed`: a rank's particles are part of a larger set).
    #[cfg_attr(not(feature = "mpi"), allow(dead_code))]
    pub(crate) fn with_frame(mut self, frame: Frame) -> ParticleSet {
        self.frame = Some(frame);
        self
    }

    pub(crate) fn frame(&self) -> Option<&Frame> {
        self.frame.as_ref()
    }

    /// The periodic box, if the particles have one.
    pub fn periodic_box(&self) -> Option<&PeriodicBox> {
        self.periodic.as_ref()
    }

    fn check_len(&self, what: &str, found: usize) -> Result<(), Error> {
        if found != self.len() {
            return Err(Error::Length {
                what: what.into(),
                expected: self.len(),
                found,
            });
        }
        Ok(())
    }

    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Always `false`: an empty particle set is rejected at construction.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Position of particle `j` (components beyond the dimension are 0).
    pub fn position(&self, j: usize) -> [f64; 3] {
        self.positions[j]
    }

    pub fn positions(&self) -> &[[f64; 3]] {
        &self.positions
    }

    pub fn volumes(&self) -> &[f64] {
        &self.volumes
    }

    pub fn smoothing_lengths(&self) -> Option<&[f64]> {
        self.smoothing_lengths.as_deref()
    }

    pub(crate) fn max_smoothing_length(&self) -> f64 {
        self.max_smoothing_length
    }

    /// The k-d tree over the positions, built by the first caller (any thread).
    pub(crate) fn index(&self) -> &SpatialIndex {
        self.index
            .get_or_init(|| SpatialIndex::build(self.dim, &self.positions))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With several bad entries far apart, the error names the first, on three workers as on one.
    #[test]
    fn the_first_bad_entry_is_named_on_any_number_of_workers() {
        let n = 100_000;
        let mut coords: Vec<f64> = (0..2 * n).map(|i| i as f64 * 1e-6).collect();
        coords[2 * 70_000] = f64::NAN;
        coords[2 * 40_000 + 1] = f64::INFINITY;
        coords[2 * 90_000 + 1] = f64::NAN;
        let line: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let mut volumes = vec![1.0; n];
        volumes[80_000] = f64::NAN;
        volumes[50_000] = -1.0;
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                match ParticleSet::new(2, &coords) {
                    Err(Error::NonFinite { what, index, .. }) => {
                        assert_eq!((what.as_str(), index), ("coordinate y", 40_000));
                    }
                    other => panic!("{other:?}"),
                }
                let set = ParticleSet::new(1, &line).unwrap();
                match set.with_volumes(volumes.clone()) {
                    Err(Error::NonPositiveVolume { index, value }) => assert_eq!((index, value), (50_000, -1.0)),
                    other => panic!("{other:?}"),
                }
            });
        }
    }
}
