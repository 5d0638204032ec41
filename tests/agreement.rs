//! The generated path agrees with the reference path (and stencils with direct solves) within
//! `2 (n + 4M) ε κ (max|f| + ‖ĉ‖∞)`, plus, between the two paths, the effect of their different
//! roundings of the kernel's argument. Perturbation theory for `Â ĉ = b̂` gives
//! `‖δĉ‖ ≲ κ (‖δb̂‖/‖Â‖ + ‖δÂ‖/‖Â‖ ‖ĉ‖)`; the rounding errors of either path are bounded by
//! `(n + 4M) ε` relative (see `common::c_reproduction`), `b̂` scales with `max|f|`, and for
//! random data (unlike polynomials) `‖ĉ‖` can be far larger than `max|f|`, so it enters the
//! scale. The difference of two paths is within twice one path's bound: a few hundred `ε κ`.
//!
//! The paths compute `q = |x_j − x|/h_j` differently (`|y|/h_j` against `|y/H|·(H/h_j)`), so
//! each neighbour's weights see arguments a few `ε` apart. Near the edge of a compact support
//! that is not a small relative change of the weight (`|q W'(q)/W(q)|` is unbounded as
//! `W → 0`), so the relative bound above does not cover it when every neighbour sits near the
//! edge (seen: quintic spline, d = 1, k = 0, variable h, 9e-15 against 3e-15). The term
//! [`ArgumentRounding`] adds is derived per case from the neighbourhood (`tests/common`).

use crate::common::c_reproduction;
use crate::common::*;
use ksph::kernel::Kernel;
use ksph::multi_index;
use ksph::reference;
use ksph::system::{self, Backend, Method, SystemSpec, Workspace};
use ksph::testing::neighbourhood;
use proptest::prelude::*;
use std::cell::Cell;

/// `default` cases, or `PROPTEST_CASES` when it is set (for long runs by hand: the explicit
/// count of a `Config` otherwise wins over the variable).
fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn spec(kernel: &Kernel, k: u32, backend: Backend, method: Method) -> SystemSpec {
    let mut s = SystemSpec::new(kernel.clone(), k);
    s.backend = backend;
    s.method = method;
    s.rcond_min = 0.0;
    // Agreement on every solvable system, however large its weights (tests/trust.rs tests the
    // threshold).
    s.lambda_max = f64::INFINITY;
    s
}

/// Scales derivative `i` back to `H^{|α|} D^α f`.
fn scaled(values: &[f64], alphas: &[ksph::MultiIndex], h: f64) -> Vec<f64> {
    values
        .iter()
        .zip(alphas)
        .map(|(&v, a)| v * h.powi(a.degree() as i32))
        .collect()
}

/// Random cases (a fresh seed each run; a failure prints the shrunk case).
#[test]
fn generated_and_reference_paths_agree() {
    // The worst observed |generated − reference| / tolerance, and against the tolerance
    // without the argument term (which exceeds 1 on the cases that need the term).
    let (worst, worst_without) = (Cell::new(0.0f64), Cell::new(0.0f64));
    let total = Cell::new(0usize);
    for (d, k) in generated_pairs() {
        let m = unknowns(d, k);
        let alphas = multi_index::up_to(d, k);
        let mut runner = proptest::test_runner::TestRunner::new(proptest::test_runner::Config {
            cases: cases(24),
            ..Default::default()
        });
        let strategy = (
            neighbourhood(d, m + 2..4 * m + 12, -6.0..6.0),
            proptest::collection::vec(-1.0..1.0f64, 4 * m + 12),
            0..kernels_for(k).len(),
        );
        runner
            .run(&strategy, |(nspec, values, ki)| {
                let kind = kernels_for(k)[ki];
                let kernel = Kernel::new(kind, d, k).unwrap();
                let nb = nspec.build(kind.support_radius());
                let f = &values[..nb.len()];
                let fmax = f.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                let (a_hat, _, _) = reference::assemble(&nb, &kernel, k);
                let kappa = 1.0 / reference::reciprocal_condition(&a_hat);
                prop_assume!(kappa.is_finite() && kappa < 1e13);
                let argument = ArgumentRounding::new(&nb, &kernel, k);
                let mut ws = Workspace::default();
                let (mut fast, mut slow) = (vec![0.0; m], vec![0.0; m]);
                let gen_spec = spec(&kernel, k, Backend::Auto, Method::Corrected);
                prop_assert!(gen_spec.uses_generated_code());
                let o1 = system::solve(&nb, &gen_spec, &[f], &mut ws, &mut fast);
                let est_fast = scaled(ws.error_estimate(), &alphas, nb.scale);
                let o2 = system::solve(
                    &nb,
                    &spec(&kernel, k, Backend::Reference, Method::Corrected),
                    &[f],
                    &mut ws,
                    &mut slow,
                );
                let est_slow = scaled(ws.error_estimate(), &alphas, nb.scale);
                prop_assert!(o1.status.is_ok() && o2.status.is_ok(), "{o1:?} {o2:?}");
                // Both estimate 1/κ₁ from an inverse computed in floating point: they agree to
                // within the inverse's own relative accuracy, ~κε, and to first order within
                // (κ + 1) ‖δÂ‖₁/‖Â‖₁ for the argument's rounding (‖Â‖ moves by ‖δÂ‖, ‖Â⁻¹‖ by
                // ‖Â⁻¹‖² ‖δÂ‖).
                let (r1, r2) = (o1.rcond.unwrap(), o2.rcond.unwrap());
                let moved_a = norm1(&argument.matrix()) / norm1(&a_hat);
                prop_assert!(
                    (r1 / r2 - 1.0).abs() <= 1e-6f64.max(100.0 * EPS * kappa + (kappa + 1.0) * moved_a),
                    "rcond {r1:e} vs {r2:e}"
                );
                let (a, b) = (scaled(&fast, &alphas, nb.scale), scaled(&slow, &alphas, nb.scale));
                let cmax = b.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
                let rounding = 2.0 * c_reproduction(nb.len(), m) * EPS * kappa * (fmax + cmax);
                let moved = argument.solution(&a_hat, f, &b);
                for i in 0..m {
                    let tol = rounding + moved[i];
                    let err = (a[i] - b[i]).abs();
                    worst.set(worst.get().max(err / tol));
                    worst_without.set(worst_without.get().max(err / rounding));
                    prop_assert!(
                        err <= tol,
                        "{kind} d={d} k={k} {}: generated {} vs reference {} (tolerance {rounding:e} + {:e} for the argument, κ = {kappa:e})",
                        alphas[i],
                        a[i],
                        b[i],
                        moved[i]
                    );
                }
                // The error estimate below the top degree, |ĉ − ĉ'| with ĉ' the order-(k−1)
                // solution on the leading block: each path's ĉ' within the bound above for the
                // leading block (its own κ₁ and argument term), so the two estimates within the
                // sum of the two bounds.
                if k >= 1 {
                    let m1 = unknowns(d, k - 1);
                    let low_kernel = Kernel::new(kind, d, k - 1).unwrap();
                    let mut low = vec![0.0; m1];
                    let lo = system::solve(
                        &nb,
                        &spec(&low_kernel, k - 1, Backend::Reference, Method::Corrected),
                        &[f],
                        &mut ws,
                        &mut low,
                    );
                    let a11 = a_hat.view((0, 0), (m1, m1)).into_owned();
                    let kappa1 = 1.0 / reference::reciprocal_condition(&a11);
                    if lo.status.is_ok() && kappa1 < 1e13 {
                        let low = scaled(&low, &alphas[..m1], nb.scale);
                        let lmax = low.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
                        let low_rounding = 2.0 * c_reproduction(nb.len(), m1) * EPS * kappa1 * (fmax + lmax);
                        let low_moved = ArgumentRounding::new(&nb, &low_kernel, k - 1).solution(&a11, f, &low);
                        for i in 0..m1 {
                            let tol = rounding + moved[i] + low_rounding + low_moved[i];
                            let err = (est_fast[i] - est_slow[i]).abs();
                            prop_assert!(
                                err <= tol,
                                "{kind} d={d} k={k} {} estimate: generated {:e} vs reference {:e} (tolerance {tol:e})",
                                alphas[i],
                                est_fast[i],
                                est_slow[i]
                            );
                        }
                    }
                    prop_assert_eq!(o1.fit_ratio.is_some(), o2.fit_ratio.is_some());
                }
                // Both have the top-degree estimate (Λ̂ is on by default) or neither.
                for i in 0..m {
                    prop_assert_eq!(est_fast[i].is_finite(), est_slow[i].is_finite(), "{}", alphas[i]);
                }
                // Plain SPH: the same sums, no solve; the summation order differs, and the
                // argument's rounding moves the sums by up to `η Σ_j E_{rj} |f_j|`.
                let (mut p1, mut p2) = (vec![0.0; m], vec![0.0; m]);
                system::solve(
                    &nb,
                    &spec(&kernel, k, Backend::Auto, Method::PlainSph),
                    &[f],
                    &mut ws,
                    &mut p1,
                );
                system::solve(
                    &nb,
                    &spec(&kernel, k, Backend::Reference, Method::PlainSph),
                    &[f],
                    &mut ws,
                    &mut p2,
                );
                let (a, b) = (scaled(&p1, &alphas, nb.scale), scaled(&p2, &alphas, nb.scale));
                let wsum: f64 = a.iter().chain(&b).map(|v| v.abs()).sum::<f64>() + fmax;
                let moved = argument.sums(f);
                for i in 0..m {
                    prop_assert!(
                        (a[i] - b[i]).abs() <= 2.0 * nb.len() as f64 * EPS * wsum * 10.0 + moved[i],
                        "plain {}: {} vs {} (argument term {:e})",
                        alphas[i],
                        a[i],
                        b[i],
                        moved[i]
                    );
                }
                total.set(total.get() + 1);
                Ok(())
            })
            .unwrap();
    }
    eprintln!(
        "{} cases: worst |generated − reference| / tolerance {:.3}; against the tolerance without the argument term {:.3}",
        total.get(),
        worst.get(),
        worst_without.get()
    );
}

/// `‖A‖₁`, the largest column sum.
fn norm1(a: &nalgebra::DMatrix<f64>) -> f64 {
    a.column_iter().map(|c| c.abs().sum()).fold(0.0, f64::max)
}

#[test]
fn stencils_agree_with_direct_solves() {
    for (d, k) in [(1, 3), (2, 2), (2, 4), (3, 2), (3, 3)] {
        let m = unknowns(d, k);
        let alphas = multi_index::up_to(d, k);
        let mut runner = proptest::test_runner::TestRunner::new(proptest::test_runner::Config {
            cases: 16,
            ..Default::default()
        });
        let strategy = (
            neighbourhood(d, m + 2..3 * m + 12, -3.0..3.0),
            proptest::collection::vec(-1.0..1.0f64, 3 * m + 12),
        );
        runner
            .run(&strategy, |(nspec, values)| {
                let kind = ksph::KernelKind::Gaussian;
                let kernel = Kernel::new(kind, d, k).unwrap();
                let nb = nspec.build(kind.support_radius());
                let f = &values[..nb.len()];
                let fmax = f.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                let kappa = condition(&nb, &kernel, k);
                prop_assume!(kappa.is_finite() && kappa < 1e13);
                for backend in [Backend::Auto, Backend::Reference] {
                    let s = spec(&kernel, k, backend, Method::Corrected);
                    let mut ws = Workspace::default();
                    let mut direct = vec![0.0; m];
                    system::solve(&nb, &s, &[f], &mut ws, &mut direct);
                    let mut w = Vec::new();
                    let o = system::stencil(&nb, &s, &mut ws, &mut w);
                    prop_assert!(o.status.is_ok());
                    let n = nb.len();
                    // Applying the inverse explicitly instead of the LU solve adds an error of
                    // the same order as the solve's own.
                    let cmax = (0..m)
                        .map(|i| (direct[i] * nb.scale.powi(alphas[i].degree() as i32)).abs())
                        .fold(0.0, f64::max);
                    let tol = 2.0 * c_reproduction(n, m) * EPS * kappa * (fmax + cmax);
                    for i in 0..m {
                        let applied: f64 = (0..n).map(|j| w[i * n + j] * f[j]).sum();
                        let scale = nb.scale.powi(alphas[i].degree() as i32);
                        prop_assert!(
                            ((applied - direct[i]) * scale).abs() <= tol,
                            "{backend:?} {}: stencil {applied} vs direct {}",
                            alphas[i],
                            direct[i]
                        );
                    }
                }
                Ok(())
            })
            .unwrap();
    }
}

/// A workspace carries nothing from one target to the next: a sequence of neighbourhoods
/// (variable and uniform `h`, growing and shrinking counts, every kernel) solved through one
/// reused workspace gives bit for bit what a fresh workspace gives. Caught a stale `(H/h_j)²`
/// left by a variable-`h` target and read by the next target whose neighbours all had one `h`.
#[test]
fn a_reused_workspace_remembers_nothing() {
    for (d, k) in generated_pairs() {
        let m = unknowns(d, k);
        let mut runner = proptest::test_runner::TestRunner::new(proptest::test_runner::Config {
            cases: 8,
            ..Default::default()
        });
        let strategy = proptest::collection::vec(
            (
                neighbourhood(d, m + 2..4 * m + 12, -3.0..3.0),
                proptest::collection::vec(-1.0..1.0f64, 4 * m + 12),
                0..kernels_for(k).len(),
            ),
            2..6,
        );
        runner
            .run(&strategy, |cases| {
                let mut reused = Workspace::default();
                for (nspec, values, ki) in &cases {
                    let kind = kernels_for(k)[*ki];
                    let kernel = Kernel::new(kind, d, k).unwrap();
                    let nb = nspec.build(kind.support_radius());
                    let f = &values[..nb.len()];
                    for backend in [Backend::Auto, Backend::Reference] {
                        let s = spec(&kernel, k, backend, Method::Corrected);
                        let (mut again, mut fresh) = (vec![0.0; m], vec![0.0; m]);
                        let o1 = system::solve(&nb, &s, &[f], &mut reused, &mut again);
                        let o2 = system::solve(&nb, &s, &[f], &mut Workspace::default(), &mut fresh);
                        prop_assert_eq!(o1, o2);
                        prop_assert_eq!(&again, &fresh, "{:?} {} variable h {}", backend, kind, nspec.variable_h);
                        let (mut w1, mut w2) = (Vec::new(), Vec::new());
                        let o1 = system::stencil(&nb, &s, &mut reused, &mut w1);
                        let o2 = system::stencil(&nb, &s, &mut Workspace::default(), &mut w2);
                        prop_assert_eq!(o1, o2);
                        prop_assert_eq!(&w1, &w2, "stencil, {:?} {}", backend, kind);
                    }
                }
                Ok(())
            })
            .unwrap();
    }
}

/// Applying stencils to several fields at once gives, bit for bit, what applying them to each
/// field alone gives: every sum runs over the same neighbours in the same order, whatever the
/// number of fields (the multi-field loop only reorders which sums advance together).
#[test]
fn stencils_apply_to_many_fields_as_to_each_alone() {
    use ksph::scene::{Layout, TestFunction, layout};
    for (d, k, n) in [(2, 2, 400), (3, 2, 512), (1, 3, 60)] {
        let (pts, dx) = layout(Layout::Halton, d, n, 3);
        let coords: Vec<f64> = pts.iter().flat_map(|p| p[..d].to_vec()).collect();
        let particles = ksph::ParticleSet::new(d, &coords).unwrap();
        let config = ksph::Config::new(ksph::KernelKind::Gaussian, k, ksph::Smoothing::Fixed(1.3 * dx));
        let approx = ksph::Approximator::new(&particles, config).unwrap();
        let st = approx.stencils(&coords).unwrap();
        let fields: Vec<Vec<f64>> = [
            TestFunction::Franke,
            TestFunction::SineProduct,
            TestFunction::Exponential,
        ]
        .iter()
        .map(|t| pts.iter().map(|p| t.value(p, d)).collect())
        .collect();
        // Three and ten fields take the unrolled loops row by row, each field alone the one that
        // sums four (then two) rows at once (six rows in 2-D, ten in 3-D, four in 1-D);
        // seventeen (the three repeated) the general one.
        let three: Vec<&[f64]> = fields.iter().map(|f| f.as_slice()).collect();
        let many = |n: usize| -> Vec<&[f64]> { (0..n).map(|i| three[i % 3]).collect() };
        let (ten, seventeen) = (many(10), many(17));
        for refs in [three, ten, seventeen] {
            let all = st.apply(&refs).unwrap();
            let mut compared = 0;
            for (fi, field) in refs.iter().enumerate() {
                let one = st.apply(&[field]).unwrap();
                for t in 0..st.len() {
                    for (i, &alpha) in st.derivatives().iter().enumerate() {
                        let (a, b) = (all.get(t, fi, i), one.get(t, 0, i));
                        compared += usize::from(a.is_some());
                        assert_eq!(
                            a.map(f64::to_bits),
                            b.map(f64::to_bits),
                            "d={d} k={k} {} fields: target {t} field {fi} {alpha}: {a:?} vs {b:?}",
                            refs.len()
                        );
                    }
                }
            }
            // Not vacuous: most targets have numbers to compare.
            assert!(
                compared > refs.len() * st.len() * st.derivatives().len() / 2,
                "d={d}: {compared}"
            );
        }
    }
}
