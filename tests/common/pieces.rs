//! The piecewise-polynomial kernels' radial functions `F_m` as the library evaluates them
//! (`src/kernel/`, docs/method.md §7), rebuilt here from their exact definitions with the public
//! `ksph::kernel::poly`, for an a-priori bound on the rounding error of that evaluation.
//!
//! Two paths evaluate a neighbour's `F_m` at arguments a few ulps apart; where the evaluation
//! is ill-conditioned its rounding error is far more than `ε |F_m|` and differs between the two
//! arguments. The quintic spline's middle piece (`(3 − q)⁵ − 6 (2 − q)⁵` on `[1, 2)`, kept
//! expanded) is the case in point: `Σ |c_i| q^i` is 3121 at `q = 2` where `F_0 = 1`, and the
//! observed error reaches ~850 ε there. [`Pieces::eval`] replays the library's operations (the
//! same IEEE operations in the same order: Horner unfused, the powers of `q` or `1/q`, the edge
//! factor `(a − q)^p` by repeated products) and [`Pieces::check`] asserts that it gives the
//! library's values bit for bit, so the bound is about the code that runs.

use ksph::kernel::poly::{Factored, FactoredF64, Laurent, LaurentF64, rat};
use ksph::kernel::{Kernel, KernelKind};

/// `γ_k = k u / (1 − k u)`, `u = ε/2`.
fn gamma(k: usize) -> f64 {
    let ku = k as f64 * f64::EPSILON / 2.0;
    ku / (1.0 - ku)
}

/// Each kernel's pieces `(end, w)`, as `src/kernel/<kind>.rs` defines them.
fn definition(kind: KernelKind) -> Option<Vec<(f64, Factored)>> {
    let edge = |a: i128, p: u32, l: &[(i128, i128)]| {
        let coeffs: Vec<_> = l.iter().map(|&(n, d)| rat(n, d)).collect();
        Factored::times(rat(a, 1), p, Laurent::poly(&coeffs))
    };
    let power = |a: i128, p: u32, s: i128| Laurent::linear(rat(a, 1), rat(-1, 1)).pow(p).scaled(rat(s, 1));
    Some(match kind {
        KernelKind::Gaussian | KernelKind::GaussianUncut => return None,
        KernelKind::CubicSpline => {
            let outer = Laurent::linear(rat(2, 1), rat(-1, 1)).pow(3).scaled(rat(1, 4));
            vec![
                (1.0, Factored::plain(&outer + &power(1, 3, -1))),
                (2.0, edge(2, 3, &[(1, 4)])),
            ]
        }
        KernelKind::QuinticSpline => {
            let outer_two = &power(3, 5, 1) + &power(2, 5, -6);
            vec![
                (1.0, Factored::plain(&outer_two + &power(1, 5, 15))),
                (2.0, Factored::plain(outer_two)),
                (3.0, edge(3, 5, &[(1, 1)])),
            ]
        }
        KernelKind::WendlandC2 => vec![(2.0, edge(2, 4, &[(1, 16), (2, 16)]))],
        KernelKind::WendlandC4 => vec![(2.0, edge(2, 6, &[(1, 64), (3, 64), (35, 12 * 64)]))],
        KernelKind::WendlandC6 => vec![(2.0, edge(2, 8, &[(1, 256), (4, 256), (25, 4 * 256), (4, 256)]))],
        _ => unreachable!("a kernel this file does not know: add its pieces"),
    })
}

/// One piece: `F_0..=F_order` in factored form, and multiplied out for `q < 0.5` on the first.
struct Piece {
    start: f64,
    end: f64,
    f: Vec<FactoredF64>,
    near_origin: Vec<LaurentF64>,
}

/// Below this radius the library uses the multiplied-out form of the first piece.
const NEAR_ORIGIN: f64 = 0.5;
/// Below this radius negative powers of `q` are dropped.
const TINY: f64 = 1e-30;

/// A kernel's radial functions as the library evaluates them.
pub struct Pieces {
    support: f64,
    pieces: Vec<Piece>,
}

impl Pieces {
    /// `None` for the Gaussian, whose `exp(−q²)` is evaluated to a few ulps relative (no
    /// cancellation), which the relative bounds of the tests cover.
    pub fn new(kind: KernelKind, order: u32) -> Option<Pieces> {
        let mut start = 0.0;
        let mut pieces = Vec::new();
        for (end, w) in definition(kind)? {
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
            pieces.push(Piece {
                start,
                end,
                f: f.iter().map(Factored::to_f64).collect(),
                near_origin,
            });
            start = end;
        }
        Some(Pieces {
            support: kind.support_radius(),
            pieces,
        })
    }

    /// `F_m` at `q` by the `form` of piece `i` (`near` for the multiplied-out one), as the
    /// library computes it from `q` and `1/max(q, 10⁻³⁰)`, and an a-priori bound on its
    /// rounding error (first order in `u`; Higham, *Accuracy and Stability*, §5.1):
    /// Horner on `N + 1` coefficients errs by `γ_{2N} Σ |c_i| q^i`; each product by `q`
    /// adds `u`, by the rounded `1/q` `2u`; the edge factor `(a − q)^p` (one rounding for
    /// `a − q`, `p` products) `γ_{2p}` relative.
    fn form(&self, i: usize, near: bool, m: usize, q: f64) -> (f64, f64) {
        let piece = &self.pieces[i];
        let inv_q = 1.0 / q.max(TINY);
        let laurent = |l: &LaurentF64| -> (f64, f64) {
            let horner = |c: &[f64]| c.iter().rev().fold(0.0, |acc, &v| acc * q + v);
            let size = |c: &[f64]| c.iter().rev().fold(0.0, |acc, v| acc * q + v.abs());
            let n = l.coeffs.len().saturating_sub(1);
            if l.low >= 0 {
                let v = (0..l.low).fold(horner(&l.coeffs), |acc, _| acc * q);
                let s = size(&l.coeffs) * q.powi(l.low);
                (v, gamma(2 * n + l.low as usize) * s)
            } else if q < TINY {
                let rest = l.coeffs.get((-l.low) as usize..).unwrap_or(&[]);
                (horner(rest), gamma(2 * rest.len()) * size(rest))
            } else {
                let v = (0..-l.low).fold(horner(&l.coeffs), |acc, _| acc * inv_q);
                let s = size(&l.coeffs) * inv_q.powi(-l.low);
                (v, gamma(2 * n + 2 * (-l.low) as usize) * s)
            }
        };
        if near {
            return laurent(&piece.near_origin[m]);
        }
        let f = &piece.f[m];
        let (c, cb) = laurent(&f.cofactor);
        if f.p == 0 {
            return (c, cb);
        }
        let e = f.a - q;
        let v = (0..f.p).fold(c, |acc, _| acc * e);
        let ep = e.abs().powi(f.p);
        (v, ep * (cb + gamma(2 * f.p as usize) * c.abs()))
    }

    /// The piece and form the library uses at `q`.
    fn choice(&self, q: f64) -> Option<(usize, bool)> {
        let i = self
            .pieces
            .iter()
            .rposition(|p| p.start <= q && q < p.end.min(self.support))?;
        Some((i, q < NEAR_ORIGIN && !self.pieces[i].near_origin.is_empty()))
    }

    /// `F_m(q)` for `m < out.len()` exactly as `Kernel::radial` computes it.
    pub fn eval(&self, q: f64, out: &mut [f64]) {
        // The library's kernel is handed q² and takes its root.
        let q = (q * q).sqrt();
        for (m, o) in out.iter_mut().enumerate() {
            *o = self.choice(q).map_or(0.0, |(i, near)| self.form(i, near, m, q).0);
        }
    }

    /// For `m < out.len()`, a bound on the rounding error of `F_m` evaluated anywhere within
    /// `[q (1 − ρ), q (1 + ρ)]`: the largest over every piece and form used there (near a knot
    /// or the switch at 0.5 two paths may use different ones). Zero at and beyond the support.
    pub fn rounding(&self, q: f64, rho: f64, out: &mut [f64]) {
        let (lo, hi) = (q * (1.0 - rho), q * (1.0 + rho));
        let choices: Vec<(usize, bool)> = [lo, q, hi].iter().filter_map(|&x| self.choice(x)).collect();
        for (m, o) in out.iter_mut().enumerate() {
            *o = choices
                .iter()
                .map(|&(i, near)| self.form(i, near, m, q).1)
                .fold(0.0, f64::max);
        }
    }

    /// Asserts that [`Pieces::eval`] is `kernel.radial` bit for bit at `q`.
    pub fn check(&self, kernel: &Kernel, q: f64, n: usize) {
        let (mut mine, mut theirs) = (vec![0.0; n], vec![0.0; n]);
        self.eval(q, &mut mine);
        kernel.radial(q, &mut theirs);
        assert_eq!(
            mine.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            theirs.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            "{} at q = {q:e}: the rebuilt pieces {mine:?}, the library {theirs:?} (src/kernel changed?)",
            kernel.kind()
        );
    }
}
