//! Cases for consistency tests: irregular neighbourhoods in the interior, at an edge or in a corner
//! of a particle cloud, over many orders of magnitude of `h`, random polynomials with their exact
//! derivatives, and whole particle layouts; with the feature `proptest`, the proptest strategies
//! that draw them (`region`, `neighbourhood`, `polynomial`, `particle_layout`, …).
//!
//! ksph's own tests use these; users can use them to write consistency property tests for their
//! own layouts and kernels. Whole particle layouts (`particle_layout`, `consistency_case`) feed
//! [`crate::audit::audit`] for end-to-end checks. The case types need no feature, so that the
//! studies use them without building proptest.

use crate::audit::scene::Layout;
use crate::eval::approximator::Config;
use crate::kernel::KernelKind;
use crate::multi_index::MultiIndex;
use crate::search::neighbourhood::{Neighbourhood, Smoothing};
use crate::search::particles::ParticleSet;
#[cfg(feature = "proptest")]
use proptest::prelude::*;

/// Where the target sits relative to its neighbours.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Region {
    /// Neighbours all around.
    Interior,
    /// Neighbours on one side only (`y_x ≥ 0`).
    Edge,
    /// Neighbours in one orthant only.
    Corner,
}

#[cfg(feature = "proptest")]
pub fn region() -> impl Strategy<Value = Region> {
    prop_oneof![Just(Region::Interior), Just(Region::Edge), Just(Region::Corner)]
}

/// Parameters of a random neighbourhood, before it is built.
#[derive(Clone, Debug)]
pub struct NeighbourhoodSpec {
    pub dim: usize,
    pub region: Region,
    /// The scaling length `H` (and the mean smoothing length).
    pub h: f64,
    /// Whether each neighbour gets its own smoothing length in `[0.8, 1.25] · h`.
    pub variable_h: bool,
    /// Points in `[-1, 1]^3`, mapped onto the ball of radius `0.999 · 0.8 · R`.
    pub cube_points: Vec<[f64; 3]>,
    /// Relative volumes in `[0.25, 4]`.
    pub volumes: Vec<f64>,
    /// Relative smoothing lengths (used when `variable_h`).
    pub h_factors: Vec<f64>,
}

impl NeighbourhoodSpec {
    /// The neighbourhood: offsets `h · y_j` inside every neighbour's support radius `support · h_j`.
    pub fn build(&self, support: f64) -> Neighbourhood {
        let n = self.cube_points.len();
        let d = self.dim;
        let ball = match d {
            1 => 2.0,
            2 => std::f64::consts::PI,
            _ => 4.0 / 3.0 * std::f64::consts::PI,
        } * support.powi(d as i32);
        let mut nb = Neighbourhood {
            dim: d,
            scale: self.h,
            ..Default::default()
        };
        let mut hsum = 0.0;
        for (j, u) in self.cube_points.iter().enumerate() {
            let mut y = [0.0; 3];
            y[..d].copy_from_slice(&u[..d]);
            let sup = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let euc = y.iter().map(|v| v * v).sum::<f64>().sqrt();
            let stretch = if euc > 0.0 { sup / euc } else { 0.0 };
            for v in y.iter_mut().take(d) {
                *v *= stretch * 0.999 * 0.8 * support;
            }
            match self.region {
                Region::Interior => {}
                Region::Edge => y[0] = y[0].abs(),
                Region::Corner => y.iter_mut().for_each(|v| *v = v.abs()),
            }
            let hj = if self.variable_h {
                self.h * self.h_factors[j]
            } else {
                self.h
            };
            hsum += hj;
            nb.index.push(j as u32);
            nb.offset.push(y.map(|v| v * self.h));
            nb.h.push(hj);
            nb.volume
                .push(self.volumes[j] * self.h.powi(d as i32) * ball / n as f64);
        }
        if self.variable_h && n > 0 {
            nb.scale = hsum / n as f64;
        }
        nb
    }
}

/// A random neighbourhood in `dim` dimensions with a count in `count` and `h = 10^e`,
/// `e ∈ log10_h`.
#[cfg(feature = "proptest")]
pub fn neighbourhood(
    dim: usize,
    count: std::ops::Range<usize>,
    log10_h: std::ops::Range<f64>,
) -> impl Strategy<Value = NeighbourhoodSpec> {
    (count, log10_h, region(), any::<bool>()).prop_flat_map(move |(n, e, region, variable_h)| {
        (
            proptest::collection::vec(proptest::array::uniform3(-1.0..1.0f64), n),
            proptest::collection::vec(0.25..4.0f64, n),
            proptest::collection::vec(0.8..1.25f64, n),
        )
            .prop_map(move |(cube_points, volumes, h_factors)| NeighbourhoodSpec {
                dim,
                region,
                h: 10f64.powf(e),
                variable_h,
                cube_points,
                volumes,
                h_factors,
            })
    })
}

/// `p(x) = Σ_β a_β u^β` with `u = (x − x_t)/H − s`: a polynomial of degree ≤ k in the target's
/// scaled coordinates, centred `s · H` away from the target.
#[derive(Clone, Debug)]
pub struct Polynomial {
    pub dim: usize,
    pub terms: Vec<(MultiIndex, f64)>,
    pub shift: [f64; 3],
}

impl Polynomial {
    /// `p` at offset `o = x − x_t` from the target, for scaling length `h`.
    pub fn at_offset(&self, o: &[f64; 3], h: f64) -> f64 {
        let u = [
            o[0] / h - self.shift[0],
            o[1] / h - self.shift[1],
            o[2] / h - self.shift[2],
        ];
        self.terms.iter().map(|&(b, a)| a * b.monomial(&u)).sum()
    }

    /// `H^{|α|} D^α p` at the target: `Σ_{β ≥ α} a_β β!/(β − α)! (−s)^{β − α}`.
    pub fn scaled_derivative(&self, alpha: MultiIndex) -> f64 {
        let u0 = self.shift.map(|s| -s);
        self.terms
            .iter()
            .filter(|(b, _)| b.dominates(alpha))
            .map(|&(b, a)| {
                let rest = MultiIndex([b.0[0] - alpha.0[0], b.0[1] - alpha.0[1], b.0[2] - alpha.0[2]]);
                a * b.factorial() / rest.factorial() * rest.monomial(&u0)
            })
            .sum()
    }
}

/// A random polynomial of degree ≤ `degree` with coefficients in `[-1, 1]` and centre shift in
/// `[-1, 1]^dim`.
#[cfg(feature = "proptest")]
pub fn polynomial(dim: usize, degree: u32) -> impl Strategy<Value = Polynomial> {
    let betas = crate::multi_index::up_to(dim, degree);
    (
        proptest::collection::vec(-1.0..1.0f64, betas.len()),
        proptest::array::uniform3(-1.0..1.0f64),
    )
        .prop_map(move |(coeffs, s)| {
            let mut shift = [0.0; 3];
            shift[..dim].copy_from_slice(&s[..dim]);
            Polynomial {
                dim,
                terms: betas.iter().copied().zip(coeffs).collect(),
                shift,
            }
        })
}

// ---------------------------------------------------------------------------------------------
// Whole particle layouts, for audits and end-to-end consistency tests.

/// Any of the scene layouts of [`crate::audit::scene::Layout`].
#[cfg(feature = "proptest")]
pub fn layout_kind() -> impl Strategy<Value = Layout> {
    proptest::sample::select(Layout::ALL.to_vec())
}

/// A particle layout: one of the scene layouts of the unit cube, with its seed and size, mapped
/// by `x ↦ origin + scale · x` so that tests cover tiny and huge coordinates and spacings
/// (docs/method.md §4), with volumes `scale^d / N`, each multiplied by a factor in `[0.5, 2]` when
/// `uneven_volumes` (the method must not care, docs/method.md §3).
#[derive(Clone, Debug, PartialEq)]
pub struct LayoutCase {
    pub dim: usize,
    pub layout: Layout,
    /// About this many particles (the lattices round to `side^d`).
    pub count: usize,
    pub seed: u64,
    pub scale: f64,
    pub origin: [f64; 3],
    pub uneven_volumes: bool,
}

impl LayoutCase {
    /// The particle positions (components beyond the dimension are 0).
    pub fn points(&self) -> Vec<[f64; 3]> {
        let (pts, _) = crate::audit::scene::layout(self.layout, self.dim, self.count, self.seed);
        pts.into_iter()
            .map(|p| {
                let mut q = [0.0; 3];
                for i in 0..self.dim {
                    q[i] = self.origin[i] + self.scale * p[i];
                }
                q
            })
            .collect()
    }

    /// Row-major `N × dim` coordinates.
    pub fn coords(&self) -> Vec<f64> {
        self.points().iter().flat_map(|p| p[..self.dim].to_vec()).collect()
    }

    /// The mean spacing `Δx = scale · N^{-1/d}`.
    pub fn spacing(&self) -> f64 {
        self.scale * (self.points().len() as f64).powf(-1.0 / self.dim as f64)
    }

    /// The volumes `ΔΩ_j`.
    pub fn volumes(&self) -> Vec<f64> {
        let n = self.points().len();
        let base = self.scale.powi(self.dim as i32) / n as f64;
        let mut rng = crate::audit::scene::SplitMix64::new(self.seed ^ 0x5bd1_e995);
        (0..n)
            .map(|_| {
                if self.uneven_volumes {
                    base * 2f64.powf(2.0 * rng.uniform() - 1.0)
                } else {
                    base
                }
            })
            .collect()
    }

    /// The particle set (coordinates and volumes).
    pub fn particle_set(&self) -> ParticleSet {
        ParticleSet::new(self.dim, &self.coords())
            .and_then(|p| p.with_volumes(self.volumes()))
            .expect("layouts are finite and volumes positive")
    }

    /// A fixed smoothing length `h = h_over_dx · Δx`.
    pub fn smoothing(&self, h_over_dx: f64) -> Smoothing {
        Smoothing::Fixed(h_over_dx * self.spacing())
    }
}

/// A random layout in `dim` dimensions with about `count` particles (any layout kind, any seed),
/// scaled by `10^e` with `e ∈ log10_scale` and moved by up to `10^4` times that scale.
#[cfg(feature = "proptest")]
pub fn particle_layout(
    dim: usize,
    count: std::ops::Range<usize>,
    log10_scale: std::ops::Range<f64>,
) -> impl Strategy<Value = LayoutCase> {
    (
        layout_kind(),
        count,
        any::<u64>(),
        log10_scale,
        proptest::array::uniform3(-1e4..1e4f64),
        any::<bool>(),
    )
        .prop_map(move |(layout, count, seed, e, shift, uneven_volumes)| {
            let scale = 10f64.powf(e);
            let mut origin = [0.0; 3];
            for i in 0..dim {
                origin[i] = shift[i] * scale;
            }
            LayoutCase {
                dim,
                layout,
                count,
                seed,
                scale,
                origin,
                uneven_volumes,
            }
        })
}

/// The kernels smooth enough for `order`.
#[cfg(feature = "proptest")]
pub fn kernel_for(order: u32) -> impl Strategy<Value = KernelKind> {
    let kinds: Vec<KernelKind> = KernelKind::ALL
        .into_iter()
        .filter(|k| k.smoothness().is_none_or(|s| s >= order))
        .collect();
    proptest::sample::select(kinds)
}

/// A whole consistency test case: a layout, a kernel, an order and a smoothing length.
#[derive(Clone, Debug, PartialEq)]
pub struct ConsistencyCase {
    pub layout: LayoutCase,
    pub kernel: KernelKind,
    pub order: u32,
    pub h_over_dx: f64,
}

impl ConsistencyCase {
    /// The configuration: corrected, all derivatives, fixed `h = h_over_dx · Δx`.
    pub fn config(&self) -> Config {
        Config::new(self.kernel, self.order, self.layout.smoothing(self.h_over_dx))
    }
}

/// Cases for "my layouts reproduce polynomials": a [`particle_layout`] with `count` particles
/// and coordinates scaled by `10^e`, `e ∈ log10_scale`, an order in `orders`, a kernel smooth
/// enough, and `h/Δx ∈ h_over_dx`.
#[cfg(feature = "proptest")]
pub fn consistency_case(
    dim: usize,
    count: std::ops::Range<usize>,
    log10_scale: std::ops::Range<f64>,
    orders: std::ops::RangeInclusive<u32>,
    h_over_dx: std::ops::Range<f64>,
) -> impl Strategy<Value = ConsistencyCase> {
    (particle_layout(dim, count, log10_scale), orders, h_over_dx).prop_flat_map(|(layout, order, ratio)| {
        kernel_for(order).prop_map(move |kernel| ConsistencyCase {
            layout: layout.clone(),
            kernel,
            order,
            h_over_dx: ratio,
        })
    })
}
