//! A periodic box (docs/method.md §11): along a periodic axis of length `L` space wraps around,
//! and the offset that enters a target's system is the nearest image of `x_j − x`. This file
//! holds the box, its checks, and the arithmetic every search path shares: wrapping a point into
//! the box, the nearest-image offset, and the images of a target that a plain (non-periodic)
//! index must be queried at. The k-d tree (`index.rs`) and the cell list (`cells.rs`) use it.
//!
//! Conventions, decided once here:
//!
//! - **Particles must lie in the closed box** `[o_i, o_i + L_i]` along every periodic axis
//!   (tested as `0 ≤ fl(x_i − o_i) ≤ L_i`); one outside is an error naming the particle and the
//!   axis ([`Error::OutsideBox`]). They are not moved silently: a particle far outside usually
//!   means a wrong box or wrong units. [`PeriodicBox::wrap`] wraps coordinates explicitly for data
//!   that drifted out (a snapshot written between two box wraps).
//! - **Targets may lie anywhere**: a target stands for all its images, and is replaced by the one
//!   inside the box before the search (the results are the same up to the rounding of that
//!   wrap, `ε |x|`).
//! - **The nearest image** of an offset `d = fl(x_j − x)` between two points of the box is
//!   `d − L` if `d > L/2`, `d + L` if `d < −L/2`, else `d`. For `|d| ≤ 2L` the subtraction is
//!   exact (Sterbenz), so the wrapped offset carries only the one rounding of `x_j − x`, as in
//!   an open box (docs/method.md §4, step 1).
//! - **A support `R h` larger than `L_i/2`** along a periodic axis is refused
//!   ([`Error::SupportExceedsBox`]): two images of one particle are `L_i` apart, so with
//!   `R h ≤ L_i/2` at most one of them is strictly inside the support, and the nearest-image rule
//!   drops nothing. Above it, a particle would have to be counted twice.

use crate::error::Error;
use rayon::prelude::*;

/// The axis names, for messages.
const AXES: [char; 3] = ['x', 'y', 'z'];

/// A box with an origin and, per axis, a period `L_i` or none (an open axis).
///
/// ```
/// use ksph::{ParticleSet, PeriodicBox};
///
/// // The unit square, periodic along x and y.
/// let unit = PeriodicBox::new(&[0.0, 0.0], &[1.0, 1.0])?;
/// let p = ParticleSet::new(2, &[0.1, 0.5, 0.9, 0.5])?.with_periodic_box(unit)?;
/// assert!(p.periodic_box().is_some());
///
/// // A channel: periodic along x only, walls along y.
/// let channel = PeriodicBox::with_open_axes(&[0.0, 0.0], &[Some(2.0), None])?;
/// assert_eq!((channel.length(0), channel.length(1)), (Some(2.0), None));
///
/// // A particle outside the box is an error naming it and the axis.
/// let e = ParticleSet::new(2, &[0.5, 1.5])?.with_periodic_box(PeriodicBox::new(&[0.0, 0.0], &[1.0, 1.0])?);
/// assert!(e.unwrap_err().to_string().contains("particle 0 has y = 1.5"));
/// # Ok::<(), ksph::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct PeriodicBox {
    dim: usize,
    origin: [f64; 3],
    lengths: [Option<f64>; 3],
}

/// The images of a target that a plain index must be queried at: shifts `s ∈ {−1, 0, 1}^d`,
/// the image being `x + Σ_i s_i L_i e_i` (at most `3^d`; `2^d` when the radius is at most `L/2`).
pub(crate) struct Images {
    len: usize,
    shifts: [[i8; 3]; 27],
}

impl Images {
    pub fn iter(&self) -> impl Iterator<Item = [i8; 3]> + '_ {
        self.shifts[..self.len].iter().copied()
    }
}

impl PeriodicBox {
    /// A box periodic along every axis: `origin` and `lengths` have one entry per axis (1 to 3),
    /// the origin finite, the lengths finite and `> 0`. The box is `[o_i, o_i + L_i]`.
    pub fn new(origin: &[f64], lengths: &[f64]) -> Result<PeriodicBox, Error> {
        let lengths: Vec<Option<f64>> = lengths.iter().map(|&l| Some(l)).collect();
        PeriodicBox::with_open_axes(origin, &lengths)
    }

    /// A box periodic along the axes with `Some(L_i)` and open along those with `None` (whose
    /// origin is not used). At least one axis must be periodic.
    pub fn with_open_axes(origin: &[f64], lengths: &[Option<f64>]) -> Result<PeriodicBox, Error> {
        let dim = origin.len();
        if !(1..=3).contains(&dim) {
            return Err(Error::Dimension { dim });
        }
        if lengths.len() != dim {
            return Err(Error::Length {
                what: format!("the periodic box's lengths (one per axis of its {dim}-D origin)"),
                expected: dim,
                found: lengths.len(),
            });
        }
        let mut b = PeriodicBox {
            dim,
            origin: [0.0; 3],
            lengths: [None; 3],
        };
        for (i, (&o, &l)) in origin.iter().zip(lengths).enumerate() {
            if let Some(l) = l {
                if !o.is_finite() {
                    return Err(Error::BadBox {
                        what: format!("its origin along {} is {o}, which is not finite", AXES[i]),
                    });
                }
                if !(l.is_finite() && l > 0.0) {
                    return Err(Error::BadBox {
                        what: format!("its length along {} is {l}; lengths must be finite and > 0", AXES[i]),
                    });
                }
                b.origin[i] = o;
                b.lengths[i] = Some(l);
            }
        }
        if b.lengths.iter().all(Option::is_none) {
            return Err(Error::BadBox {
                what: "no axis is periodic".into(),
            });
        }
        Ok(b)
    }

    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The origin `o` (one entry per axis; 0 along open axes).
    pub fn origin(&self) -> &[f64] {
        &self.origin[..self.dim]
    }

    /// The period along `axis`, `None` for an open axis (or an axis beyond the dimension).
    pub fn length(&self, axis: usize) -> Option<f64> {
        self.lengths.get(axis).copied().flatten()
    }

    /// The periodic axes and their lengths.
    pub fn periodic_axes(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        (0..self.dim).filter_map(|i| self.lengths[i].map(|l| (i, l)))
    }

    /// Wraps row-major `n × dim` coordinates into the box along its periodic axes (each value
    /// moved by a whole number of periods, up to the rounding of that move): for data that
    /// drifted out of the box, before [`crate::ParticleSet::with_periodic_box`]. Coordinates
    /// already inside are left as they are, bit for bit. Non-finite values are left as they are
    /// (the particle set rejects them).
    pub fn wrap(&self, coords: &mut [f64]) {
        for point in coords.chunks_exact_mut(self.dim) {
            for (i, v) in point.iter_mut().enumerate() {
                if let Some(l) = self.lengths[i] {
                    *v = wrap_value(*v, self.origin[i], l);
                }
            }
        }
    }

    /// `x` wrapped into the box (see [`PeriodicBox::wrap`]).
    pub(crate) fn wrap_point(&self, x: &mut [f64; 3]) {
        for (i, l) in self.periodic_axes() {
            x[i] = wrap_value(x[i], self.origin[i], l);
        }
    }

    /// The first periodic axis along which `x` is outside the closed box, with the bounds.
    fn outside(&self, x: &[f64; 3]) -> Option<(usize, f64, f64)> {
        self.periodic_axes()
            .find(|&(i, l)| !inside(x[i], self.origin[i], l))
            .map(|(i, l)| (i, self.origin[i], self.origin[i] + l))
    }

    /// Every position is in the box, else the first that is not, by particle and axis.
    pub(crate) fn check_positions(&self, positions: &[[f64; 3]]) -> Result<(), Error> {
        // The first (leftmost, on every worker).
        match positions
            .par_iter()
            .with_min_len(1 << 12)
            .enumerate()
            .find_map_first(|(j, p)| self.outside(p).map(|o| (j, p, o)))
        {
            None => Ok(()),
            Some((index, p, (axis, lo, hi))) => Err(Error::OutsideBox {
                index,
                axis: AXES[axis],
                value: p[axis],
                lo,
                hi,
            }),
        }
    }

    /// Refuses a support radius `radius = R h` above half the shortest period; `what` names the
    /// smoothing length (`"the smoothing length"`, `"the smoothing length of particle 4"`) and
    /// `item` the particle or target it belongs to.
    pub(crate) fn check_support(
        &self,
        what: impl FnOnce() -> String,
        item: Option<(&'static str, usize)>,
        h: f64,
        radius: f64,
    ) -> Result<(), Error> {
        let (axis, length) = self
            .periodic_axes()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("a box has a periodic axis");
        if radius > 0.5 * length {
            return Err(Error::SupportExceedsBox {
                what: what(),
                item,
                h,
                radius,
                axis: AXES[axis],
                length,
            });
        }
        Ok(())
    }

    /// The nearest image of `d = x_j − x` (both in the box, so `|d_i| ≤ L_i`) and the shift
    /// `s` with `nearest = d − s L` componentwise. Exact: `d ∓ L` is a Sterbenz subtraction.
    #[inline]
    pub(crate) fn nearest(&self, mut d: [f64; 3]) -> ([f64; 3], [i8; 3]) {
        let mut s = [0i8; 3];
        for (i, l) in self.periodic_axes() {
            let half = 0.5 * l;
            // Loops only for a point outside the box (which no caller passes); bounded then.
            while d[i] > half {
                d[i] -= l;
                s[i] += 1;
            }
            while d[i] < -half {
                d[i] += l;
                s[i] -= 1;
            }
        }
        (d, s)
    }

    /// The image `x + s L` a plain index is queried at.
    #[inline]
    pub(crate) fn image(&self, x: &[f64; 3], s: [i8; 3]) -> [f64; 3] {
        let mut y = *x;
        for (i, l) in self.periodic_axes() {
            y[i] += s[i] as f64 * l;
        }
        y
    }

    /// The radius to query a plain index with around an image so that it finds every particle
    /// whose exact nearest-image offset is within `radius`: the image `x + s L` is rounded (by
    /// up to `ε/2 |x_i + s_i L_i|` per component) and the index rounds its own distance, so the
    /// query is widened by `8 ε (radius + Σ_i (|x_i| + L_i))`, far more than both. The caller
    /// tests every candidate's exact offset.
    pub(crate) fn query_radius(&self, x: &[f64; 3], radius: f64) -> f64 {
        let scale: f64 = (0..self.dim).map(|i| x[i].abs() + self.lengths[i].unwrap_or(0.0)).sum();
        radius + 8.0 * f64::EPSILON * (radius + scale)
    }

    /// The images of `x` (in the box) whose ball of radius `radius` can hold a particle of the
    /// box: along a periodic axis, the shift `+1` when `x_i − radius < o_i` (the particles near
    /// the upper face are near `x + L`), `−1` when `x_i + radius > o_i + L_i`.
    pub(crate) fn images(&self, x: &[f64; 3], radius: f64) -> Images {
        let mut per_axis = [[0i8; 3]; 3];
        let mut counts = [1usize; 3];
        for (i, l) in self.periodic_axes() {
            let t = x[i] - self.origin[i];
            if t < radius {
                per_axis[i][counts[i]] = 1;
                counts[i] += 1;
            }
            if l - t < radius {
                per_axis[i][counts[i]] = -1;
                counts[i] += 1;
            }
        }
        let mut images = Images {
            len: 0,
            shifts: [[0; 3]; 27],
        };
        for &sz in &per_axis[2][..counts[2]] {
            for &sy in &per_axis[1][..counts[1]] {
                for &sx in &per_axis[0][..counts[0]] {
                    images.shifts[images.len] = [sx, sy, sz];
                    images.len += 1;
                }
            }
        }
        images
    }
}

/// `0 ≤ fl(v − o) ≤ L`: the closed box, tested so that `o + L` and a box given by its corners
/// (`L = fl(hi − lo)`) both contain their upper face.
fn inside(v: f64, o: f64, l: f64) -> bool {
    let t = v - o;
    (0.0..=l).contains(&t)
}

/// `v` moved by a whole number of periods into `[o, o + L]` (`v` itself when it is inside).
fn wrap_value(v: f64, o: f64, l: f64) -> f64 {
    if !v.is_finite() || inside(v, o, l) {
        return v;
    }
    let t = v - o;
    let t = (t - l * (t / l).floor()).clamp(0.0, l);
    let mut w = o + t;
    // The rounding of `o + t` can land a hair outside; step back in by ulps.
    while w - o > l {
        w = w.next_down();
    }
    while w - o < 0.0 {
        w = w.next_up();
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nearest_image_is_exact_and_wrapping_stays_inside() {
        let b = PeriodicBox::new(&[0.1, -3.0], &[1.0, 0.7]).unwrap();
        // x_j near the upper face, x near the lower one: one period less, exactly.
        let (d, s) = b.nearest([1.05 - 0.15, 0.0, 0.0]);
        assert_eq!((d[0], s[0]), ((1.05 - 0.15) - 1.0, 1));
        let (d, s) = b.nearest([-0.6, 0.36, 0.0]);
        assert_eq!((d, s), ([-0.6 + 1.0, 0.36 - 0.7, 0.0], [-1, 1, 0]));
        // Exactly half a period is not moved (it is never inside a support of at most L/2).
        assert_eq!(b.nearest([0.5, -0.35, 0.0]).1, [0, 0, 0]);
        let mut x = vec![1.1, -3.0, 0.1 + 7.3, -1e-300, -0.9, 5.0, f64::NAN, 1.0];
        b.wrap(&mut x);
        assert_eq!(x[..2], [1.1, -3.0], "inside (the upper face too): untouched");
        for p in x[2..6].chunks(2) {
            assert!(b.outside(&[p[0], p[1], 0.0]).is_none(), "{p:?}");
        }
        assert!(x[6].is_nan());
        assert!((x[2] - 0.4).abs() < 1e-14, "{}", x[2]);
    }

    #[test]
    fn images_cover_the_faces_within_reach() {
        let b = PeriodicBox::with_open_axes(&[0.0, 0.0, 0.0], &[Some(1.0), Some(1.0), None]).unwrap();
        let shifts = |x: [f64; 3], r: f64| -> Vec<[i8; 3]> { b.images(&x, r).iter().collect() };
        assert_eq!(shifts([0.5, 0.5, 9.0], 0.2), [[0, 0, 0]]);
        assert_eq!(shifts([0.1, 0.5, 9.0], 0.2), [[0, 0, 0], [1, 0, 0]]);
        assert_eq!(shifts([0.1, 0.95, 0.0], 0.2).len(), 4);
        // A radius above the period needs both neighbours along the axis.
        assert_eq!(shifts([0.5, 0.5, 0.0], 1.1).len(), 9);
    }

    #[test]
    fn bad_boxes_are_refused_by_name() {
        let msg = |r: Result<PeriodicBox, Error>| r.unwrap_err().to_string();
        assert!(msg(PeriodicBox::new(&[0.0, 0.0], &[1.0, 0.0])).contains("length along y is 0"));
        assert!(msg(PeriodicBox::new(&[0.0, f64::NAN], &[1.0, 1.0])).contains("origin along y"));
        assert!(msg(PeriodicBox::new(&[0.0], &[1.0, 1.0])).contains("lengths"));
        assert!(msg(PeriodicBox::new(&[], &[])).contains("dimension 0"));
        assert!(msg(PeriodicBox::with_open_axes(&[0.0], &[None])).contains("no axis is periodic"));
        // The origin of an open axis is not used, so it may be anything.
        assert!(PeriodicBox::with_open_axes(&[f64::NAN, 0.0], &[None, Some(1.0)]).is_ok());
    }
}
