//! The fast-Gauss backend (docs/fast-gauss.md): every moment within `tolerance · Σ|weights|` of
//! the direct sum, polynomial reproduction to the bound the moment errors imply, and the inputs
//! it refuses before any work.

use crate::common::fast_gauss_bound::{inverse_norm, moment_sensitivity};
use crate::common::*;
use ksph::fast_gauss::{BatchScratch, GaussTransform, Scratch};
use ksph::kernel::Kernel;
use ksph::multi_index::{self, MultiIndex};
use ksph::testing::polynomial;
use ksph::{Approximator, Backend, Config, Error, KernelKind, Neighbourhood, ParticleSet, Smoothing};
use proptest::prelude::*;

const TOLERANCES: [f64; 5] = [1e-4, 1e-6, 1e-8, 1e-10, 1e-12];

/// Neumaier's compensated sum: the oracle's own error stays near one rounding of the result.
fn compensated(terms: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut c) = (0.0f64, 0.0f64);
    for t in terms {
        let u = s + t;
        c += if s.abs() >= t.abs() { (s - u) + t } else { (t - u) + s };
        s = u;
    }
    s + c
}

/// `Σ_s w_s e^{−|x_s − t|²/h²} ((x_s − t)/h)^γ` term by term.
fn direct(points: &[[f64; 3]], w: &[f64], h: f64, t: &[f64; 3], gamma: MultiIndex) -> f64 {
    compensated(points.iter().zip(w).map(|(x, &ws)| {
        let y: [f64; 3] = std::array::from_fn(|i| (x[i] - t[i]) / h);
        ws * (-(y[0] * y[0] + y[1] * y[1] + y[2] * y[2])).exp() * gamma.monomial(&y)
    }))
}

/// A cloud of `n` points in a box `side · h` wide (zero beyond `dim`), weights of both signs
/// over six decades, targets in and around the box.
#[allow(clippy::type_complexity)]
fn scene() -> impl Strategy<Value = (usize, Vec<[f64; 3]>, Vec<f64>, Vec<f64>, f64, Vec<[f64; 3]>, usize, u32)> {
    (
        1usize..=3,
        1usize..300,
        0.5..14.0f64,
        -3.0..3.0f64,
        0..TOLERANCES.len(),
        0u32..=4,
    )
        .prop_flat_map(|(dim, n, side, log_h, ti, g)| {
            let h = 10f64.powf(log_h);
            let point =
                move |v: [f64; 3]| -> [f64; 3] { std::array::from_fn(|i| if i < dim { v[i] * side * h } else { 0.0 }) };
            (
                Just(dim),
                proptest::collection::vec(proptest::array::uniform3(0.0..1.0f64), n)
                    .prop_map(move |v| v.into_iter().map(point).collect::<Vec<_>>()),
                proptest::collection::vec((-1.0..1.0f64, -3.0..3.0f64).prop_map(|(s, e)| s * 10f64.powf(e)), n),
                proptest::collection::vec(0.0..1.0f64, n),
                Just(h),
                proptest::collection::vec(proptest::array::uniform3(-0.3..1.3f64), 1..4)
                    .prop_map(move |v| v.into_iter().map(point).collect::<Vec<_>>()),
                Just(ti),
                Just(g),
            )
        })
}

proptest! {
    // Refused plans (a rounding floor above the tolerance, checked in its own test) are rejected,
    // not passed: at most 24 per 96 checked, so at least 80 % of the draws are checked (none of 96
    // was refused on 2026-12-23).
    #![proptest_config(replay::proptest_config(file!(), 96, 24))]

    /// docs/fast-gauss.md, "The bound": `|S̃ − S| ≤ tol · Σ_s |w_s|` for every moment of degree
    /// ≤ g of every weight vector (two here, of degrees g and g/2, as the backend uses them), on
    /// random layouts in 1, 2 and 3 dimensions, `h` from 1e-3 to 1e3. The oracle's own rounding
    /// (compensated sums of terms each good to `(g + 4) ε`) adds `(g + 6) ε Σ|w|`. Both ways of
/// evaluating (one target at a time, with distance bins; a batch, with matrix products) are held
/// to it, and see the same sources.
    #[test]
    fn moments_are_within_the_tolerance_of_the_direct_sums(
        (dim, points, w1, w2, h, targets, ti, g) in scene()
    ) {
        let tol = TOLERANCES[ti];
        let g2 = g / 2;
        let transform = match GaussTransform::new(dim, &points, h, tol, &[(&w1, g), (&w2, g2)]) {
            Ok(t) => t,
            // Only a rounding floor above the tolerance may refuse (checked in its own test).
            Err(Error::FastGaussOrder { .. }) => return Err(TestCaseError::reject("refused: rounding floor above the tolerance")),
            Err(e) => panic!("{e}"),
        };
        // One target at a time, and all of them as one batch (the backend's way).
        let width = transform.moment_count();
        let mut batch = vec![0.0; width * targets.len()];
        let mut seen = vec![0; targets.len()];
        transform.evaluate_batch(&targets, &mut batch, &mut seen, &mut BatchScratch::default());
        let mut single = vec![0.0; width];
        let mut scratch = Scratch::default();
        for (ti, t) in targets.iter().enumerate() {
            let seen_one = transform.evaluate(t, &mut single, &mut scratch);
            prop_assert_eq!(seen_one, seen[ti]);
            for out in [&single[..], &batch[ti * width..(ti + 1) * width]] {
            let mut at = 0;
            for (w, deg) in [(&w1, g), (&w2, g2)] {
                let mass: f64 = w.iter().map(|v| v.abs()).sum();
                let allowed = tol * mass + f64::from(deg + 6) * EPS * mass;
                for gamma in multi_index::up_to(dim, deg) {
                    let exact = direct(&points, w, h, t, gamma);
                    let err = (out[at] - exact).abs();
                    prop_assert!(
                        err <= allowed,
                        "{dim}-D, {} sources, tol {tol:e}, γ = {gamma:?}: fast {} direct {exact} error {err:e} > {allowed:e} ({:?})",
                        points.len(), out[at], transform.plan()
                    );
                    at += 1;
                }
            }
            }
        }
    }
}

/// Polynomial reproduction on the backend (docs/fast-gauss.md, "Reproduction"): the transform's
/// moments are off by at most `tol Σ|q|` (`q_j = σ ΔΩ_j / h^d`) and `tol Σ|q f|`, which moves
/// `Â` by `E` with `‖E‖∞ ≤ s_A tol Σ|q|` and `b̂` by `e` with `‖e‖∞ ≤ s_b tol Σ|q f|`. For a
/// polynomial of degree ≤ k the exact scaled derivatives `ĉ` solve the exact system, so the
/// computed ones are off by at most `2 ‖Â⁻¹‖∞ (‖e‖∞ + ‖E‖∞ ‖ĉ‖∞)` (while `‖Â⁻¹‖∞ ‖E‖∞ ≤ ½`),
/// plus the direct path's rounding bound `(n + 4M) ε κ₁ max|f|` (docs/method.md §3).
#[test]
fn polynomials_are_reproduced_to_the_tolerance_scaled_bound() {
    // Draws outside the bound's premises are rejected, not passed: a refused plan, κ₁ > 1e10, or
    // ‖Â⁻¹‖ ‖E‖ > ½; at most 12 per 40 checked, so at least 77 % of the draws are checked (3 of 43
    // draws were rejected on 2026-12-23, all for ‖Â⁻¹‖ ‖E‖; 12 or more at that rate has
    // probability below 1e-4).
    let mut runner = proptest::test_runner::TestRunner::new(replay::proptest_config(file!(), 40, 12));
    let strategy = (1usize..=3, 0u32..=3, 1.2..3.5f64, 0..TOLERANCES.len(), any::<u64>())
        .prop_flat_map(|(d, k, hdx, ti, seed)| (Just(d), Just(k), Just(hdx), Just(ti), Just(seed), polynomial(d, k)));
    let worst = std::cell::Cell::new(0.0f64);
    runner
        .run(&strategy, |(d, k, hdx, ti, seed, poly)| {
            let tol = TOLERANCES[ti];
            // A jittered lattice, 12 (1-D: 40, 3-D: 7) spacings a side, uneven volumes.
            let per_side = [40usize, 12, 7][d - 1];
            let dx = 1.0 / per_side as f64;
            let mut state = seed | 1;
            let mut rand = || {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 53) as f64
            };
            let n = per_side.pow(d as u32);
            let mut coords = Vec::with_capacity(n * d);
            for i in 0..n {
                let mut rest = i;
                for _ in 0..d {
                    coords.push(((rest % per_side) as f64 + 0.5 + 0.6 * (rand() - 0.5)) * dx);
                    rest /= per_side;
                }
            }
            let volumes: Vec<f64> = (0..n).map(|_| dx.powi(d as i32) * (0.5 + rand())).collect();
            let particles = ParticleSet::new(d, &coords)
                .unwrap()
                .with_volumes(volumes.clone())
                .unwrap();
            let h = hdx * dx;
            // A target anywhere in the cloud, boundary included.
            let target: Vec<f64> = (0..d).map(|_| rand()).collect();
            let mut t3 = [0.0; 3];
            t3[..d].copy_from_slice(&target);
            let f: Vec<f64> = particles
                .positions()
                .iter()
                .map(|x| poly.at_offset(&std::array::from_fn(|i| x[i] - t3[i]), h))
                .collect();
            let config = Config::new(KernelKind::GaussianUncut, k, Smoothing::Fixed(h))
                .backend(Backend::FastGauss { tolerance: tol })
                .rcond_min(0.0);
            let approx = match Approximator::new(&particles, config) {
                Ok(a) => a,
                Err(Error::FastGaussOrder { .. }) => {
                    return Err(TestCaseError::reject("refused: rounding floor above the tolerance"));
                }
                Err(e) => panic!("{e}"),
            };
            let eval = approx.evaluate(&target, &[&f]).unwrap();
            // The direct system with every particle (the uncut kernel's 6.5 h covers the cloud
            // up to weights below 1e-18).
            let direct = Approximator::new(
                &particles,
                Config::new(KernelKind::GaussianUncut, k, Smoothing::Fixed(h)),
            )
            .unwrap();
            let mut nb = Neighbourhood::default();
            direct.neighbourhood(&t3, &mut nb);
            let kernel = Kernel::new(KernelKind::GaussianUncut, d, k).unwrap();
            let (a, _, _) = ksph::reference::assemble(&nb, &kernel, k);
            let kappa = condition(&nb, &kernel, k);
            prop_assume!(kappa.is_finite() && kappa <= 1e10, "κ₁ above 1e10");
            let sigma = kernel.normalisation();
            let q: Vec<f64> = volumes.iter().map(|v| sigma * v / h.powi(d as i32)).collect();
            let mass: f64 = q.iter().sum();
            let field_mass: f64 = q.iter().zip(&f).map(|(q, f)| q * f.abs()).sum();
            let (s_a, s_b) = moment_sensitivity(d, k);
            let e_a = s_a * tol * mass;
            let e_b = s_b * tol * field_mass;
            let inv = inverse_norm(&a);
            // The perturbation bound needs ‖Â⁻¹‖ ‖E‖ ≤ ½.
            prop_assume!(inv * e_a <= 0.5, "‖Â⁻¹‖ ‖E‖ above ½");
            let alphas = multi_index::up_to(d, k);
            let exact: Vec<f64> = alphas.iter().map(|&al| poly.scaled_derivative(al)).collect();
            let c_max = exact.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let f_max = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let m = alphas.len();
            let allowed = 2.0 * inv * (e_b + e_a * c_max) + c_reproduction(nb.len(), m) * EPS * kappa * f_max;
            let Some(got) = eval.row(0, 0) else {
                prop_assert!(false, "d={d} k={k} tol {tol:e}: status {:?}", eval.status(0));
                unreachable!()
            };
            for (i, al) in alphas.iter().enumerate() {
                let scaled = got[i] * h.powi(al.degree() as i32);
                let err = (scaled - exact[i]).abs();
                worst.set(worst.get().max(err / allowed));
                prop_assert!(
                    err <= allowed,
                    "d={d} k={k} h/dx {hdx:.2} tol {tol:e} {al:?}: got {scaled}, exact {}, error {err:e} > {allowed:e}",
                    exact[i]
                );
            }
            Ok(())
        })
        .unwrap();
    eprintln!("fast-gauss reproduction: worst error / bound = {:.2e}", worst.get());
    // Every case is within its bound (asserted above); the worst must be a real comparison.
    assert!(
        worst.get() > 0.0 && worst.get() <= 1.0,
        "worst error / bound {:e}",
        worst.get()
    );
}

fn lattice(d: usize, per_side: usize) -> ParticleSet {
    let dx = 1.0 / per_side as f64;
    let n = per_side.pow(d as u32);
    let coords: Vec<f64> = (0..n)
        .flat_map(|i| (0..d).map(move |a| ((i / per_side.pow(a as u32)) % per_side) as f64 * dx + 0.5 * dx))
        .collect();
    ParticleSet::new(d, &coords)
        .unwrap()
        .with_volumes(vec![dx.powi(d as i32); n])
        .unwrap()
}

fn refusal(particles: &ParticleSet, config: Config) -> String {
    match Approximator::new(particles, config) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    }
}

/// A bad tolerance, a kernel other than the uncut Gaussian, an order the expansion cannot serve
/// and the options that need per-neighbour weights are refused when the approximator is built,
/// each with a message that names it.
#[test]
fn bad_input_is_refused_before_any_work() {
    let particles = lattice(2, 10);
    let h = 0.2;
    let fast = |tol: f64| Backend::FastGauss { tolerance: tol };
    let base = |k: u32| Config::new(KernelKind::GaussianUncut, k, Smoothing::Fixed(h));
    for tol in [0.0, 1.0, -1e-8, 2.0, f64::NAN, f64::INFINITY] {
        let msg = refusal(&particles, base(2).backend(fast(tol)));
        assert!(msg.contains("tolerance") && msg.contains("(0, 1)"), "{tol}: {msg}");
    }
    let msg = refusal(
        &particles,
        Config::new(KernelKind::Gaussian, 2, Smoothing::Fixed(h)).backend(fast(1e-8)),
    );
    assert!(msg.contains("gaussian-uncut") && msg.contains("cut at 3h"), "{msg}");
    let msg = refusal(
        &particles,
        Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(h)).backend(fast(1e-8)),
    );
    assert!(msg.contains("wendland-c4"), "{msg}");
    let msg = refusal(&particles, base(5).backend(fast(1e-8)));
    assert!(msg.contains("order 5") && msg.contains("up to 4"), "{msg}");
    // Order 4 in 3-D: moments of degree 8, whose rounding floor is above 1e-12.
    let msg = refusal(&lattice(3, 4), base(4).backend(fast(1e-12)));
    assert!(msg.contains("order 4") && msg.contains("rounding"), "{msg}");
    let msg = refusal(
        &particles,
        Config::new(KernelKind::GaussianUncut, 2, Smoothing::Adaptive { neighbours: 20 }).backend(fast(1e-8)),
    );
    assert!(msg.contains("adaptive"), "{msg}");
    let msg = refusal(&particles, base(2).backend(fast(1e-8)).amplification(true));
    assert!(msg.contains("amplification"), "{msg}");
    let approx = Approximator::new(&particles, base(2).backend(fast(1e-8))).unwrap();
    let err = approx.stencils(&[0.5, 0.5]).unwrap_err().to_string();
    assert!(err.contains("stencils"), "{err}");
}

/// The backend and the direct path on the same uncut kernel agree on a smooth non-polynomial
/// field: both solve the same system, so they differ by the moment errors propagated through
/// `Â` (`2 ‖Â⁻¹‖∞ (‖e‖∞ + ‖E‖∞ ‖ĉ‖∞)`, as in the reproduction test) and both paths' rounding;
/// every target of the lattice, corners included, is ok on both.
#[test]
fn backend_agrees_with_the_direct_path() {
    let particles = lattice(2, 24);
    let dx = 1.0 / 24.0;
    let h = 1.5 * dx;
    let f: Vec<f64> = particles
        .positions()
        .iter()
        .map(|x| (3.0 * x[0]).sin() * (2.0 * x[1]).cos() + 2.0)
        .collect();
    let direct = Approximator::new(
        &particles,
        Config::new(KernelKind::GaussianUncut, 2, Smoothing::Fixed(h)),
    )
    .unwrap();
    let want = direct.evaluate_at_particles(&[&f]).unwrap();
    let kernel = Kernel::new(KernelKind::GaussianUncut, 2, 2).unwrap();
    let q = kernel.normalisation() * dx * dx / (h * h);
    let (s_a, s_b) = moment_sensitivity(2, 2);
    let mass = q * particles.len() as f64;
    let field_mass: f64 = f.iter().map(|v| q * v.abs()).sum();
    let f_max = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut nb = Neighbourhood::default();
    for tol in [1e-6, 1e-10] {
        let config = Config::new(KernelKind::GaussianUncut, 2, Smoothing::Fixed(h))
            .backend(Backend::FastGauss { tolerance: tol });
        let fast = Approximator::new(&particles, config).unwrap();
        let got = fast.evaluate_at_particles(&[&f]).unwrap();
        let mut worst = 0.0f64;
        for t in 0..particles.len() {
            let (a, b) = (want.row(t, 0).expect("direct ok"), got.row(t, 0).expect("fast ok"));
            direct.neighbourhood(&particles.position(t), &mut nb);
            let (am, _, _) = ksph::reference::assemble(&nb, &kernel, 2);
            let inv = inverse_norm(&am);
            let kappa = condition(&nb, &kernel, 2);
            let alphas = multi_index::up_to(2, 2);
            let scaled: Vec<f64> = alphas
                .iter()
                .enumerate()
                .map(|(i, al)| a[i] * h.powi(al.degree() as i32))
                .collect();
            let c_max = scaled.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let allowed = 2.0 * inv * (s_b * tol * field_mass + s_a * tol * mass * c_max)
                + 2.0 * c_reproduction(nb.len(), 6) * EPS * kappa * (f_max + c_max);
            for (i, al) in alphas.iter().enumerate() {
                let diff = (b[i] * h.powi(al.degree() as i32) - scaled[i]).abs();
                worst = worst.max(diff / allowed);
                assert!(
                    diff <= allowed,
                    "tol {tol:e}, target {t}, {al:?}: difference {diff:e} > {allowed:e}"
                );
            }
        }
        println!("fast-gauss vs direct, tol {tol:e}: worst difference / bound = {worst:.2e}");
    }
}
