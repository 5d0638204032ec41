//! The error estimate and the fit ratio (docs/method.md §12), and the defaults that judge a
//! target (Λ̂ on by default).

use crate::common::EPS;
use ksph::scene::{Layout, SplitMix64, layout};
use ksph::{Approximator, Config, KernelKind, MultiIndex, ParticleSet, Smoothing};

/// Compadre's `test_square_qr` case: a 1-D order-1 target with exactly two neighbours, at the
/// default configuration. A linear function is reproduced to rounding: `f` and `f_x` to within
/// `1e-13` (Compadre's bound for its QR solve), which `(n + 4M) ε κ₁ max|f|` (the rounding of a
/// solve with κ₁ of the 2 × 2 system) is far below here.
#[test]
fn two_neighbours_at_order_one_meet_qr_accuracy() {
    let mut rng = SplitMix64::new(5);
    let mut checked = 0;
    for kind in [KernelKind::WendlandC4, KernelKind::CubicSpline, KernelKind::Gaussian] {
        for _ in 0..20 {
            let (a, b) = (0.2 + 0.2 * rng.uniform(), 0.6 + 0.2 * rng.uniform());
            let set = ParticleSet::new(1, &[a, b]).unwrap().with_volumes(vec![0.5, 0.5]).unwrap();
            let x = a + (b - a) * rng.uniform();
            // Both inside the support, the farther well inside it.
            let h = (b - a) / kind.support_radius() * 1.5;
            let (c0, c1) = (rng.uniform() - 0.5, 4.0 * (rng.uniform() - 0.5));
            let f = [c0 + c1 * a, c0 + c1 * b];
            let approx = Approximator::new(&set, Config::new(kind, 1, Smoothing::Fixed(h))).unwrap();
            let eval = approx.evaluate(&[x], &[&f]).unwrap();
            assert_eq!(eval.neighbour_count(0), 2);
            let (value, slope) = (eval.value(0, 0).unwrap(), eval.get(0, 0, 1).unwrap());
            let what = format!("{kind} at {x} between {a} and {b}, h {h}");
            assert!((value - (c0 + c1 * x)).abs() < 1e-13, "{what}: value {value}");
            assert!((slope - c1).abs() < 1e-13, "{what}: slope {slope} vs {c1}");
            checked += 1;
        }
    }
    assert_eq!(checked, 60);
}

/// The estimate of the derivatives below the top order is `|D^α f_k − D^α f_{k−1}|` on the same
/// neighbours: an evaluation at order `k − 1` with the same kernel and `h` solves the leading
/// block of the order-`k` system, so the two must agree to the rounding of both solves,
/// `(n + 4M) ε (κ₁ + κ₁') (max|f| + max|ĉ|) / H^{|α|}`. On data of degree `k` the order-`k` fit is
/// exact, so its residuals are rounding and the fit ratio is below 1.
#[test]
fn the_estimate_is_the_difference_to_the_lower_order() {
    let (d, k) = (2usize, 2u32);
    let (pts, dx) = layout(Layout::Halton, d, 900, 0);
    let coords: Vec<f64> = pts.iter().flat_map(|p| p[..d].to_vec()).collect();
    let set = ParticleSet::new(d, &coords)
        .unwrap()
        .with_volumes(vec![1.0 / pts.len() as f64; pts.len()])
        .unwrap();
    let f: Vec<f64> = pts
        .iter()
        .map(|p| 1.0 + 0.5 * p[0] - p[1] + 2.0 * p[0] * p[0] + 0.7 * p[0] * p[1] - 1.3 * p[1] * p[1])
        .collect();
    let mut checked = 0;
    for kind in [KernelKind::WendlandC4, KernelKind::Gaussian] {
        let h = 1.3 * dx;
        let targets: Vec<f64> = pts.iter().step_by(7).flat_map(|p| [p[0], p[1]]).collect();
        let high = Approximator::new(&set, Config::new(kind, k, Smoothing::Fixed(h))).unwrap();
        let low = Approximator::new(&set, Config::new(kind, k - 1, Smoothing::Fixed(h))).unwrap();
        let (eh, el) = (high.evaluate(&targets, &[&f]).unwrap(), low.evaluate(&targets, &[&f]).unwrap());
        let m = ksph::multi_index::count(d, k);
        for t in 0..eh.len() {
            if !eh.status(t).is_ok() || !el.status(t).is_ok() {
                continue;
            }
            let kappa = 1.0 / eh.rcond(t).unwrap() + 1.0 / el.rcond(t).unwrap();
            let n = eh.neighbour_count(t) as f64;
            let row = eh.row(t, 0).unwrap();
            let cmax = row
                .iter()
                .zip(eh.derivatives())
                .map(|(v, a)| v.abs() * h.powi(a.degree() as i32))
                .fold(0.0f64, f64::max);
            for (i, alpha) in eh.derivatives().iter().enumerate() {
                let est = eh.error_estimate(t, 0, i);
                if alpha.degree() == k {
                    // Top degree: Λ̂_α max|r_j|, Λ̂ being on by default.
                    assert!(est.is_some_and(|e| e >= 0.0), "target {t} {alpha}: {est:?}");
                    continue;
                }
                let j = el.derivatives().iter().position(|b| b == alpha).unwrap();
                let expected = (row[i] - el.get(t, 0, j).unwrap()).abs();
                let tol = (n + 4.0 * m as f64) * EPS * kappa * (4.0 + cmax) / h.powi(alpha.degree() as i32);
                let est = est.unwrap();
                assert!(
                    (est - expected).abs() <= tol,
                    "{kind} target {t} {alpha}: estimate {est:e}, difference to order {} {expected:e} (tolerance {tol:e})",
                    k - 1
                );
            }
            let ratio = eh.fit_ratio(t).unwrap();
            assert!(ratio < 1.0, "{kind} target {t}: fit ratio {ratio} on data of degree k");
            checked += 1;
        }
    }
    assert!(checked > 100, "{checked} targets checked");
    // Order 0 has no lower order: no fit ratio, and its only row (the top degree) gets Λ̂ max|r|.
    let zero = Approximator::new(&set, Config::new(KernelKind::WendlandC4, 0, Smoothing::Fixed(1.3 * dx))).unwrap();
    let e = zero.evaluate(&[0.5, 0.5], &[&f]).unwrap();
    assert!(e.fit_ratio(0).is_none());
    assert!(e.derivative_error_estimate(0, 0, MultiIndex::ZERO).is_some());
    // Off, Λ̂ takes the top-degree estimates with it; the lower ones stay.
    let off = Approximator::new(
        &set,
        Config::new(KernelKind::WendlandC4, k, Smoothing::Fixed(1.3 * dx)).amplification(false),
    )
    .unwrap();
    let e = off.evaluate(&[0.5, 0.5], &[&f]).unwrap();
    assert!(e.lambda(0).is_none());
    for (i, alpha) in e.derivatives().iter().enumerate() {
        assert_eq!(e.error_estimate(0, 0, i).is_some(), alpha.degree() < k, "{alpha}");
    }
}
