//! Fixed-radius and nearest-neighbour queries on kiddo's immutable k-d tree, for 1, 2 or 3
//! dimensions behind one type, in an open or a periodic box. kiddo has no periodic mode, so a
//! periodic query asks the plain tree at each image of the target that can reach a particle
//! (`PeriodicBox::images`) and keeps each particle from the image its nearest-image offset
//! belongs to: every particle is found once, with the exact offset of docs/method.md §11.

use crate::search::periodic::PeriodicBox;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use std::num::NonZero;

/// A k-d tree over the particle positions, one variant per dimension.
#[non_exhaustive]
pub enum SpatialIndex {
    D1(ImmutableKdTree<f64, 1>),
    D2(ImmutableKdTree<f64, 2>),
    D3(ImmutableKdTree<f64, 3>),
}

fn take<const D: usize>(x: &[f64; 3]) -> [f64; D] {
    std::array::from_fn(|i| x[i])
}

impl std::fmt::Debug for SpatialIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("SpatialIndex")
    }
}

impl SpatialIndex {
    /// Builds the tree over `positions` (components beyond `dim` are ignored).
    pub fn build(dim: usize, positions: &[[f64; 3]]) -> SpatialIndex {
        fn tree<const D: usize>(p: &[[f64; 3]]) -> ImmutableKdTree<f64, D> {
            let pts: Vec<[f64; D]> = p.iter().map(take::<D>).collect();
            // Construction fails only for more than u32::MAX points, which the particle set
            // rejects before getting here.
            ImmutableKdTree::new_from_slice(&pts).expect("fewer than 2^32 particles")
        }
        match dim {
            1 => SpatialIndex::D1(tree::<1>(positions)),
            2 => SpatialIndex::D2(tree::<2>(positions)),
            _ => SpatialIndex::D3(tree::<3>(positions)),
        }
    }

    /// Calls `f(index, squared distance)` for every particle within `radius` of `x` (inclusive).
    #[inline]
    pub fn for_each_within(&self, x: &[f64; 3], radius: f64, mut f: impl FnMut(u32, f64)) {
        let r2 = radius * radius;
        match self {
            SpatialIndex::D1(t) => t
                .query(&take::<1>(x))
                .within::<SquaredEuclidean<f64>>(r2)
                .unsorted()
                .visit(|r| f(r.item, r.distance)),
            SpatialIndex::D2(t) => t
                .query(&take::<2>(x))
                .within::<SquaredEuclidean<f64>>(r2)
                .unsorted()
                .visit(|r| f(r.item, r.distance)),
            SpatialIndex::D3(t) => t
                .query(&take::<3>(x))
                .within::<SquaredEuclidean<f64>>(r2)
                .unsorted()
                .visit(|r| f(r.item, r.distance)),
        }
    }

    /// Calls `f(index, offset)` once for every particle whose nearest-image offset
    /// `x_j − x` (docs/method.md §11) may lie within `radius` of `x` (in the box): a superset
    /// that the caller narrows by testing the offset it is given.
    pub(crate) fn for_each_within_periodic(
        &self,
        positions: &[[f64; 3]],
        periodic: &PeriodicBox,
        x: &[f64; 3],
        radius: f64,
        mut f: impl FnMut(u32, [f64; 3]),
    ) {
        let query = periodic.query_radius(x, radius);
        for s in periodic.images(x, query).iter() {
            let image = periodic.image(x, s);
            self.for_each_within(&image, query, |j, _| {
                let (offset, owner) = periodic.nearest(difference(&positions[j as usize], x, periodic.dim()));
                if owner == s {
                    f(j, offset);
                }
            });
        }
    }

    /// The `n` nearest particles to `x` (in the box) by nearest-image distance, as
    /// `(squared distance of the offset, index)`, nearest first (ties by index). A particle's
    /// nearest image is never farther than the particle itself, so the `n` nearest by
    /// nearest-image distance all lie within the plain `n`-th nearest distance: one plain
    /// nearest-neighbour query bounds the radius, one periodic radius query finds every
    /// particle within it, and the exact offsets sort them (ties cannot hide one).
    pub(crate) fn nearest_periodic(
        &self,
        positions: &[[f64; 3]],
        periodic: &PeriodicBox,
        x: &[f64; 3],
        n: usize,
        scratch: &mut Vec<(f64, u32)>,
        out: &mut Vec<(f64, u32)>,
    ) {
        out.clear();
        self.nearest(x, n, scratch);
        let Some(&(far, _)) = scratch.last() else { return };
        self.for_each_within_periodic(positions, periodic, x, far.sqrt(), |j, offset| {
            out.push((offset[0] * offset[0] + offset[1] * offset[1] + offset[2] * offset[2], j));
        });
        out.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        out.truncate(n);
    }

    /// The `n` nearest particles to `x` as `(squared distance, index)`, nearest first.
    pub fn nearest(&self, x: &[f64; 3], n: usize, out: &mut Vec<(f64, u32)>) {
        out.clear();
        let Some(n) = NonZero::new(n) else { return };
        macro_rules! run {
            ($t:expr, $d:literal) => {
                out.extend(
                    $t.query(&take::<$d>(x))
                        .nearest_n::<SquaredEuclidean<f64>>(n)
                        .execute()
                        .into_iter()
                        .map(|r| (r.distance, r.item)),
                )
            };
        }
        match self {
            SpatialIndex::D1(t) => run!(t, 1),
            SpatialIndex::D2(t) => run!(t, 2),
            SpatialIndex::D3(t) => run!(t, 3),
        }
    }
}

/// `p − x` in the first `dim` components (the others are 0 whatever `x` holds there).
#[inline]
fn difference(p: &[f64; 3], x: &[f64; 3], dim: usize) -> [f64; 3] {
    let mut d = [0.0; 3];
    for i in 0..dim {
        d[i] = p[i] - x[i];
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The brute-force oracle (kiddo's own habit): every fast query against a linear scan.
    #[test]
    fn within_and_nearest_match_a_linear_scan() {
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for dim in 1..=3 {
            let pts: Vec<[f64; 3]> = (0..500)
                .map(|_| {
                    let mut p = [0.0; 3];
                    for c in p.iter_mut().take(dim) {
                        *c = next();
                    }
                    p
                })
                .collect();
            let index = SpatialIndex::build(dim, &pts);
            for _ in 0..20 {
                let x = [next(), next(), next()];
                let x = [x[0], if dim > 1 { x[1] } else { 0.0 }, if dim > 2 { x[2] } else { 0.0 }];
                let d2 = |p: &[f64; 3]| (0..dim).map(|i| (p[i] - x[i]).powi(2)).sum::<f64>();
                let radius = 0.15;
                let mut fast: Vec<u32> = Vec::new();
                index.for_each_within(&x, radius, |i, _| fast.push(i));
                fast.sort_unstable();
                let slow: Vec<u32> = (0..pts.len() as u32)
                    .filter(|&i| d2(&pts[i as usize]) <= radius * radius)
                    .collect();
                assert_eq!(fast, slow, "dim {dim}");
                let mut near = Vec::new();
                index.nearest(&x, 7, &mut near);
                let mut all: Vec<(f64, u32)> = (0..pts.len() as u32).map(|i| (d2(&pts[i as usize]), i)).collect();
                all.sort_by(|a, b| a.0.total_cmp(&b.0));
                let want: Vec<f64> = all[..7].iter().map(|p| p.0).collect();
                let got: Vec<f64> = near.iter().map(|p| p.0).collect();
                assert_eq!(got, want, "dim {dim}");
            }
        }
    }
}
