//! A cell list for one fixed smoothing length: particles sorted by cell, positions and volumes
//! stored in that order (structure of arrays), so that the candidates of a target are a few
//! contiguous runs of memory.
//!
//! Cells are `R h / 2` wide: the support ball of any target lies in the `5^d` cells around its
//! own, and along x those cells are adjacent in memory, so a target's candidates are `5^{d−1}`
//! contiguous runs. The k-d tree (`neighbours.rs`) serves every other smoothing mode.
//!
//! In a periodic box (docs/method.md §11) the grid spans the box along each periodic axis, with
//! a whole number of cells at least `R h / 2` wide, and the `5^d` cells around a target wrap
//! around: a run that comes through a face carries the period `σ_i = ±L_i` its particles' offsets
//! must lose, `x_j − x − σ`, the nearest image for every particle inside the support (the same
//! exact subtraction as `PeriodicBox::nearest`).

use crate::search::counting::{self, Buckets};
use crate::search::particles::ParticleSet;
use crate::search::periodic::PeriodicBox;
use rayon::prelude::*;

/// Cells per axis around a target's own cell on each side.
pub(crate) const REACH: usize = 2;

/// Grid geometry.
#[derive(Clone, Debug)]
pub(crate) struct Grid {
    pub dim: usize,
    origin: [f64; 3],
    /// Cells per unit length, per axis (they differ along periodic axes, where a whole number
    /// of cells fills the period).
    inv_size: [f64; 3],
    /// Cells stored per axis: the whole grid's, or a window's ([`Grid::windowed`]).
    pub counts: [usize; 3],
    /// The whole grid's cells per axis, and the first stored cell along each (0 for the whole
    /// grid).
    global: [usize; 3],
    base: [usize; 3],
    /// The period of each periodic axis.
    period: [Option<f64>; 3],
}

impl Grid {
    /// The grid for support radius `radius = R h` over particles with bounding box `lo..hi`
    /// (`len` of them) in `periodic`, or `None` when it would need far more cells than there are
    /// particles. Along a periodic axis the box decides and `lo`, `hi` are not read.
    pub fn layout(
        dim: usize,
        radius: f64,
        mut lo: [f64; 3],
        hi: [f64; 3],
        len: usize,
        periodic: Option<&PeriodicBox>,
    ) -> Option<Grid> {
        let size = radius / REACH as f64;
        let mut counts = [1usize; 3];
        let mut inv_size = [1.0 / size; 3];
        let mut period = [None; 3];
        let limit = 8 * len + 1024;
        let mut total = 1.0f64;
        for i in 0..dim {
            let n = match periodic.and_then(|b| b.length(i)) {
                Some(l) => {
                    // Whole cells at least `size` wide fill the period; `R h ≤ L/2` gives
                    // at least four, and the window needs that many to cross one face only.
                    let n = (l / size).floor();
                    if !(n.is_finite() && n >= 2.0 * REACH as f64) {
                        return None;
                    }
                    lo[i] = periodic.expect("periodic").origin()[i];
                    inv_size[i] = n / l;
                    period[i] = Some(l);
                    n
                }
                None => ((hi[i] - lo[i]) / size).floor() + 1.0,
            };
            if !n.is_finite() {
                return None;
            }
            total *= n;
            if total > limit as f64 {
                return None;
            }
            counts[i] = n as usize;
        }
        Some(Grid {
            dim,
            origin: lo,
            inv_size,
            counts,
            global: counts,
            base: [0; 3],
            period,
        })
    }

    /// This grid with only the cells `base[i] .. base[i] + count[i]` of each axis stored
    /// (wrapping along a periodic axis): one rank's window of the whole grid
    /// (`ksph::distributed`). A particle's cell is computed on the whole grid exactly as without
    /// a window, then stored relative to `base`, so the cells, their order around a target and
    /// their particles are the whole grid's.
    #[cfg_attr(not(feature = "mpi"), allow(dead_code))]
    pub fn windowed(&self, base: [usize; 3], count: [usize; 3]) -> Grid {
        let mut g = self.clone();
        for i in 0..self.dim {
            assert!(
                base[i] < self.global[i] && count[i] >= 1 && count[i] <= self.global[i],
                "a window inside the grid"
            );
            if self.period[i].is_none() {
                assert!(base[i] + count[i] <= self.global[i], "a window inside the grid");
            }
        }
        g.base = base;
        g.counts = count;
        g
    }

    /// The stored index along `axis` of the whole grid's cell `c`, if the window stores it.
    #[inline]
    fn local(&self, axis: usize, c: usize) -> Option<usize> {
        let n = self.global[axis];
        let l = if self.period[axis].is_some() {
            (c + n - self.base[axis]) % n
        } else {
            c.checked_sub(self.base[axis])?
        };
        (l < self.counts[axis]).then_some(l)
    }

    /// The whole grid's cell of stored index `l` along `axis`.
    #[inline]
    fn global_of(&self, axis: usize, l: usize) -> usize {
        match self.period[axis] {
            Some(_) => (l + self.base[axis]) % self.global[axis],
            None => l + self.base[axis],
        }
    }

    /// The whole grid's cell of `x` (clamped into the grid), along each axis.
    #[inline]
    pub fn global_cell_of(&self, x: &[f64; 3]) -> [usize; 3] {
        let mut c = [0; 3];
        for i in 0..self.dim {
            let v = ((x[i] - self.origin[i]) * self.inv_size[i]).floor();
            c[i] = if v.is_finite() && v > 0.0 {
                (v as usize).min(self.global[i] - 1)
            } else {
                0
            };
        }
        c
    }

    /// Whether the window stores the cell of `x`.
    #[cfg_attr(not(feature = "mpi"), allow(dead_code))]
    pub fn stores(&self, x: &[f64; 3]) -> bool {
        let c = self.global_cell_of(x);
        (0..self.dim).all(|i| self.local(i, c[i]).is_some())
    }

    /// The period of each axis (`None`: open).
    #[cfg_attr(not(feature = "mpi"), allow(dead_code))]
    pub fn period(&self) -> [Option<f64>; 3] {
        self.period
    }

    /// The narrowest cell width over the axes of the dimension.
    #[cfg_attr(not(feature = "mpi"), allow(dead_code))]
    pub fn min_width(&self) -> f64 {
        (0..self.dim)
            .map(|i| 1.0 / self.inv_size[i])
            .fold(f64::INFINITY, f64::min)
    }

    /// The cell of `x`, clamped into the grid (a target outside it is placed in the nearest cell;
    /// the distance test then finds what, if anything, is in reach). In a window, a point
    /// outside it is placed in the window's nearest stored cell along each axis (no particle is:
    /// `ksph::distributed` keeps only those it stores).
    #[inline]
    pub fn cell_of(&self, x: &[f64; 3]) -> [usize; 3] {
        let mut c = self.global_cell_of(x);
        for (i, ci) in c.iter_mut().enumerate().take(self.dim) {
            *ci = match self.local(i, *ci) {
                Some(l) => l,
                None if self.period[i].is_none() && *ci < self.base[i] => 0,
                None => self.counts[i] - 1,
            };
        }
        c
    }

    #[inline]
    pub fn linear(&self, c: [usize; 3]) -> usize {
        c[0] + self.counts[0] * (c[1] + self.counts[1] * c[2])
    }

    pub fn cells(&self) -> usize {
        self.counts[..self.dim].iter().product()
    }

    /// Whether any axis is periodic.
    pub fn is_periodic(&self) -> bool {
        self.period.iter().any(Option::is_some)
    }

    /// The cells within [`REACH`] of cell `c` along `axis`, as up to two segments
    /// `(first, last, σ)` of consecutive cells whose particles' offsets lose `σ` (`±L` for cells
    /// reached through a periodic face, else 0), in the order of the unwrapped axis.
    fn window(&self, axis: usize, c: usize) -> ([(usize, usize, f64); 2], usize) {
        let n = self.global[axis];
        let mut out = [(0, 0, 0.0); 2];
        match self.period[axis] {
            Some(l) if axis < self.dim => {
                // Unwrapped cells c − REACH ..= c + REACH; n ≥ 2 REACH (checked by `build`), so
                // they cross at most one face.
                let (lo, hi) = (c as isize - REACH as isize, (c + REACH) as isize);
                let n = n as isize;
                let mut len = 0;
                let mut start = lo;
                while start <= hi {
                    let wraps = start.div_euclid(n);
                    let end = hi.min((wraps + 1) * n - 1);
                    let first = (start - wraps * n) as usize;
                    let last = (end - wraps * n) as usize;
                    out[len] = (first, last, (-wraps) as f64 * l);
                    len += 1;
                    start = end + 1;
                }
                (out, len)
            }
            _ if axis < self.dim => {
                out[0] = (c.saturating_sub(REACH), (c + REACH).min(n - 1), 0.0);
                (out, 1)
            }
            _ => (out, 1),
        }
    }

    /// [`Grid::window`] around stored cell `c`, as runs of stored cells: each segment cut to the
    /// cells the window stores, in the same order (without a window, the segments themselves).
    fn stored_window(&self, axis: usize, c: usize) -> ([(usize, usize, f64); 5], usize) {
        let mut out = [(0, 0, 0.0); 5];
        if axis >= self.dim {
            return (out, 1);
        }
        let (segments, n) = self.window(axis, self.global_of(axis, c));
        let mut len = 0;
        for &(first, last, sigma) in &segments[..n] {
            let mut run: Option<(usize, usize)> = None;
            for g in first..=last {
                run = match (self.local(axis, g), run) {
                    (Some(l), Some((a, b))) if l == b + 1 => Some((a, l)),
                    (Some(l), Some((a, b))) => {
                        out[len] = (a, b, sigma);
                        len += 1;
                        Some((l, l))
                    }
                    (Some(l), None) => Some((l, l)),
                    (None, Some((a, b))) => {
                        out[len] = (a, b, sigma);
                        len += 1;
                        None
                    }
                    (None, None) => None,
                };
            }
            if let Some((a, b)) = run {
                out[len] = (a, b, sigma);
                len += 1;
            }
        }
        (out, len)
    }
}

/// The smallest and largest coordinate along each axis of the dimension (0 beyond it), on
/// every worker. Minimum and maximum in the total order (`−0 < +0`), so that the grouping of
/// the reduction cannot choose the sign of a zero; a zero's sign moves no particle's cell either
/// (`x − (±0)` and `hi − (±0)` differ only in the sign of a zero result, which `floor` keeps and
/// `Grid` reads as cell 0 either way).
fn bounding_box(dim: usize, positions: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let pick = |a: f64, b: f64, keep_b: std::cmp::Ordering| if b.total_cmp(&a) == keep_b { b } else { a };
    let (mut lo, mut hi) = positions
        .par_iter()
        .with_min_len(1 << 12)
        .fold(
            || ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
            |(mut lo, mut hi), p| {
                for i in 0..3 {
                    lo[i] = pick(lo[i], p[i], std::cmp::Ordering::Less);
                    hi[i] = pick(hi[i], p[i], std::cmp::Ordering::Greater);
                }
                (lo, hi)
            },
        )
        .reduce(
            || ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
            |(mut lo, mut hi), (l, h)| {
                for i in 0..3 {
                    lo[i] = pick(lo[i], l[i], std::cmp::Ordering::Less);
                    hi[i] = pick(hi[i], h[i], std::cmp::Ordering::Greater);
                }
                (lo, hi)
            },
        );
    for i in dim..3 {
        (lo[i], hi[i]) = (0.0, 0.0);
    }
    (lo, hi)
}

/// Particles sorted by cell.
#[derive(Debug)]
pub(crate) struct SortedParticles {
    pub grid: Grid,
    /// Cell `c` holds sorted positions `start[c]..start[c + 1]`.
    pub start: Vec<u32>,
    /// Sorted position → particle index.
    pub order: Vec<u32>,
    /// Sorted positions, one array per axis of the dimension (the others are empty).
    pub pos: [Vec<f64>; 3],
    pub volume: Vec<f64>,
}

impl SortedParticles {
    /// The cell list for support radius `radius = R h`, or `None` when the grid would need far
    /// more cells than there are particles (a smoothing length tiny against the cloud's extent),
    /// where the k-d tree is the better index.
    pub fn build(particles: &ParticleSet, radius: f64) -> Option<SortedParticles> {
        let dim = particles.dim();
        let grid = match particles.frame() {
            // One rank's share of a larger set: the whole set's grid (`ksph::distributed`).
            Some(f) => {
                let grid = Grid::layout(dim, radius, f.lo, f.hi, f.len, particles.periodic_box())?;
                match f.window {
                    Some((base, count)) => grid.windowed(base, count),
                    None => grid,
                }
            }
            None => {
                let (lo, hi) = bounding_box(dim, particles.positions());
                Grid::layout(dim, radius, lo, hi, particles.len(), particles.periodic_box())?
            }
        };
        // Every pass over the particles runs on every worker, the counting sort too.
        let cells: Vec<usize> = particles
            .positions()
            .par_iter()
            .map(|p| grid.linear(grid.cell_of(p)))
            .collect();
        let Buckets { start, order } = counting::sort(&cells, grid.cells());
        let p = particles.positions();
        let pos = std::array::from_fn(|i| {
            if i < dim {
                order.par_iter().map(|&j| p[j as usize][i]).collect()
            } else {
                Vec::new()
            }
        });
        let volume = order.par_iter().map(|&j| particles.volumes()[j as usize]).collect();
        Some(SortedParticles {
            grid,
            start,
            order,
            pos,
            volume,
        })
    }

    /// `max |f_j|` over the particles of every cell, for one field in sorted order.
    pub fn cell_max(&self, field: &[f64]) -> Vec<f64> {
        self.start
            .par_windows(2)
            .with_min_len(1 << 12)
            .map(|w| {
                field[w[0] as usize..w[1] as usize]
                    .iter()
                    .fold(0.0, |m: f64, v| m.max(v.abs()))
            })
            .collect()
    }

    /// The contiguous runs of cells (linear indices `lo..=hi`) in the `5^d` cells around cell
    /// `c`; their particles are `start[lo]..start[hi + 1]`. `shifts` gets each run's periods
    /// `σ` (docs/method.md §11; zero in an open box): its particles' offsets are `x_j − x − σ`.
    pub fn runs(&self, c: [usize; 3], out: &mut Vec<(usize, usize)>, shifts: &mut Vec<[f64; 3]>) {
        out.clear();
        shifts.clear();
        let g = &self.grid;
        let (xs, nx) = g.stored_window(0, c[0]);
        let (ys, ny) = g.stored_window(1, c[1]);
        let (zs, nz) = g.stored_window(2, c[2]);
        for &(z0, z1, sz) in &zs[..nz] {
            for z in z0..=z1 {
                for &(y0, y1, sy) in &ys[..ny] {
                    for y in y0..=y1 {
                        for &(x0, x1, sx) in &xs[..nx] {
                            let (lo, hi) = (g.linear([x0, y, z]), g.linear([x1, y, z]));
                            if self.start[hi + 1] > self.start[lo] {
                                out.push((lo, hi));
                                shifts.push([sx, sy, sz]);
                            }
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::search::particles::Frame;

    /// The candidates of a target, as particle indices of `to_whole` and their periods.
    fn candidates(s: &SortedParticles, x: &[f64; 3], to_whole: &[usize]) -> Vec<(usize, [f64; 3])> {
        let (mut runs, mut shifts) = (Vec::new(), Vec::new());
        s.runs(s.grid.cell_of(x), &mut runs, &mut shifts);
        let mut out = Vec::new();
        for (&(lo, hi), &sigma) in runs.iter().zip(&shifts) {
            for k in s.start[lo]..s.start[hi + 1] {
                out.push((to_whole[s.order[k as usize] as usize], sigma));
            }
        }
        out
    }

    /// The cell list of a cloud large enough for the parallel counting sort is the same with
    /// one worker and with three, bit for bit, and sorted stably: each cell's particles in index
    /// order (several share a cell, so a part placed out of turn would show).
    #[test]
    fn the_sort_is_the_same_on_any_number_of_workers() {
        let mut state = 19u64;
        let n = 70_000;
        let coords: Vec<f64> = (0..2 * n)
            .map(|_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = (state >> 11) as f64 / (1u64 << 53) as f64;
                u * u
            })
            .collect();
        let volumes: Vec<f64> = (0..n).map(|j| 1.0 + j as f64).collect();
        let set = ParticleSet::new(2, &coords).unwrap().with_volumes(volumes).unwrap();
        let radius = 4.0 / (n as f64).sqrt();
        let build = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let s = SortedParticles::build(&set, radius).unwrap();
                let parts = crate::search::counting::parts(n, s.grid.cells());
                (s, parts)
            })
        };
        let ((one, _), (three, parts)) = (build(1), build(3));
        assert!(parts > 1, "the parallel branch ({parts} parts)");
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
        assert_eq!(one.grid.counts, three.grid.counts);
        assert_eq!((&one.start, &one.order), (&three.start, &three.order));
        for i in 0..2 {
            assert_eq!(bits(&one.pos[i]), bits(&three.pos[i]));
        }
        assert_eq!(bits(&one.volume), bits(&three.volume));
        let mut crowded = 0;
        for c in 0..one.grid.cells() {
            let members = &one.order[one.start[c] as usize..one.start[c + 1] as usize];
            assert!(members.windows(2).all(|w| w[0] < w[1]), "cell {c} in index order");
            for &j in members {
                assert_eq!(one.grid.linear(one.grid.cell_of(&set.position(j as usize))), c);
            }
            crowded += usize::from(members.len() >= 8);
        }
        assert!(crowded > 100, "{crowded} crowded cells");
    }

    /// A window of the grid (`ksph::distributed`) holding the particles of its cells, in index
    /// order, gives every target at least `REACH` cells inside it the whole grid's candidates in
    /// the whole grid's order, with the same periods, in an open box and across a periodic face.
    #[test]
    fn a_window_gives_the_whole_grids_candidates_in_order() {
        let mut state = 7u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let n = 3000;
        let coords: Vec<f64> = (0..2 * n).map(|_| next()).collect();
        let radius = 0.1;
        for periodic in [false, true] {
            let boxed = |set: ParticleSet| match periodic {
                true => set
                    .with_periodic_box(PeriodicBox::new(&[0.0, 0.0], &[1.0, 1.0]).unwrap())
                    .unwrap(),
                false => set,
            };
            let whole_set = boxed(ParticleSet::new(2, &coords).unwrap());
            let whole = SortedParticles::build(&whole_set, radius).unwrap();
            let g = &whole.grid;
            // Along x a window across the face (periodic) or at the upper end (open).
            let nx = g.counts[0];
            let base = [if periodic { nx - 3 } else { nx - 10 }, 2, 0];
            let count = [10, 9, 1];
            let window = g.windowed(base, count);
            let keep: Vec<usize> = (0..n).filter(|&j| window.stores(&whole_set.position(j))).collect();
            assert!(keep.len() < n / 2, "the window holds part of the particles");
            let sub: Vec<f64> = keep.iter().flat_map(|&j| coords[2 * j..2 * j + 2].to_vec()).collect();
            let mut lo = [0.0; 3];
            let mut hi = [0.0; 3];
            for i in 0..2 {
                lo[i] = coords.iter().skip(i).step_by(2).copied().fold(f64::INFINITY, f64::min);
                hi[i] = coords
                    .iter()
                    .skip(i)
                    .step_by(2)
                    .copied()
                    .fold(f64::NEG_INFINITY, f64::max);
            }
            let frame = Frame {
                lo,
                hi,
                len: n,
                window: Some((base, count)),
            };
            let part_set = boxed(ParticleSet::new(2, &sub).unwrap()).with_frame(frame);
            let part = SortedParticles::build(&part_set, radius).unwrap();
            let identity: Vec<usize> = (0..n).collect();
            let mut checked = 0;
            for &j in &keep {
                let x = whole_set.position(j);
                let c = part.grid.cell_of(&x);
                if (0..2).any(|i| c[i] < REACH || c[i] + REACH >= count[i]) {
                    continue;
                }
                let want = candidates(&whole, &x, &identity);
                assert!(!want.is_empty());
                assert_eq!(candidates(&part, &x, &keep), want, "particle {j}, periodic {periodic}");
                checked += 1;
            }
            assert!(checked > 50, "{checked} targets checked");
        }
    }
}
