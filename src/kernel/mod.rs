//! Radial kernels `K(y; h) = σ_d h^{-d} w(|y|/h)` (docs/method.md §7), one file per kernel.
//!
//! A [`Kernel`] is built for a dimension and a highest derivative order; it evaluates the radial
//! functions `F_0 = w`, `F_{m+1} = F_m'/q` that every derivative is made of, and (for tests and
//! the reference path) any mixed partial `D^r K`.

mod cubic_spline;
pub mod derivatives;
mod gaussian;
pub mod poly;
mod quintic_spline;
mod wendland_c2;
mod wendland_c4;
mod wendland_c6;

use crate::error::Error;
use crate::multi_index::MultiIndex;
use crate::simd::{Lanes, V};
use poly::{Factored, FactoredF64, LaurentF64};
use std::fmt;
use std::str::FromStr;

/// The kernels of docs/method.md §7, by their command-line names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum KernelKind {
    /// `exp(−q²)`, cut at `q = 3`; smooth to any order.
    Gaussian,
    /// `exp(−q²)` uncut: normalised over all space, cut only where it is below rounding
    /// (`q = 6.5`, `w = e^{−42.25} ≈ 4.5e-19`) on the direct path; the kernel of the fast Gauss
    /// transform (docs/fast-gauss.md).
    GaussianUncut,
    /// B-spline M4, support 2, smooth to order 2.
    CubicSpline,
    /// B-spline M6, support 3, smooth to order 4.
    QuinticSpline,
    /// Wendland C2, support 2, smooth to order 2.
    WendlandC2,
    /// Wendland C4, support 2, smooth to order 4.
    WendlandC4,
    /// Wendland C6, support 2, smooth to order 6.
    WendlandC6,
}

impl KernelKind {
    pub const ALL: [KernelKind; 7] = [
        KernelKind::Gaussian,
        KernelKind::GaussianUncut,
        KernelKind::CubicSpline,
        KernelKind::QuinticSpline,
        KernelKind::WendlandC2,
        KernelKind::WendlandC4,
        KernelKind::WendlandC6,
    ];

    /// The name used on the command line and in docs/method.md.
    pub fn name(self) -> &'static str {
        match self {
            KernelKind::Gaussian => "gaussian",
            KernelKind::GaussianUncut => "gaussian-uncut",
            KernelKind::CubicSpline => "cubic-spline",
            KernelKind::QuinticSpline => "quintic-spline",
            KernelKind::WendlandC2 => "wendland-c2",
            KernelKind::WendlandC4 => "wendland-c4",
            KernelKind::WendlandC6 => "wendland-c6",
        }
    }

    /// The two Gaussians, whose radial functions are all proportional (`F_m = (−2)^m F_0`).
    pub fn is_gaussian(self) -> bool {
        matches!(self, KernelKind::Gaussian | KernelKind::GaussianUncut)
    }

    pub fn names() -> Vec<&'static str> {
        Self::ALL.iter().map(|k| k.name()).collect()
    }

    /// Support radius `R` in units of `h`.
    pub fn support_radius(self) -> f64 {
        match self {
            KernelKind::Gaussian => gaussian::SUPPORT,
            KernelKind::GaussianUncut => gaussian::UNCUT_SUPPORT,
            KernelKind::CubicSpline => cubic_spline::SUPPORT,
            KernelKind::QuinticSpline => quintic_spline::SUPPORT,
            KernelKind::WendlandC2 => wendland_c2::SUPPORT,
            KernelKind::WendlandC4 => wendland_c4::SUPPORT,
            KernelKind::WendlandC6 => wendland_c6::SUPPORT,
        }
    }

    /// The highest derivative order the kernel is smooth to; `None` for any order.
    pub fn smoothness(self) -> Option<u32> {
        match self {
            KernelKind::Gaussian | KernelKind::GaussianUncut => None,
            KernelKind::CubicSpline => Some(cubic_spline::SMOOTHNESS),
            KernelKind::QuinticSpline => Some(quintic_spline::SMOOTHNESS),
            KernelKind::WendlandC2 => Some(wendland_c2::SMOOTHNESS),
            KernelKind::WendlandC4 => Some(wendland_c4::SMOOTHNESS),
            KernelKind::WendlandC6 => Some(wendland_c6::SMOOTHNESS),
        }
    }

    /// The polynomial pieces `(end, w on [previous end, end))`; `None` for the Gaussian.
    fn pieces(self) -> Option<Vec<(f64, Factored)>> {
        match self {
            KernelKind::Gaussian | KernelKind::GaussianUncut => None,
            KernelKind::CubicSpline => Some(cubic_spline::pieces()),
            KernelKind::QuinticSpline => Some(quintic_spline::pieces()),
            KernelKind::WendlandC2 => Some(wendland_c2::pieces()),
            KernelKind::WendlandC4 => Some(wendland_c4::pieces()),
            KernelKind::WendlandC6 => Some(wendland_c6::pieces()),
        }
    }
}

impl fmt::Display for KernelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for KernelKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| Error::UnknownKernel {
                name: s.to_string(),
                known: KernelKind::names().join(", "),
            })
    }
}

/// Surface area of the unit sphere `S^{d−1}`: 2, 2π, 4π.
fn sphere_area(dim: usize) -> f64 {
    match dim {
        1 => 2.0,
        2 => 2.0 * std::f64::consts::PI,
        _ => 4.0 * std::f64::consts::PI,
    }
}

/// One polynomial piece with its radial functions `F_0..=F_order`, factored for accuracy near
/// the edge of the support and multiplied out for `q < NEAR_ORIGIN`, where the poles of the
/// `F_m` must meet the terms they cancel against (docs/method.md §7).
#[derive(Clone, Debug)]
struct Piece {
    end: f64,
    f: Vec<FactoredF64>,
    near_origin: Vec<LaurentF64>,
}

/// Below this radius the expanded form is used (it is well conditioned there: no cancellation
/// between large terms of opposite sign).
const NEAR_ORIGIN: f64 = 0.5;

/// A kernel ready to evaluate in one dimension up to one derivative order.
#[derive(Clone, Debug)]
pub struct Kernel {
    kind: KernelKind,
    dim: usize,
    order: u32,
    sigma: f64,
    /// Empty for the Gaussian, whose `F_m` have a closed form.
    pieces: Vec<Piece>,
}

impl Kernel {
    /// The kernel `kind` in `dim` dimensions, for derivatives up to `order`. Asking for an
    /// order above the kernel's smoothness is an error naming both.
    pub fn new(kind: KernelKind, dim: usize, order: u32) -> Result<Kernel, Error> {
        if !(1..=3).contains(&dim) {
            return Err(Error::Dimension { dim });
        }
        if let Some(smoothness) = kind.smoothness()
            && order > smoothness
        {
            return Err(Error::OrderAboveSmoothness {
                kernel: kind.name(),
                order,
                smoothness,
            });
        }
        let (sigma, pieces) = match kind.pieces() {
            None if kind == KernelKind::GaussianUncut => (1.0 / gaussian::uncut_mass(dim), Vec::new()),
            None => (1.0 / gaussian::mass(dim), Vec::new()),
            Some(pieces) => {
                let mut start = 0.0;
                let mut mass = 0.0;
                let mut out = Vec::new();
                for (end, w) in pieces {
                    let w64 = w.to_f64();
                    mass += poly::gauss_legendre(start, end, |q| w64.eval(q) * q.powi(dim as i32 - 1));
                    let mut f = vec![w];
                    for m in 0..order as usize {
                        let next = f[m].derivative_over_q();
                        f.push(next);
                    }
                    let near_origin = if start == 0.0 {
                        f.iter().map(|p| p.expanded().to_f64()).collect()
                    } else {
                        Vec::new()
                    };
                    out.push(Piece {
                        end,
                        f: f.iter().map(Factored::to_f64).collect(),
                        near_origin,
                    });
                    start = end;
                }
                (1.0 / (sphere_area(dim) * mass), out)
            }
        };
        Ok(Kernel {
            kind,
            dim,
            order,
            sigma,
            pieces,
        })
    }

    pub fn kind(&self) -> KernelKind {
        self.kind
    }

    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Highest derivative order this kernel was built for.
    pub fn order(&self) -> u32 {
        self.order
    }

    /// Support radius `R` in units of `h`.
    pub fn support_radius(&self) -> f64 {
        self.kind.support_radius()
    }

    /// `σ_d`, which makes `∫ K(y; h) dy = 1`.
    pub fn normalisation(&self) -> f64 {
        self.sigma
    }

    /// The radial functions `F_0(q), …, F_{n−1}(q)` (without `σ_d`) into `out[..n]`,
    /// `n ≤ order + 1`; all zero for `q ≥ R`.
    #[inline]
    pub fn radial(&self, q: f64, out: &mut [f64]) {
        debug_assert!(out.len() <= self.order as usize + 1);
        // One lane of the vectorised evaluation, so that every path sees the same values.
        let mut lanes = [V::ZERO; 16];
        let lanes = &mut lanes[..out.len()];
        self.radial_lanes(V::splat(q * q), lanes);
        for (o, l) in out.iter_mut().zip(lanes.iter()) {
            *o = l.0[0];
        }
    }

    /// [`Kernel::radial`] for [`LANES`](crate::simd::LANES) neighbours at once, from their
    /// squared radii `q2`: `out[m]` receives `F_m` (without `σ_d`), zero outside the support.
    #[inline(always)]
    pub(crate) fn radial_lanes<L: Lanes>(&self, q2: L, out: &mut [L]) {
        let r = self.kind.support_radius();
        let r2 = L::splat(r * r);
        if self.pieces.is_empty() {
            // Gaussian: F_m = (−2)^m exp(−q²), no square root needed.
            let mut v = q2.select_lt(r2, (-q2).exp(), L::ZERO);
            for o in out.iter_mut() {
                *o = v;
                v = v * -2.0;
            }
            return;
        }
        const TINY: f64 = 1e-30;
        let q = q2.sqrt();
        let inv_q = q.recip_at_least(TINY);
        for o in out.iter_mut() {
            *o = L::ZERO;
        }
        let mut start = 0.0;
        for piece in &self.pieces {
            for (m, o) in out.iter_mut().enumerate() {
                let far = piece.f[m].eval_lanes(q, inv_q);
                let v = match piece.near_origin.get(m) {
                    Some(near) => q.select_lt(L::splat(NEAR_ORIGIN), near.eval_lanes(q, inv_q), far),
                    None => far,
                };
                *o = q.select_in(start, piece.end.min(r), v, *o);
            }
            start = piece.end;
        }
    }

    /// `K(y; 1) = σ_d w(|y|)`.
    pub fn value(&self, y: &[f64; 3]) -> f64 {
        let mut f = [0.0];
        self.radial(norm(y, self.dim), &mut f);
        self.sigma * f[0]
    }

    /// `(D^r K)(y; 1)`, the mixed partial of the kernel with unit smoothing length, by the
    /// radial recurrence. `|r|` must not exceed [`Kernel::order`].
    pub fn derivative(&self, r: MultiIndex, y: &[f64; 3]) -> f64 {
        let n = r.degree();
        assert!(
            n <= self.order,
            "derivative order {n} above the kernel's order {}",
            self.order
        );
        let table = derivatives::table(self.dim, n);
        let entry = table
            .iter()
            .find(|e| e.r == r)
            .expect("r is in the table of its own degree");
        let mut f = vec![0.0; n as usize + 1];
        self.radial(norm(y, self.dim), &mut f);
        self.sigma * entry.eval(y, &f)
    }
}

/// Euclidean norm of the first `dim` components.
#[inline]
pub fn norm(y: &[f64; 3], dim: usize) -> f64 {
    y[..dim].iter().map(|v| v * v).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for k in KernelKind::ALL {
            assert_eq!(k.name().parse::<KernelKind>().unwrap(), k);
        }
        let err = "gauss".parse::<KernelKind>().unwrap_err().to_string();
        assert!(err.contains("wendland-c6") && err.contains("gauss"), "{err}");
    }

    #[test]
    fn known_normalisations() {
        let pi = std::f64::consts::PI;
        let cases = [
            (KernelKind::CubicSpline, 1, 2.0 / 3.0),
            (KernelKind::CubicSpline, 2, 10.0 / (7.0 * pi)),
            (KernelKind::CubicSpline, 3, 1.0 / pi),
            (KernelKind::QuinticSpline, 1, 1.0 / 120.0),
            (KernelKind::QuinticSpline, 2, 7.0 / (478.0 * pi)),
            (KernelKind::QuinticSpline, 3, 1.0 / (120.0 * pi)),
            (KernelKind::WendlandC2, 2, 7.0 / (4.0 * pi)),
            (KernelKind::WendlandC2, 3, 21.0 / (16.0 * pi)),
            (KernelKind::WendlandC4, 2, 9.0 / (4.0 * pi)),
            (KernelKind::WendlandC4, 3, 495.0 / (256.0 * pi)),
            (KernelKind::WendlandC6, 2, 78.0 / (28.0 * pi)),
            (KernelKind::WendlandC6, 3, 1365.0 / (512.0 * pi)),
        ];
        for (kind, dim, sigma) in cases {
            let k = Kernel::new(kind, dim, 0).unwrap();
            let rel = (k.normalisation() - sigma).abs() / sigma;
            assert!(rel < 1e-14, "{kind} d={dim}: {} vs {sigma}", k.normalisation());
        }
    }

    /// The scalar formulas: the pieces' `f64` polynomials and `std`'s `exp`.
    fn radial_by_formula(k: &Kernel, q: f64, out: &mut [f64]) {
        if q >= k.kind.support_radius() {
            out.fill(0.0);
        } else if k.pieces.is_empty() {
            let mut v = (-q * q).exp();
            for o in out.iter_mut() {
                *o = v;
                v *= -2.0;
            }
        } else {
            let piece = k
                .pieces
                .iter()
                .find(|p| q < p.end)
                .unwrap_or(&k.pieces[k.pieces.len() - 1]);
            for (m, o) in out.iter_mut().enumerate() {
                *o = if q < NEAR_ORIGIN && !piece.near_origin.is_empty() {
                    piece.near_origin[m].eval(q)
                } else {
                    piece.f[m].eval(q)
                };
            }
        }
    }

    #[test]
    fn lane_evaluation_matches_the_scalar_one() {
        for kind in KernelKind::ALL {
            let order = kind.smoothness().unwrap_or(6);
            let kernel = Kernel::new(kind, 2, order).unwrap();
            let qs: Vec<f64> = (0..400)
                .map(|i| i as f64 * 0.0081)
                .chain([0.0, 1e-31, 1e-20, 0.4999, 0.5, 1.0, 2.0, 3.0])
                .collect();
            for chunk in qs.chunks(crate::simd::LANES) {
                let mut q2 = [0.0; crate::simd::LANES];
                for (d, q) in q2.iter_mut().zip(chunk) {
                    *d = q * q;
                }
                let mut lanes = vec![V::ZERO; order as usize + 1];
                kernel.radial_lanes(V(q2), &mut lanes);
                for (i, &q) in chunk.iter().enumerate() {
                    let mut scalar = vec![0.0; order as usize + 1];
                    radial_by_formula(&kernel, q2[i].sqrt(), &mut scalar);
                    for m in 0..=order as usize {
                        let (a, b) = (lanes[m].0[i], scalar[m]);
                        assert!(
                            (a - b).abs() <= 1e-13 * b.abs().max(1.0),
                            "{kind} F_{m}({q}): lanes {a} vs scalar {b}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn order_above_smoothness_names_both() {
        let e = Kernel::new(KernelKind::CubicSpline, 2, 3).unwrap_err();
        assert_eq!(
            e,
            Error::OrderAboveSmoothness {
                kernel: "cubic-spline",
                order: 3,
                smoothness: 2
            }
        );
        assert!(e.to_string().contains("cubic-spline") && e.to_string().contains("order 3"));
    }
}
