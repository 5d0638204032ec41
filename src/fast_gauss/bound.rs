//! The a priori error bound of the transform and the parameters chosen from it
//! (docs/fast-gauss.md, "The bound").
//!
//! Lengths are in units of `h`. A source `s` in a cluster with centre `c` and radius `r_c` is at
//! `b = |Δs| ≤ r_c` from the centre, the target at `a = |Δt|`. The transform replaces
//! `e^{−|Δs−Δt|²} (Δs−Δt)^γ` by `e^{−|Δs|²−|Δt|²} T_p(2Δt·Δs) (Δs−Δt)^γ`, `T_p` the Taylor
//! polynomial of `exp` below degree `p`, so per source and unit weight the error is at most
//! (Lagrange's remainder, `|Δs−Δt| ≤ a + b`)
//!
//! ```text
//! truncation(p, r, R, g) = max_{0 ≤ a ≤ R} max(1, a + r)^g (2ar)^p / p! · e^{−(a−r)²}
//! ```
//!
//! for every `|γ| ≤ g`, if the cluster is used for targets with `a ≤ R = r + ρ`. A cluster farther
//! than `R` is dropped; each of its sources is farther than `ρ` from the target and would have
//! added at most `ρ^g e^{−ρ²}` (decreasing beyond `ρ ≥ max(1, √(g/2))`). Every source is either
//! kept (truncated) or dropped, so a moment's error is at most `Σ_s |w_s|` times the larger of
//! the two, plus rounding.
//!
//! The maximum over `b ≤ r` is at `b = r` when `p ≥ 2r²` (the logarithm's derivative in `b`,
//! `g/(a+b) + p/b + 2(a − b)`, is then positive), and the function of `a` is log-concave, so a
//! ternary search finds its maximum.

/// The highest truncation order tried.
pub const MAX_TERMS: u32 = 96;

/// Cluster radii tried, in units of `h`: the plan keeps the one with the least estimated work.
const RADII: [f64; 9] = [0.18, 0.25, 0.35, 0.5, 0.7, 1.0, 1.4, 2.0, 2.8];

/// Radius levels per plan: a cluster of radius `r_c` uses the parameters of the smallest level
/// `≥ r_c`, so small clusters take fewer terms.
pub const LEVELS: usize = 8;

/// Distance bins per level: a target at `a = |Δt|` from a cluster's centre uses the order its
/// bin needs, which is lower near the centre (where `(2ar)^p/p!` is small).
pub const BINS: usize = 32;

/// One radius level: clusters of radius up to `radius` keep moments for `order` terms and serve
/// targets up to `cutoff` from their centre (both in units of `h`); a target in distance bin `i`
/// (`a` in `[i, i + 1) · cutoff / BINS`) uses `orders[i] ≤ order` terms.
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    pub radius: f64,
    /// The truncation order `p`: the expansion keeps the monomials of degree `< p`.
    pub order: u32,
    /// `R = radius + reach`.
    pub cutoff: f64,
    pub orders: Vec<u32>,
}

impl Level {
    /// The order for a target at squared distance `a2` (units of `h`) from the centre.
    #[inline]
    pub fn order_at(&self, a2: f64) -> u32 {
        let bin = ((a2.sqrt() / self.cutoff) * BINS as f64) as usize;
        self.orders[bin.min(BINS - 1)]
    }
}

/// The transform's parameters for one tolerance, dimension and highest moment degree.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    pub tolerance: f64,
    pub dim: usize,
    /// The highest degree `g` of the polynomial weights `(Δs − Δt)^γ`, `|γ| ≤ g`.
    pub degree: u32,
    /// The largest cluster radius (units of `h`).
    pub cluster_radius: f64,
    /// `ρ`: a source farther than this from the target is dropped.
    pub reach: f64,
    pub levels: Vec<Level>,
    /// An estimate of the rounding error of a moment relative to `Σ|weights|`,
    /// `ε (N_α + 2^g + 64) A(g, r)` with `N_α` the expansion's terms and `A` of [`spread`]
    /// (docs/fast-gauss.md, "Rounding"); the plan is refused when it exceeds half the tolerance.
    pub rounding_floor: f64,
}

/// `A(g, r) = max_{0 ≤ a ≤ R} max(1, a + r)^g e^{−(a−r)²}`: the sum of the magnitudes of the
/// terms a source contributes to a moment through the expansion (the binomial sum over
/// `δ ≤ γ` and the Taylor sum over `α` in absolute value, times the Gaussians), per unit weight.
/// Rounding errors are relative to these terms (docs/fast-gauss.md, "Rounding").
pub fn spread(r: f64, cutoff: f64, g: u32) -> f64 {
    (0..=2000)
        .map(|i| {
            let a = cutoff * f64::from(i) / 2000.0;
            (a + r).max(1.0).powi(g as i32) * (-(a - r) * (a - r)).exp()
        })
        .fold(0.0, f64::max)
}

/// `ln n!`.
fn ln_factorial(n: u32) -> f64 {
    (2..=n).map(|i| f64::from(i).ln()).sum()
}

/// The smallest `ρ ≥ max(1, √(g/2))` with `ρ^g e^{−ρ²} ≤ tol`.
pub fn reach(tol: f64, g: u32) -> f64 {
    let g = f64::from(g);
    let tail = |rho: f64| g * rho.ln() - rho * rho;
    let lo0 = (g / 2.0).sqrt().max(1.0);
    if tail(lo0) <= tol.ln() {
        return lo0;
    }
    let (mut lo, mut hi) = (lo0, 64.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if tail(mid) <= tol.ln() { hi = mid } else { lo = mid }
    }
    hi
}

/// The natural logarithm of the per-source truncation bound (module docs); `p ≥ 1`.
pub fn ln_truncation(p: u32, r: f64, cutoff: f64, g: u32) -> f64 {
    ln_truncation_on(p, r, 0.0, cutoff, g)
}

/// [`ln_truncation`] with the maximum over targets at `a` in `[a0, a1]` only.
pub fn ln_truncation_on(p: u32, r: f64, a0: f64, a1: f64, g: u32) -> f64 {
    let (pf, gf) = (f64::from(p), f64::from(g));
    let lnf = ln_factorial(p);
    let f = |a: f64| {
        let poly = if a + r > 1.0 { gf * (a + r).ln() } else { 0.0 };
        poly + pf * (2.0 * a * r).ln() - lnf - (a - r) * (a - r)
    };
    if r <= 0.0 {
        // A single point at the centre: the expansion is exact from its first term.
        return f64::NEG_INFINITY;
    }
    let (mut lo, mut hi) = (a0, a1);
    for _ in 0..200 {
        let m1 = lo + (hi - lo) / 3.0;
        let m2 = hi - (hi - lo) / 3.0;
        if f(m1) < f(m2) { lo = m1 } else { hi = m2 }
    }
    f(0.5 * (lo + hi)).max(f(a0)).max(f(a1))
}

/// The smallest order `p ≥ max(1, 2r²)` whose bound over targets in `[a0, a1]` is at most `tol`.
fn order_on(r: f64, a0: f64, a1: f64, g: u32, tol: f64) -> Option<u32> {
    let first = ((2.0 * r * r).ceil() as u32).max(1);
    (first..=MAX_TERMS).find(|&p| ln_truncation_on(p, r, a0, a1, g) <= tol.ln())
}

/// The smallest order `p ≥ max(1, 2r²)` whose truncation bound is at most `tol`.
pub fn order_for(r: f64, cutoff: f64, g: u32, tol: f64) -> Option<u32> {
    let first = ((2.0 * r * r).ceil() as u32).max(1);
    (first..=MAX_TERMS).find(|&p| ln_truncation(p, r, cutoff, g) <= tol.ln())
}

/// `C(n + d, d)`: the monomials of degree ≤ n in `d` variables.
pub fn monomials(dim: usize, n: u32) -> usize {
    crate::multi_index::count(dim, n)
}

impl Plan {
    /// The parameters for `tolerance` (already checked to be in (0, 1)): half of it for the
    /// truncation and the cut-off, half for rounding. `Err` says why no plan serves it.
    pub fn new(tolerance: f64, dim: usize, degree: u32) -> Result<Plan, String> {
        let tol = tolerance / 2.0;
        let rho = reach(tol, degree);
        let floor = |r: f64, p: u32| {
            f64::EPSILON * (monomials(dim, p) as f64 + 2f64.powi(degree as i32) + 64.0) * spread(r, r + rho, degree)
        };
        let mut best: Option<(f64, f64, u32)> = None;
        let mut lowest_floor = f64::INFINITY;
        for r in RADII {
            let Some(p) = order_for(r, r + rho, degree, tol) else {
                continue;
            };
            lowest_floor = lowest_floor.min(floor(r, p));
            if floor(r, p) > tol {
                continue;
            }
            // Work per target: clusters within reach (their centres lie within R of it, and a
            // greedy k-centre cluster covers about r^d), times the expansion's terms.
            let clusters = ((r + rho) / r).powi(dim as i32);
            let cost = clusters * monomials(dim, p - 1 + degree) as f64;
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, r, p));
            }
        }
        let Some((_, r, p)) = best else {
            return Err(if lowest_floor.is_finite() {
                format!(
                    "rounding in the expansion about a cluster can reach {lowest_floor:.1e} of Σ|weights| \
                     (moments of degree up to {degree}), above half the tolerance"
                )
            } else {
                format!("no truncation order up to {MAX_TERMS} meets the bound")
            });
        };
        let levels = (1..=LEVELS)
            .map(|i| {
                let radius = r * i as f64 / LEVELS as f64;
                let cutoff = radius + rho;
                let order = order_for(radius, cutoff, degree, tol).unwrap_or(p).min(p);
                let orders = (0..BINS)
                    .map(|b| {
                        let (a0, a1) = (cutoff * b as f64 / BINS as f64, cutoff * (b + 1) as f64 / BINS as f64);
                        order_on(radius, a0, a1, degree, tol).unwrap_or(order).min(order)
                    })
                    .collect();
                Level {
                    radius,
                    order,
                    cutoff,
                    orders,
                }
            })
            .collect();
        let rounding_floor = floor(r, p);
        Ok(Plan {
            tolerance,
            dim,
            degree,
            cluster_radius: r,
            reach: rho,
            levels,
            rounding_floor,
        })
    }

    /// The level of a cluster of radius `r_c` (units of `h`).
    pub fn level_of(&self, r_c: f64) -> usize {
        let r = self.cluster_radius;
        (((r_c / r) * LEVELS as f64).ceil() as usize).clamp(1, LEVELS) - 1
    }

    /// The largest cut-off of any level.
    pub fn max_cutoff(&self) -> f64 {
        self.levels.iter().map(|l| l.cutoff).fold(0.0, f64::max)
    }

    /// The largest truncation order of any level.
    pub fn max_order(&self) -> u32 {
        self.levels.iter().map(|l| l.order).max().unwrap_or(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bound holds where it is claimed: brute force over a grid of (a, b) and random
    /// directions for the exact per-source error of `exp(2 a b cos θ)`'s Taylor polynomial.
    #[test]
    fn truncation_bound_covers_the_true_error() {
        for (r, rho, g, p) in [
            (0.5, 4.0, 4, 12),
            (1.0, 5.0, 2, 20),
            (0.25, 3.0, 0, 6),
            (1.4, 5.5, 4, 30),
        ] {
            let cutoff = r + rho;
            let bound = ln_truncation(p, r, cutoff, g).exp();
            for ia in 0..=60 {
                let a = cutoff * ia as f64 / 60.0;
                for ib in 0..=10 {
                    let b = r * ib as f64 / 10.0;
                    for ic in 0..=8 {
                        let cos = 1.0 - 2.0 * ic as f64 / 8.0;
                        let x = 2.0 * a * b * cos;
                        let mut taylor = 0.0;
                        let mut term = 1.0;
                        for n in 0..p {
                            taylor += term;
                            term *= x / f64::from(n + 1);
                        }
                        let dist2 = a * a + b * b - 2.0 * a * b * cos;
                        let poly = dist2.sqrt().max(1.0).powi(g as i32);
                        let err = poly * (-(a * a) - b * b).exp() * (x.exp() - taylor).abs();
                        assert!(
                            err <= bound * (1.0 + 1e-9) + 1e-15,
                            "r {r} rho {rho} g {g} p {p}: a {a} b {b} cos {cos}: {err:e} > {bound:e}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    #[ignore = "prints the plans: cargo test -p ksph --lib fast_gauss::bound -- --ignored --nocapture"]
    fn print_plans() {
        for dim in 1..=3 {
            for g in [0, 2, 4, 6, 8] {
                for tol in [1e-4, 1e-6, 1e-8, 1e-10, 1e-12] {
                    match Plan::new(tol, dim, g) {
                        Ok(p) => println!(
                            "d={dim} g={g} tol={tol:e}: r={} rho={:.2} p={} floor={:.1e}",
                            p.cluster_radius,
                            p.reach,
                            p.max_order(),
                            p.rounding_floor
                        ),
                        Err(e) => println!("d={dim} g={g} tol={tol:e}: {e}"),
                    }
                }
            }
        }
    }

    #[test]
    fn reach_meets_the_tail() {
        for g in [0, 2, 4, 8] {
            for tol in [1e-4, 1e-8, 1e-12] {
                let rho = reach(tol, g);
                assert!(rho.powi(g as i32) * (-rho * rho).exp() <= tol * (1.0 + 1e-12));
                assert!(rho >= (f64::from(g) / 2.0).sqrt().max(1.0));
            }
        }
    }

    /// Every level of every plan meets the bound it was chosen by, and the reach grows as the
    /// tolerance tightens; order 2 (moments of degree 4) is served down to 1e-12 in 2-D and 3-D.
    #[test]
    fn plans_meet_their_bound() {
        for dim in 1..=3 {
            let mut last = 0.0;
            for tol in [1e-4, 1e-6, 1e-8, 1e-10, 1e-12] {
                let plan = Plan::new(tol, dim, 4).unwrap();
                assert!(plan.reach > last, "{plan:?}");
                last = plan.reach;
                assert!(plan.rounding_floor <= tol / 2.0);
                for l in &plan.levels {
                    assert!(ln_truncation(l.order, l.radius, l.cutoff, 4) <= (tol / 2.0).ln());
                    assert!(f64::from(l.order) >= 2.0 * l.radius * l.radius);
                    for (b, &p) in l.orders.iter().enumerate() {
                        let (a0, a1) = (
                            l.cutoff * b as f64 / BINS as f64,
                            l.cutoff * (b + 1) as f64 / BINS as f64,
                        );
                        assert!(p <= l.order && ln_truncation_on(p, l.radius, a0, a1, 4) <= (tol / 2.0).ln());
                        // The bin a target falls in is the one its distance says.
                        let mid = 0.5 * (a0 + a1);
                        assert_eq!(l.order_at(mid * mid), p);
                    }
                }
            }
        }
    }
}
