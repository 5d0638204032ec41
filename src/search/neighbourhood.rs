//! The neighbourhood of one target: which particles its kernel sees, their offsets, volumes and
//! smoothing lengths, and the length `H` the system is scaled by (docs/method.md §4). Both solve paths
//! (generated and reference) start from a [`Neighbourhood`].

use crate::search::particles::ParticleSet;

/// How the smoothing length of the kernel is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum Smoothing {
    /// One `h` for every particle and target.
    Fixed(f64),
    /// Particle `j`'s kernel uses its own `h_j` ([`ParticleSet::with_smoothing_lengths`]): target `x`
    /// sees particle `j` when `|x_j − x| < R h_j`. The system is scaled by the mean `h_j` of the
    /// particles seen.
    PerParticle,
    /// A per-target `h` from a neighbour count `N`: with `d_N` and `d_{N+1}` the distances to the
    /// target's `N`-th and `(N+1)`-th nearest particles, the support radius is
    /// `R h = (d_N + d_{N+1}) / 2`, so exactly the `N` nearest particles are strictly inside it
    /// (fewer when `d_N = d_{N+1}`). With at most `N` particles in all, `R h = 2 d_max`. When
    /// every nearest particle sits on the target (`R h = 0`), the target sees none.
    Adaptive { neighbours: usize },
}

/// The particles one target sees.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Neighbourhood {
    /// Dimension (1, 2 or 3).
    pub dim: usize,
    /// The scaling length `H` of docs/method.md §4 (the smoothing length for fixed and adaptive `h`).
    pub scale: f64,
    /// Particle indices.
    pub index: Vec<u32>,
    /// `x_j − x`, computed in full precision before any scaling; in a periodic box, the nearest
    /// image (docs/method.md §11).
    pub offset: Vec<[f64; 3]>,
    /// The smoothing length of each neighbour's kernel.
    pub h: Vec<f64>,
    /// `ΔΩ_j`.
    pub volume: Vec<f64>,
}

impl Neighbourhood {
    pub fn len(&self) -> usize {
        self.index.len()
    }

    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    fn clear(&mut self, dim: usize) {
        self.dim = dim;
        self.scale = 1.0;
        self.index.clear();
        self.offset.clear();
        self.h.clear();
        self.volume.clear();
    }

    fn push(&mut self, j: u32, offset: [f64; 3], h: f64, volume: f64) {
        self.index.push(j);
        self.offset.push(offset);
        self.h.push(h);
        self.volume.push(volume);
    }
}

/// Scratch space reused from target to target.
#[derive(Default)]
pub(crate) struct GatherScratch {
    nearest: Vec<(f64, u32)>,
    /// The particles found by a radius query, before they are put in index order.
    found: Vec<(u32, [f64; 3])>,
    /// The periodic nearest-neighbour query's per-image results.
    images: Vec<(f64, u32)>,
}

/// `p − x` in the first `dim` components (the others are 0 whatever `x` holds there).
fn offset(p: &[f64; 3], x: &[f64; 3], dim: usize) -> [f64; 3] {
    let mut d = [0.0; 3];
    for i in 0..dim {
        d[i] = p[i] - x[i];
    }
    d
}

fn norm2(d: &[f64; 3]) -> f64 {
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

/// Calls `f(j, x_j − x)` for a superset of the particles within `radius` of `x`, the offset the
/// nearest image in a periodic box (docs/method.md §11).
fn within(particles: &ParticleSet, x: &[f64; 3], radius: f64, mut f: impl FnMut(u32, [f64; 3])) {
    let positions = particles.positions();
    let dim = particles.dim();
    match particles.periodic_box() {
        None => particles
            .index()
            .for_each_within(x, radius, |j, _| f(j, offset(&positions[j as usize], x, dim))),
        Some(b) => particles.index().for_each_within_periodic(positions, b, x, radius, f),
    }
}

/// Fills `nb` with the particles whose kernel (support radius `support · h`) covers `x`; in a
/// periodic box, `x` stands for its image inside the box and the offsets are nearest images.
/// `Smoothing` has been validated by the caller.
pub(crate) fn gather(
    particles: &ParticleSet,
    support: f64,
    smoothing: Smoothing,
    x: &[f64; 3],
    nb: &mut Neighbourhood,
    scratch: &mut GatherScratch,
) {
    let dim = particles.dim();
    nb.clear(dim);
    let mut wrapped = *x;
    if let Some(b) = particles.periodic_box() {
        b.wrap_point(&mut wrapped);
    }
    let x = &wrapped;
    let volumes = particles.volumes();
    match smoothing {
        // The k-d tree visits particles in an order that depends on the tree, that is on every
        // particle of the set: the neighbours are put in index order, so that a target's sums
        // depend on its neighbours alone, and a rank holding only part of the particles (in
        // index order, `ksph::distributed`) sums in the same order as one process holding all.
        Smoothing::Fixed(h) => {
            let radius = support * h;
            let found = &mut scratch.found;
            found.clear();
            within(particles, x, radius, |j, d| {
                if norm2(&d).sqrt() < radius {
                    found.push((j, d));
                }
            });
            found.sort_unstable_by_key(|&(j, _)| j);
            for &(j, d) in found.iter() {
                nb.push(j, d, h, volumes[j as usize]);
            }
            nb.scale = h;
        }
        Smoothing::PerParticle => {
            let hs = particles.smoothing_lengths().expect("validated by the caller");
            let found = &mut scratch.found;
            found.clear();
            within(particles, x, support * particles.max_smoothing_length(), |j, d| {
                if norm2(&d).sqrt() < support * hs[j as usize] {
                    found.push((j, d));
                }
            });
            found.sort_unstable_by_key(|&(j, _)| j);
            for &(j, d) in found.iter() {
                nb.push(j, d, hs[j as usize], volumes[j as usize]);
            }
            if !nb.is_empty() {
                nb.scale = nb.h.iter().sum::<f64>() / nb.len() as f64;
            }
        }
        Smoothing::Adaptive { neighbours } => {
            let positions = particles.positions();
            let near = &mut scratch.nearest;
            // More neighbours than particles means all of them.
            let neighbours = neighbours.min(particles.len());
            let wanted = neighbours.saturating_add(1).min(particles.len());
            match particles.periodic_box() {
                // Ties in distance by index, as the periodic query breaks them: kiddo's order
                // among equal distances depends on the tree.
                None => {
                    particles.index().nearest(x, wanted, near);
                    near.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                }
                Some(b) => particles
                    .index()
                    .nearest_periodic(positions, b, x, wanted, &mut scratch.images, near),
            }
            let dist = |i: usize| near[i].0.sqrt();
            let radius = if near.len() > neighbours {
                0.5 * (dist(neighbours - 1) + dist(neighbours))
            } else {
                near.last().map_or(0.0, |_| 2.0 * dist(near.len() - 1))
            };
            if radius > 0.0 {
                let h = radius / support;
                for &(_, j) in near.iter() {
                    let d = offset(&positions[j as usize], x, dim);
                    let d = match particles.periodic_box() {
                        None => d,
                        Some(b) => b.nearest(d).0,
                    };
                    if norm2(&d).sqrt() < radius {
                        nb.push(j, d, h, volumes[j as usize]);
                    }
                }
                nb.scale = h;
            }
        }
    }
}
