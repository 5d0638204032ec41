//! Helpers shared by the test modules.

pub mod fast_gauss_bound;
pub mod flows;
pub mod highprec;
pub mod least_squares;
pub mod pieces;
pub mod replay;

use ksph::kernel::{self, Kernel, KernelKind, derivatives};
use ksph::multi_index;
use ksph::neighbourhood::Neighbourhood;
use ksph::reference;
use nalgebra::{DMatrix, DVector};

/// Machine epsilon.
pub const EPS: f64 = f64::EPSILON;

/// The kernels smooth enough for order `k`.
pub fn kernels_for(k: u32) -> Vec<KernelKind> {
    KernelKind::ALL
        .into_iter()
        .filter(|kind| kind.smoothness().is_none_or(|s| s >= k))
        .collect()
}

/// `κ₁(Â)` of the neighbourhood's scaled system, from the reference assembly and an exact
/// inverse (the independent yardstick of docs/method.md §3's tolerance).
pub fn condition(nb: &Neighbourhood, kernel: &Kernel, order: u32) -> f64 {
    let (a, _, _) = reference::assemble(nb, kernel, order);
    1.0 / reference::reciprocal_condition(&a)
}

/// Every generated `(d, k)` pair.
pub fn generated_pairs() -> Vec<(usize, u32)> {
    ksph::generated::GENERATED_PAIRS.to_vec()
}

/// docs/method.md §3: `|c_α − D^α p| h^{|α|} ≤ C ε κ(Â) max_j |f_j|` with `C = n + 4M` for `n`
/// neighbours and `M` unknowns: the sums over neighbours carry a relative error up to `γ_n ≈ nε`,
/// the LU factorisation and solve a backward error up to `γ_{3M}`, and the test's own evaluation
/// of the polynomial one rounding per term (`≤ M`). The observed constants are far smaller (the
/// test prints them), as rounding errors rarely add up in the worst way.
pub fn c_reproduction(n: usize, m: usize) -> f64 {
    (n + 4 * m) as f64
}

/// A guard on the constant actually observed in docs/method.md §3's bound, far below the
/// worst-case `n + 4M`: README.md ("What `ok` guarantees") and docs/stability.md ("Forward error")
/// report at most 7.86 over 13 387 random systems (`studies/forward_error.rs`, the quintic spline
/// at order 1) and 7.00 from `ksph audit` on a 40 × 40 lattice. Twice the documented bound of 8
/// leaves room for the tests' own draws (which the study does not cover) while a loss of accuracy
/// by a factor of 30 on any of them, invisible under `n + 4M` (up to 850× above the observed
/// maxima), fails.
pub const C_OBSERVED: f64 = 16.0;

/// `M`.
pub fn unknowns(d: usize, k: u32) -> usize {
    multi_index::count(d, k)
}

// ---------------------------------------------------------------------------------------------
// The rounding of the kernel's argument

/// A bound on the relative difference `|q − q'|/q` of two computations of one neighbour's
/// kernel argument `q = |x_j − x|/h_j` from the same offset `o = x_j − x` (unit roundoff
/// `u = ε/2`, first order, `d` components). The reference path takes `√(Σ o_i²)` (`d u` for the
/// sum, then `/2 + u` for the root) and divides by `h_j` (`u`); the kernel is handed `q²`
/// (`2× + u`) and takes its root again (`/2 + u`): `q` to `(d/2 + 3.5) u`. The generated path
/// and the fused pipeline scale each component by `fl(1/H)` (`2u`), square and sum (`q²` to
/// `(d + 4) u`), with per-particle `h` multiply by `fl(H/h_j)²` (`3u`, then `u`: `(d + 8) u`),
/// and the kernel takes the root: `q` to `(d/2 + 5) u`. Two paths are within the sum,
/// `(d + 8.5) u ≤ (d + 9) ε/2`. (The tests' own `q` from `y_i = o_i/h` and `|y|` is within the
/// reference path's `(d/2 + 3.5) u`; the Gaussian takes `q²` without a root, which only helps.)
pub fn argument_rounding(dim: usize) -> f64 {
    (dim + 9) as f64 * EPS / 2.0
}

/// `|q F_m'(q)|` for `m < out.len()`, the sensitivity of the radial functions to a relative
/// change of their argument (`F_m(q(1 + η)) − F_m(q) ≈ η q F_m'(q)`). By one-sided difference
/// quotients with the relative step `s = 2⁻²⁰`, the larger of the two (so that a piece boundary
/// within `s q` is not averaged away). The truncation error is `O(s q F''/F')`: with
/// `F ∝ (R − q)^p` near the edge, below 1 % for `q ≤ 0.999 R` (the neighbourhoods of
/// `ksph::testing` stay there). The rounding of the `F_m` adds `2 e_m/s`
/// ([`pieces::Pieces::rounding`]), below 10⁻⁶ of the slope even for the quintic spline's
/// multiplied-out piece. (An exact `q² F_{m+1}` would need the kernel one order above its
/// smoothness at `m = k`.)
pub fn radial_sensitivity(kernel: &Kernel, q: f64, out: &mut [f64]) {
    const S: f64 = 1.0 / (1u64 << 20) as f64;
    let n = out.len();
    let (mut at, mut up, mut down) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    kernel.radial(q, &mut at);
    kernel.radial(q * (1.0 + S), &mut up);
    kernel.radial(q * (1.0 - S), &mut down);
    for m in 0..n {
        out[m] = (up[m] - at[m]).abs().max((at[m] - down[m]).abs()) / S;
    }
}

/// What the paths' different kernel arguments can do to a neighbourhood's scaled system
/// `Â ĉ = b̂` (`reference::assemble`: `W_{rj} = ΔΩ_j σ h_j^{-d} Σ_m P_{r,m}(y_j) (H/h_j)^{2m}
/// F_m(q_j)`, `Â_{rα} = Σ_j W_{rj} y_j^α/α!`, `b̂_r = Σ_j W_{rj} f_j`).
///
/// Two paths whose arguments differ by `q_j η_j`, `|η_j| ≤ η` ([`argument_rounding`]), evaluate
/// the same `F̃_m` (the kernel's `f64` evaluation) at different points:
/// `|F̃_m(q_j) − F̃_m(q_j')| ≤ η |q F_m'(q_j)| + 2 e_m(q_j)`, the slope over the difference
/// (first order) plus the rounding error `e_m` of the evaluation at each point, which differs
/// from point to point ([`pieces::Pieces::rounding`], a-priori; zero for the Gaussian, whose
/// few-ulp relative error the relative bounds cover). So `|δW_{rj}| ≤ E_{rj}` with
/// `E_{rj} = ΔΩ_j σ h_j^{-d} Σ_m |P_{r,m}(y_j)| (H/h_j)^{2m} (η |q F_m'(q_j)| + 2 e_m(q_j))`.
/// Near the edge of a compact support `F_m` falls to zero faster than `q F_m'`, and where a
/// piece is evaluated multiplied out (the quintic spline's middle one) `e_m ≫ ε |F_m|`: either
/// way far more than `ε |W_{rj}|` relative, small only against the weights of the other
/// neighbours, which is why it needs a term of its own.
pub struct ArgumentRounding {
    /// `E` (`M × n`).
    e: DMatrix<f64>,
    /// `|y_j^α|/α!` (`M × n`).
    mono: DMatrix<f64>,
}

impl ArgumentRounding {
    pub fn new(nb: &Neighbourhood, kernel: &Kernel, order: u32) -> ArgumentRounding {
        let dim = nb.dim;
        let eta = argument_rounding(dim);
        let alphas = multi_index::up_to(dim, order);
        let table = derivatives::table(dim, order);
        let pieces = pieces::Pieces::new(kernel.kind(), order);
        let (m, n) = (alphas.len(), nb.len());
        let mut e = DMatrix::zeros(m, n);
        let mut mono = DMatrix::zeros(m, n);
        let g = order as usize + 1;
        let (mut sens, mut rounding) = (vec![0.0; g], vec![0.0; g]);
        for j in 0..n {
            let hj = nb.h[j];
            let y = nb.offset[j].map(|v| v / nb.scale);
            // The reference path's argument, exactly as it computes it.
            let q = kernel::norm(&nb.offset[j], dim) / hj;
            radial_sensitivity(kernel, q, &mut sens);
            if let Some(p) = &pieces {
                p.check(kernel, q, g);
                p.rounding(q, eta, &mut rounding);
            }
            let t2 = (nb.scale / hj).powi(2);
            let base = kernel.normalisation() * nb.volume[j] / hj.powi(dim as i32);
            for (r, entry) in table.iter().enumerate() {
                let mut s = 0.0;
                for (mm, poly) in entry.terms.iter().enumerate() {
                    let p: f64 = poly.iter().map(|&(b, c)| c * b.monomial(&y)).sum();
                    s += p.abs() * t2.powi(mm as i32) * (eta * sens[mm] + 2.0 * rounding[mm]);
                }
                e[(r, j)] = base * s;
            }
            for (c, alpha) in alphas.iter().enumerate() {
                mono[(c, j)] = (alpha.monomial(&y) / alpha.factorial()).abs();
            }
        }
        ArgumentRounding { e, mono }
    }

    /// `Σ_j E_{rj} |f_j|`: how far the sums `b̂_r` (plain SPH's results, scaled) can move.
    pub fn sums(&self, f: &[f64]) -> Vec<f64> {
        let f = DVector::from_iterator(f.len(), f.iter().map(|v| v.abs()));
        (&self.e * f).iter().copied().collect()
    }

    /// `Ê`, `Ê_{rα} = Σ_j E_{rj} |y_j^α|/α!`: how far each entry of `Â` can move.
    pub fn matrix(&self) -> DMatrix<f64> {
        &self.e * self.mono.transpose()
    }

    /// How far the solution `ĉ` (scaled, `c[α] = H^{|α|} D^α f`) of the system `a` can move.
    /// From `(Â + δÂ)(ĉ + δĉ) = b̂ + δb̂`, `δĉ = Â⁻¹ (δb̂ − δÂ ĉ − δÂ δĉ)`, so componentwise
    /// `|δĉ| ≤ g + |Â⁻¹| |δÂ| |δĉ|` with `g = |Â⁻¹| (|δb̂| + |δÂ| |ĉ|)`, `|δb̂| ≤ E |f|` and
    /// `|δÂ| ≤ Ê` ([`Self::matrix`]). With `τ = ‖|Â⁻¹| Ê‖∞ < 1`, `‖δĉ‖∞ ≤ ‖g‖∞/(1 − τ)`, and
    /// so `|δĉ_i| ≤ g_i + τ ‖g‖∞/(1 − τ)`. The inverse is computed in `f64`, to a relative
    /// accuracy `~κ ε` that is negligible here.
    pub fn solution(&self, a: &DMatrix<f64>, f: &[f64], c: &[f64]) -> Vec<f64> {
        let inv = a.clone().try_inverse().expect("a nonsingular system").abs();
        let moved = self.matrix();
        let tau = (&inv * &moved).row_iter().map(|r| r.sum()).fold(0.0, f64::max);
        assert!(tau < 0.5, "the bound needs ‖|Â⁻¹|Ê‖∞ < 1: {tau:e}");
        let f = DVector::from_iterator(f.len(), f.iter().map(|v| v.abs()));
        let c = DVector::from_iterator(c.len(), c.iter().map(|v| v.abs()));
        let g = inv * (&self.e * f + moved * c);
        let gmax = g.amax();
        g.iter().map(|v| v + tau * gmax / (1.0 - tau)).collect()
    }
}
