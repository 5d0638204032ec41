//! A cell list for one fixed smoothing length: particles sorted by cell, positions and volumes
//! stored in that order (structure of arrays), so that the candidates of a target are a few
//! contiguous runs of memory.
//!
//! Cells are `R h / 2` wide: the support ball of any target lies in the `5^d` cells around its
//! own, and along x those cells are adjacent in memory, so a target's candidates are `5^{d−1}`
//! contiguous runs. The k-d tree (`neighbours.rs`) serves every other smoothing mode.

use crate::search::particles::ParticleSet;
use rayon::prelude::*;

/// Cells per axis around a target's own cell on each side.
pub(crate) const REACH: usize = 2;

/// Grid geometry.
#[derive(Clone, Debug)]
pub(crate) struct Grid {
    pub dim: usize,
    origin: [f64; 3],
    inv_size: f64,
    pub counts: [usize; 3],
}

impl Grid {
    /// The cell of `x`, clamped into the grid (a target outside it is placed in the nearest cell;
    /// the distance test then finds what, if anything, is in reach).
    #[inline]
    pub fn cell_of(&self, x: &[f64; 3]) -> [usize; 3] {
        let mut c = [0; 3];
        for i in 0..self.dim {
            let v = ((x[i] - self.origin[i]) * self.inv_size).floor();
            c[i] = if v.is_finite() && v > 0.0 {
                (v as usize).min(self.counts[i] - 1)
            } else {
                0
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
        let size = radius / REACH as f64;
        let mut lo = [0.0f64; 3];
        let mut hi = [0.0f64; 3];
        for i in 0..dim {
            lo[i] = particles.positions().iter().map(|p| p[i]).fold(f64::INFINITY, f64::min);
            hi[i] = particles
                .positions()
                .iter()
                .map(|p| p[i])
                .fold(f64::NEG_INFINITY, f64::max);
        }
        let mut counts = [1usize; 3];
        let limit = 8 * particles.len() + 1024;
        let mut total = 1.0f64;
        for i in 0..dim {
            let n = ((hi[i] - lo[i]) / size).floor() + 1.0;
            if !n.is_finite() {
                return None;
            }
            total *= n;
            if total > limit as f64 {
                return None;
            }
            counts[i] = n as usize;
        }
        let grid = Grid {
            dim,
            origin: lo,
            inv_size: 1.0 / size,
            counts,
        };
        // The maps over all particles run on every worker; the counting sort is serial.
        let cells: Vec<usize> = particles
            .positions()
            .par_iter()
            .map(|p| grid.linear(grid.cell_of(p)))
            .collect();
        // Counting sort by cell.
        let mut start = vec![0u32; grid.cells() + 1];
        for &c in &cells {
            start[c + 1] += 1;
        }
        for c in 0..grid.cells() {
            start[c + 1] += start[c];
        }
        let mut next = start.clone();
        let mut order = vec![0u32; cells.len()];
        for (j, &c) in cells.iter().enumerate() {
            order[next[c] as usize] = j as u32;
            next[c] += 1;
        }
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
            .windows(2)
            .map(|w| {
                field[w[0] as usize..w[1] as usize]
                    .iter()
                    .fold(0.0, |m: f64, v| m.max(v.abs()))
            })
            .collect()
    }

    /// The contiguous runs of cells (linear indices `lo..=hi`) in the `5^d` cells around cell
    /// `c`; their particles are `start[lo]..start[hi + 1]`.
    pub fn runs(&self, c: [usize; 3], out: &mut Vec<(usize, usize)>) {
        out.clear();
        let g = &self.grid;
        let span = |i: usize| {
            if i < g.dim {
                (c[i].saturating_sub(REACH), (c[i] + REACH).min(g.counts[i] - 1))
            } else {
                (0, 0)
            }
        };
        let (x0, x1) = span(0);
        let (y0, y1) = span(1);
        let (z0, z1) = span(2);
        for z in z0..=z1 {
            for y in y0..=y1 {
                let (lo, hi) = (g.linear([x0, y, z]), g.linear([x1, y, z]));
                if self.start[hi + 1] > self.start[lo] {
                    out.push((lo, hi));
                }
            }
        }
    }
}
