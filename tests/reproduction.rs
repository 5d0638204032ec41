//! Polynomial reproduction to machine precision (docs/method.md §3), on the generated path, for every
//! generated `(d, k)` pair and every kernel smooth enough, on random irregular neighbourhoods
//! with `h` from 1e-6 to 1e6.

use crate::common::*;
use ksph::kernel::Kernel;
use ksph::multi_index;
use ksph::system::{self, Backend, SystemSpec, Workspace};
use ksph::testing::{neighbourhood, polynomial};
use proptest::prelude::*;

fn check_pair(d: usize, k: u32, backend: Backend) {
    let m = unknowns(d, k);
    // Numerically singular draws (κ₁ > 1e13) are rejected, not passed: at most 8 per 48 checked,
    // so at least 85 % of the draws are checked (1 of 865 draws over all pairs was rejected on
    // 2026-12-23).
    let mut runner = proptest::test_runner::TestRunner::new(replay::proptest_config(file!(), 48, 8));
    let strategy = (
        neighbourhood(d, m + 2..4 * m + 12, -6.0..6.0),
        polynomial(d, k),
        0..kernels_for(k).len(),
    );
    let worst = std::cell::Cell::new(0.0f64);
    let skipped = std::cell::Cell::new(0usize);
    runner
        .run(&strategy, |(spec, poly, ki)| {
            let kind = kernels_for(k)[ki];
            let kernel = Kernel::new(kind, d, k).unwrap();
            let nb = spec.build(kind.support_radius());
            let f: Vec<f64> = nb.offset.iter().map(|o| poly.at_offset(o, nb.scale)).collect();
            let fmax = f.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let kappa = condition(&nb, &kernel, k);
            skipped.set(skipped.get() + usize::from(!kappa.is_finite() || kappa > 1e13));
            prop_assume!(kappa.is_finite() && kappa <= 1e13, "numerically singular: nothing to reproduce");
            let mut sys = SystemSpec::new(kernel, k);
            sys.backend = backend;
            sys.rcond_min = 0.0;
            // Rounding on every solvable system: the amplification threshold (a policy on which
            // results to trust, tested in tests/trust.rs) must not hide one.
            sys.lambda_max = f64::INFINITY;
            let mut out = vec![0.0; m];
            let outcome = system::solve(&nb, &sys, &[&f], &mut Workspace::default(), &mut out);
            prop_assert!(outcome.status.is_ok(), "{:?} with κ = {kappa:e}", outcome);
            for (i, alpha) in multi_index::up_to(d, k).into_iter().enumerate() {
                let exact = poly.scaled_derivative(alpha);
                let mut got = out[i];
                for _ in 0..alpha.degree() {
                    got *= nb.scale;
                }
                let err = (got - exact).abs();
                let ratio = err / (EPS * kappa * fmax);
                // A zero polynomial (max|f| = 0) must come out exactly 0; the ratio is then 0/0.
                if fmax > 0.0 {
                    worst.set(worst.get().max(ratio));
                }
                prop_assert!(
                    err <= c_reproduction(nb.len(), m) * EPS * kappa * fmax,
                    "{kind} d={d} k={k} {alpha}: got {got}, exact {exact}, error {err:e} = {ratio:.1} ε κ max|f| (κ = {kappa:e}, h = {:e}, {:?})",
                    nb.scale,
                    spec.region
                );
            }
            Ok(())
        })
        .unwrap();
    eprintln!(
        "d={d} k={k} {backend:?}: worst observed C = {:.2}, {} rejected",
        worst.get(),
        skipped.get()
    );
    // The bound's constant n + 4M is a worst case; what is observed is guarded too.
    assert!(
        worst.get() <= C_OBSERVED,
        "d={d} k={k} {backend:?}: observed C = {:.2} above {C_OBSERVED}",
        worst.get()
    );
}

#[test]
fn generated_path_reproduces_polynomials() {
    for (d, k) in generated_pairs() {
        check_pair(d, k, Backend::Auto);
    }
}

#[test]
fn reference_path_reproduces_polynomials() {
    for (d, k) in [(1, 5), (2, 2), (3, 2), (3, 4)] {
        check_pair(d, k, Backend::Reference);
    }
}
