//! Farthest-point k-centre clustering (Gonzalez) of the sources, run inside each cell of a
//! coarse grid: every source ends within `r` of its cluster's centre, a source of the cluster.
//! One global run would cost `O(N K)` for `K` clusters; per cell it costs `O(N K_cell)`, with
//! `K_cell` about `(side / r)^d`, and the cells also index the clusters for the targets' search.

use rayon::prelude::*;
use std::collections::HashMap;

/// Coarse cells are this many cluster radii wide.
const CELL_IN_RADII: f64 = 4.0;

/// The clusters, sorted by coarse cell.
pub(crate) struct Clusters {
    pub centre: Vec<[f64; 3]>,
    /// The largest distance of a member from the centre, in units of `h`.
    pub radius: Vec<f64>,
    /// Members of cluster `c`: `members[start[c]..start[c + 1]]`.
    pub members: Vec<u32>,
    pub start: Vec<usize>,
    pub grid: Grid,
}

/// The coarse grid: one global origin, cells of one side, clusters by cell.
pub(crate) struct Grid {
    pub dim: usize,
    pub origin: [f64; 3],
    pub side: f64,
    /// Cell → range of clusters.
    pub cells: HashMap<[i64; 3], (u32, u32)>,
}

impl Grid {
    pub fn cell_of(&self, x: &[f64; 3]) -> [i64; 3] {
        let mut c = [0i64; 3];
        for i in 0..self.dim {
            c[i] = ((x[i] - self.origin[i]) / self.side).floor() as i64;
        }
        c
    }

    /// The cluster ranges of every cell that meets the box `x ± reach`, into `out`.
    pub fn around(&self, x: &[f64; 3], reach: f64, out: &mut Vec<(u32, u32)>) {
        out.clear();
        let lo = self.cell_of(&std::array::from_fn(|i| x[i] - reach));
        let hi = self.cell_of(&std::array::from_fn(|i| x[i] + reach));
        let span = |i: usize| if i < self.dim { lo[i]..=hi[i] } else { 0..=0 };
        for a in span(0) {
            for b in span(1) {
                for c in span(2) {
                    if let Some(&range) = self.cells.get(&[a, b, c]) {
                        out.push(range);
                    }
                }
            }
        }
    }
}

fn dist2(a: &[f64; 3], b: &[f64; 3], dim: usize) -> f64 {
    (0..dim).map(|i| (a[i] - b[i]) * (a[i] - b[i])).sum()
}

/// Clusters of radius at most `r · h` (`r` in units of `h`).
pub(crate) fn k_centre(points: &[[f64; 3]], dim: usize, h: f64, r: f64) -> Clusters {
    let side = CELL_IN_RADII * r * h;
    let mut origin = [0.0; 3];
    for i in 0..dim {
        origin[i] = points.iter().map(|p| p[i]).fold(f64::INFINITY, f64::min);
    }
    let mut grid = Grid {
        dim,
        origin,
        side,
        cells: HashMap::new(),
    };
    let mut order: Vec<(u32, [i64; 3])> = points
        .par_iter()
        .enumerate()
        .map(|(j, p)| (j as u32, grid.cell_of(p)))
        .collect();
    order.par_sort_unstable_by_key(|&(j, c)| (c, j));
    // Runs of one cell.
    let mut runs = Vec::new();
    let mut s = 0;
    for i in 1..=order.len() {
        if i == order.len() || order[i].1 != order[s].1 {
            runs.push(s..i);
            s = i;
        }
    }
    let limit = (r * h) * (r * h);
    let per_cell: Vec<Vec<(usize, f64, Vec<u32>)>> = runs
        .par_iter()
        .map(|run| {
            let idx: Vec<u32> = order[run.clone()].iter().map(|&(j, _)| j).collect();
            let n = idx.len();
            let mut centres = vec![0usize];
            let mut owner = vec![0usize; n];
            let mut d2: Vec<f64> = idx
                .iter()
                .map(|&j| dist2(&points[j as usize], &points[idx[0] as usize], dim))
                .collect();
            loop {
                let (far, &worst) = d2
                    .iter()
                    .enumerate()
                    .max_by(|a, b| a.1.total_cmp(b.1))
                    .expect("a cell is not empty");
                if worst <= limit {
                    break;
                }
                let c = centres.len();
                centres.push(far);
                let cp = points[idx[far] as usize];
                for i in 0..n {
                    let d = dist2(&points[idx[i] as usize], &cp, dim);
                    if d < d2[i] {
                        d2[i] = d;
                        owner[i] = c;
                    }
                }
            }
            let mut out: Vec<(usize, f64, Vec<u32>)> =
                centres.iter().map(|&c| (idx[c] as usize, 0.0, Vec::new())).collect();
            for i in 0..n {
                let o = &mut out[owner[i]];
                o.1 = o.1.max(d2[i]);
                o.2.push(idx[i]);
            }
            out
        })
        .collect();
    let (mut centre, mut radius, mut start) = (Vec::new(), Vec::new(), vec![0]);
    let mut members = Vec::with_capacity(points.len());
    for (run, cell) in runs.iter().zip(per_cell) {
        let first = centre.len() as u32;
        for (c, r2, of_c) in cell {
            centre.push(points[c]);
            radius.push(r2.sqrt() / h);
            members.extend(of_c);
            start.push(members.len());
        }
        grid.cells.insert(order[run.start].1, (first, centre.len() as u32));
    }
    Clusters {
        centre,
        radius,
        members,
        start,
        grid,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_source_is_within_the_radius_of_its_centre() {
        let mut seed = 7u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for dim in 1..=3 {
            let points: Vec<[f64; 3]> = (0..3000)
                .map(|_| {
                    let mut p = [0.0; 3];
                    for v in p.iter_mut().take(dim) {
                        *v = 10.0 * next() - 3.0;
                    }
                    p
                })
                .collect();
            let (h, r) = (0.8, 0.5);
            let c = k_centre(&points, dim, h, r);
            let mut seen = vec![false; points.len()];
            for k in 0..c.centre.len() {
                assert!(c.radius[k] <= r + 1e-12);
                for &j in &c.members[c.start[k]..c.start[k + 1]] {
                    assert!(!seen[j as usize]);
                    seen[j as usize] = true;
                    let d = dist2(&points[j as usize], &c.centre[k], dim).sqrt() / h;
                    assert!(d <= c.radius[k] * (1.0 + 1e-12) + 1e-300);
                    // The centre lies in the cell the grid files the cluster under.
                    let cell = c.grid.cell_of(&c.centre[k]);
                    let (s, e) = c.grid.cells[&cell];
                    assert!((s as usize..e as usize).contains(&k));
                }
            }
            assert!(seen.iter().all(|&s| s), "every source in a cluster");
        }
    }
}
