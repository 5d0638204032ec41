//! Proptest strategies for consistency tests (feature `proptest`): random irregular
//! neighbourhoods in the interior, at an edge or in a corner of a particle cloud, over many
//! orders of magnitude of `h`, and random polynomials with their exact derivatives.
//!
//! ksph's own tests use these; users can use them to write consistency property tests for their
//! own layouts and kernels.

use crate::multi_index::{self, MultiIndex};
use crate::neighbourhood::Neighbourhood;
use proptest::prelude::*;

/// Where the target sits relative to its neighbours.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Region {
    /// Neighbours all around.
    Interior,
    /// Neighbours on one side only (`y_x ≥ 0`).
    Edge,
    /// Neighbours in one orthant only.
    Corner,
}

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
        let mut nb = Neighbourhood { dim: d, scale: self.h, ..Default::default() };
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
            let hj = if self.variable_h { self.h * self.h_factors[j] } else { self.h };
            hsum += hj;
            nb.index.push(j as u32);
            nb.offset.push(y.map(|v| v * self.h));
            nb.h.push(hj);
            nb.volume.push(self.volumes[j] * self.h.powi(d as i32) * ball / n as f64);
        }
        if self.variable_h && n > 0 {
            nb.scale = hsum / n as f64;
        }
        nb
    }
}

/// A random neighbourhood in `dim` dimensions with a count in `count` and `h = 10^e`,
/// `e ∈ log10_h`.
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
        let u = [o[0] / h - self.shift[0], o[1] / h - self.shift[1], o[2] / h - self.shift[2]];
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
pub fn polynomial(dim: usize, degree: u32) -> impl Strategy<Value = Polynomial> {
    let betas = multi_index::up_to(dim, degree);
    (
        proptest::collection::vec(-1.0..1.0f64, betas.len()),
        proptest::array::uniform3(-1.0..1.0f64),
    )
        .prop_map(move |(coeffs, s)| {
            let mut shift = [0.0; 3];
            shift[..dim].copy_from_slice(&s[..dim]);
            Polynomial { dim, terms: betas.iter().copied().zip(coeffs).collect(), shift }
        })
}
