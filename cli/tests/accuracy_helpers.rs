//! The opt-in accuracy helpers of issue 3: one step of iterative refinement
//! (`Config::refine`, `SystemSpec::refine`, `ksph approx --refine`) and the explicit fallback to
//! lower orders (`Config::fallback(Fallback::LowerOrder)`, `ksph approx --fallback lower-order`),
//! through the library and the command line.

use crate::common::highprec::{self, Big, PREC, big};
use crate::common::*;
use crate::common::{ArgumentRounding, c_reproduction};
use crate::util::{Dir, Table, brute_neighbourhood, csv_text, ksph, max_abs};
use ksph::kernel::{Kernel, KernelKind};
use ksph::multi_index::{self, MultiIndex};
use ksph::neighbourhood::Neighbourhood;
use ksph::scene::SplitMix64;
use ksph::system::{self, Backend, SystemSpec, Workspace};
use ksph::testing::{neighbourhood, polynomial};
use ksph::{Approximator, Config, Fallback, ParticleSet, Refinement, Smoothing, Status, reference};
use nalgebra::DVector;
use proptest::prelude::*;

// ---------------------------------------------------------------------------------------------
// Refinement

/// Polynomial reproduction (docs/method.md §3) with refinement on, for both residuals: every refined
/// result is within the §3 bound, and within twice the bound of the unrefined one.
fn refined_reproduction(d: usize, k: u32, backend: Backend) {
    let m = unknowns(d, k);
    // Numerically singular draws (κ₁ > 1e13) are rejected, not passed: at most 4 per 16 checked,
    // so at least 80 % of the draws are checked (tests/reproduction.rs draws the same
    // neighbourhoods and rejected 1 of 865 on 2026-12-23).
    let mut runner = proptest::test_runner::TestRunner::new(replay::proptest_config(file!(), 16, 4));
    let strategy = (
        neighbourhood(d, m + 2..4 * m + 12, -6.0..6.0),
        polynomial(d, k),
        0..kernels_for(k).len(),
    );
    runner
        .run(&strategy, |(spec, poly, ki)| {
            let kind = kernels_for(k)[ki];
            let kernel = Kernel::new(kind, d, k).unwrap();
            let nb = spec.build(kind.support_radius());
            let f: Vec<f64> = nb.offset.iter().map(|o| poly.at_offset(o, nb.scale)).collect();
            let fmax = f.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let kappa = condition(&nb, &kernel, k);
            prop_assume!(
                kappa.is_finite() && kappa <= 1e13,
                "numerically singular: nothing to reproduce"
            );
            let bound = c_reproduction(nb.len(), m) * EPS * kappa * fmax;
            let mut sys = SystemSpec::new(kernel, k);
            sys.backend = backend;
            // Every system the κ filter above keeps is solved: neither threshold judges it.
            sys.rcond_min = 0.0;
            sys.lambda_max = f64::INFINITY;
            let mut plain = vec![0.0; m];
            let mut ws = Workspace::default();
            prop_assert!(system::solve(&nb, &sys, &[&f], &mut ws, &mut plain).status.is_ok());
            for how in [Refinement::Fma, Refinement::Compensated] {
                sys.refine = how;
                let mut refined = vec![0.0; m];
                let outcome = system::solve(&nb, &sys, &[&f], &mut ws, &mut refined);
                prop_assert!(outcome.status.is_ok(), "{outcome:?}");
                for (i, alpha) in multi_index::up_to(d, k).into_iter().enumerate() {
                    let h = nb.scale.powi(alpha.degree() as i32);
                    let err = (refined[i] * h - poly.scaled_derivative(alpha)).abs();
                    prop_assert!(
                        err <= bound,
                        "{kind} d={d} k={k} {alpha} {how:?}: error {err:e} > bound {bound:e}"
                    );
                    let change = (refined[i] - plain[i]).abs() * h;
                    prop_assert!(change <= 2.0 * bound, "{alpha} {how:?}: moved {change:e}");
                }
            }
            Ok(())
        })
        .unwrap();
}

#[test]
fn refinement_keeps_polynomial_reproduction_on_the_generated_path() {
    for (d, k) in generated_pairs() {
        refined_reproduction(d, k, Backend::Auto);
    }
}

#[test]
fn refinement_keeps_polynomial_reproduction_on_the_reference_path() {
    for (d, k) in [(1, 5), (2, 2), (3, 2)] {
        refined_reproduction(d, k, Backend::Reference);
    }
}

/// 2-D, order 2, Gaussian: `n` random particles in the support, squashed onto the x axis to
/// `|y| ≤ δ h`, which makes `Â` ill-conditioned (rcond ∝ δ⁴, docs/stability.md).
fn squashed(n: usize, delta: f64, seed: u64) -> Neighbourhood {
    let mut rng = SplitMix64::new(seed);
    let h = 1.0;
    let mut nb = Neighbourhood {
        dim: 2,
        scale: h,
        ..Default::default()
    };
    for j in 0..n {
        let x = (2.0 * rng.uniform() - 1.0) * 2.5 * h;
        let y = (2.0 * rng.uniform() - 1.0) * delta * h;
        nb.index.push(j as u32);
        nb.offset.push([x, y, 0.0]);
        nb.h.push(h);
        nb.volume.push(0.05 * (0.5 + rng.uniform()));
    }
    nb
}

/// On ill-conditioned systems that the default threshold accepts (rcond 1e-11 … 1e-9), the
/// reference path's own `f64` system (`Â` from `reference::assemble`, `b̂ = fl(W f)`) can be
/// rebuilt here and solved exactly: the compensated refinement step brings the solution from
/// `~ε κ` to a few ε of that exact solution, and its exact residual down to the rounding of ĉ
/// itself (componentwise backward error `ω = max_i |b̂ − Âĉ|_i / (|Â||ĉ| + |b̂|)_i ≤ 2ε`). The
/// normwise residual `‖b̂ − Âĉ‖∞` of the unrefined LU solve is already at that floor (LU with
/// partial pivoting is normwise backward stable), so it does not always decrease; the worst
/// componentwise one does, over the set.
#[test]
fn refinement_reduces_the_error_of_ill_conditioned_systems_to_rounding() {
    let kernel = Kernel::new(KernelKind::Gaussian, 2, 2).unwrap();
    let alphas = multi_index::up_to(2, 2);
    let mut tried = 0;
    let (mut worst0, mut worst1) = (0.0f64, 0.0f64);
    for seed in 0..40 {
        let nb = squashed(40, 0.01, 7000 + seed);
        let (a, w, _) = reference::assemble(&nb, &kernel, 2);
        let rcond = reference::reciprocal_condition(&a);
        if !(1e-11..1e-9).contains(&rcond) {
            continue;
        }
        tried += 1;
        let mut rng = SplitMix64::new(seed);
        let f: Vec<f64> = (0..nb.len()).map(|_| 2.0 * rng.uniform() - 1.0).collect();
        let b = &w * DVector::from_column_slice(&f);
        let bb: Vec<Big> = b.iter().map(|&v| big(v, PREC)).collect();
        let exact = highprec::solve(&a, &bb).unwrap();
        let cmax = exact.iter().map(|v| highprec::to_f64(v).abs()).fold(0.0, f64::max);
        let mut spec = SystemSpec::new(kernel.clone(), 2);
        spec.backend = Backend::Reference;
        // These squashed systems are meant to be solved (their rcond is in the range above): the
        // amplification threshold, which flags such stencils, does not judge them here.
        spec.lambda_max = f64::INFINITY;
        let m = alphas.len();
        let measure = |how: Refinement| -> (f64, f64) {
            let mut s = spec.clone();
            s.refine = how;
            let mut c = vec![0.0; m];
            let outcome = system::solve(&nb, &s, &[&f], &mut Workspace::default(), &mut c);
            assert!(outcome.status.is_ok(), "{outcome:?}");
            // h = 1: ĉ = c.
            let err = c
                .iter()
                .zip(&exact)
                .map(|(&v, e)| highprec::abs_diff(v, e))
                .fold(0.0, f64::max);
            let ac = highprec::mat_vec(&a, &c);
            let omega = (0..m)
                .map(|i| {
                    let size: f64 = (0..m).map(|j| (a[(i, j)] * c[j]).abs()).sum::<f64>() + b[i].abs();
                    highprec::abs_diff(b[i], &ac[i]) / size
                })
                .fold(0.0, f64::max);
            (err / cmax, omega)
        };
        let (err0, omega0) = measure(Refinement::None);
        let (err1, omega1) = measure(Refinement::Compensated);
        let what = format!("seed {seed}, rcond {rcond:e}");
        assert!(
            err1 <= 8.0 * EPS,
            "{what}: refined relative error {err1:e} (unrefined {err0:e})"
        );
        assert!(err1 < err0, "{what}: refined {err1:e} not below unrefined {err0:e}");
        assert!(
            omega1 <= 2.0 * EPS,
            "{what}: refined backward error {:.2} ε",
            omega1 / EPS
        );
        worst0 = worst0.max(omega0);
        worst1 = worst1.max(omega1);
    }
    assert!(tried >= 5, "only {tried} systems in the rcond range");
    assert!(worst1 < worst0, "worst ω: refined {worst1:e}, unrefined {worst0:e}");
    eprintln!(
        "{tried} systems: worst ω/ε unrefined {:.2}, refined {:.2}",
        worst0 / EPS,
        worst1 / EPS
    );
}

// ---------------------------------------------------------------------------------------------
// Fallback to lower orders

/// A cell-centred 10 × 10 lattice on the unit square (Δx = 0.1), volumes Δx², sampling
/// `f = 1 + 2x − 3y`.
fn lattice() -> (ParticleSet, Vec<f64>, Vec<[f64; 2]>) {
    let pts: Vec<[f64; 2]> = (0..100)
        .map(|i| [((i % 10) as f64 + 0.5) * 0.1, ((i / 10) as f64 + 0.5) * 0.1])
        .collect();
    let coords: Vec<f64> = pts.iter().flatten().copied().collect();
    let particles = ParticleSet::new(2, &coords)
        .unwrap()
        .with_volumes(vec![0.01; 100])
        .unwrap();
    let f = pts.iter().map(|p| linear(p[0], p[1])).collect();
    (particles, f, pts)
}

fn linear(x: f64, y: f64) -> f64 {
    1.0 + 2.0 * x - 3.0 * y
}

/// Wendland C4 at h = 0.13 (support 0.26): the interior target (0.5, 0.5) has enough neighbours
/// at order 2; the target (−0.05, −0.05) beyond the corner sees three particles, too few for
/// order 2 (M = 6), enough for order 1 (M = 3).
const H: f64 = 0.13;
const TARGETS: [f64; 4] = [0.5, 0.5, -0.05, -0.05];

/// The neighbourhood of [`lattice`] a target sees at `H` (brute force) and the field on it.
fn lattice_neighbourhood(x: [f64; 2]) -> (Neighbourhood, Vec<f64>) {
    let (_, f, pts) = lattice();
    let pts: Vec<[f64; 3]> = pts.iter().map(|p| [p[0], p[1], 0.0]).collect();
    let radius = KernelKind::WendlandC4.support_radius() * H;
    (
        brute_neighbourhood(&pts, &[0.01; 100], 2, &[x[0], x[1], 0.0], radius, H),
        f,
    )
}

/// docs/method.md §3's bound `C ε κ₁ max_j |f_j|` (`C = n + 4M`, `κ₁` of the reference assembly) on
/// the scaled reproduction error at order `k` of the target `(x, y)`.
fn reproduction_bound(x: [f64; 2], k: u32) -> f64 {
    let (nb, f) = lattice_neighbourhood(x);
    let kernel = Kernel::new(KernelKind::WendlandC4, 2, k).unwrap();
    c_reproduction(nb.len(), unknowns(2, k)) * EPS * condition(&nb, &kernel, k) * max_abs(&nb, &f)
}

/// [`reproduction_bound`] at the corner target `TARGETS[1]`.
fn corner_bound(k: u32) -> f64 {
    reproduction_bound([TARGETS[2], TARGETS[3]], k)
}

fn check_rescued_corner(backend: Backend) {
    let (particles, f, _) = lattice();
    let config = Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(H)).backend(backend);
    let strict = Approximator::new(&particles, config.clone()).unwrap();
    let before = strict.evaluate(&TARGETS, &[&f]).unwrap();
    assert_eq!(before.status(0), Status::Ok);
    assert_eq!(
        before.status(1),
        Status::TooFewNeighbours,
        "the default still reports the failure"
    );
    assert_eq!((before.order_used(1), before.lower_order_count()), (2, 0));
    assert!(before.row(1, 0).is_none() && before.value(1, 0).is_none());

    let approx = Approximator::new(&particles, config.fallback(Fallback::LowerOrder)).unwrap();
    let eval = approx.evaluate(&TARGETS, &[&f]).unwrap();
    let what = format!("{backend:?}");
    assert_eq!((eval.status(0), eval.order_used(0)), (Status::Ok, 2), "{what}");
    assert_eq!((eval.status(1), eval.order_used(1)), (Status::Ok, 1), "{what}");
    assert_eq!(eval.lower_order_count(), 1);
    let rcond = eval.rcond(1).unwrap();
    assert!(rcond > 0.0 && rcond < 1.0, "{what}: rcond of order 1: {rcond}");
    // Order 1 reproduces the linear field to the §3 bound (3 neighbours, M = 3, max|f| < 2).
    let tol = c_reproduction(3, 3) * EPS / rcond * 2.0;
    let value = eval.value(1, 0).unwrap();
    let fx = eval.derivative(1, 0, MultiIndex([1, 0, 0])).unwrap();
    let fy = eval.derivative(1, 0, MultiIndex([0, 1, 0])).unwrap();
    assert!((value - linear(-0.05, -0.05)).abs() <= tol, "{what}: f = {value}");
    assert!(
        (fx - 2.0).abs() * H <= tol && (fy + 3.0).abs() * H <= tol,
        "{what}: ∇f = {fx}, {fy}"
    );
    // The second derivatives do not exist at order 1; the full row is not offered.
    for (i, alpha) in eval.derivatives().iter().enumerate() {
        assert_eq!(eval.get(1, 0, i).is_some(), alpha.degree() <= 1, "{what}: {alpha}");
    }
    assert!(eval.derivative(1, 0, MultiIndex([2, 0, 0])).is_none());
    assert!(eval.row(1, 0).is_none());
    // The interior target is untouched.
    assert_eq!(eval.row(0, 0), before.row(0, 0));
    assert_eq!(eval.rcond(0), before.rcond(0));
}

#[test]
fn fallback_rescues_a_corner_at_order_1_on_both_paths() {
    check_rescued_corner(Backend::Auto);
    check_rescued_corner(Backend::Reference);
}

/// With only first derivatives kept, a rescued target's row is complete again; with only
/// second derivatives kept there is nothing a lower order could give, so the failure stays.
#[test]
fn fallback_respects_the_kept_derivatives() {
    let (particles, f, _) = lattice();
    let base = Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(H)).fallback(Fallback::LowerOrder);
    let gradient = base
        .clone()
        .derivatives(vec![MultiIndex([1, 0, 0]), MultiIndex([0, 1, 0])]);
    let eval = Approximator::new(&particles, gradient)
        .unwrap()
        .evaluate(&TARGETS, &[&f])
        .unwrap();
    assert_eq!(eval.order_used(1), 1);
    let row = eval.row(1, 0).expect("every kept derivative exists at order 1");
    // The linear field reproduced at order 1 (docs/method.md §3): |c_α − D^α f| h ≤ C ε κ₁ max_j |f_j|.
    let tol = corner_bound(1) / H;
    assert!(
        (row[0] - 2.0).abs() <= tol && (row[1] + 3.0).abs() <= tol,
        "{row:?} (tolerance {tol:e})"
    );

    let second = base.derivatives(vec![MultiIndex([2, 0, 0])]);
    let eval = Approximator::new(&particles, second)
        .unwrap()
        .evaluate(&TARGETS, &[&f])
        .unwrap();
    assert_eq!((eval.status(1), eval.order_used(1)), (Status::TooFewNeighbours, 2));
}

/// An `ill_conditioned` target (here by a demanding threshold at the box's vertex) falls back
/// too; a target that fails at every order keeps the status and rcond of order k.
#[test]
fn fallback_retries_ill_conditioned_targets_and_keeps_hopeless_ones() {
    let (particles, f, _) = lattice();
    let vertex = [0.0, 0.0];
    let rc = |k: u32| {
        let config = Config::new(KernelKind::WendlandC4, k, Smoothing::Fixed(H)).rcond_min(0.0);
        Approximator::new(&particles, config)
            .unwrap()
            .evaluate(&vertex, &[&f])
            .unwrap()
            .rcond(0)
            .unwrap()
    };
    let (r2, r1) = (rc(2), rc(1));
    assert!(r2 < r1, "order 2 rcond {r2:e} should be below order 1's {r1:e}");
    // A threshold between the two: ill-conditioned at 2, fine at 1.
    let threshold = (r1 * r2).sqrt();
    let config = Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(H)).rcond_min(threshold);
    let eval = Approximator::new(&particles, config.clone().fallback(Fallback::LowerOrder))
        .unwrap()
        .evaluate(&vertex, &[&f])
        .unwrap();
    assert_eq!((eval.status(0), eval.order_used(0)), (Status::Ok, 1));
    let used = eval.rcond(0).unwrap();
    // Two computations of 1/κ₁ of the same order-1 system: each path's Â is within
    // (n + 4M) ε of the exact one (relative, normwise; common::c_reproduction), which moves
    // ‖Â‖ by as much and ‖Â⁻¹‖ by κ₁ times as much, so rcond by (κ₁ + 1)(n + 4M) ε, twice for
    // two paths; their different kernel arguments add (κ₁ + 1) ‖δÂ‖₁/‖Â‖₁ with
    // |δÂ| ≤ common::ArgumentRounding::matrix (the kernel's slope over the arguments'
    // difference and its own rounding at each).
    let (nb, _) = lattice_neighbourhood(vertex);
    let kernel = Kernel::new(KernelKind::WendlandC4, 2, 1).unwrap();
    let (a, _, _) = reference::assemble(&nb, &kernel, 1);
    let kappa = 1.0 / reference::reciprocal_condition(&a);
    let norm1 = |m: &nalgebra::DMatrix<f64>| m.column_iter().map(|c| c.abs().sum()).fold(0.0, f64::max);
    let moved = norm1(&ArgumentRounding::new(&nb, &kernel, 1).matrix()) / norm1(&a);
    let tol = (kappa + 1.0) * (2.0 * c_reproduction(nb.len(), 3) * EPS + moved);
    assert!(
        (used / r1 - 1.0).abs() <= tol,
        "rcond {used:e}, order 1 alone {r1:e} (tolerance {tol:e})"
    );
    // A target with no neighbour fails at every order: it keeps the status of order 2.
    let eval = Approximator::new(&particles, config.fallback(Fallback::LowerOrder))
        .unwrap()
        .evaluate(&[5.0, 5.0], &[&f])
        .unwrap();
    assert_eq!((eval.status(0), eval.order_used(0)), (Status::TooFewNeighbours, 2));
    assert_eq!((eval.rcond(0), eval.lower_order_count()), (Some(0.0), 0));
}

// ---------------------------------------------------------------------------------------------
// The command line

/// Particles and targets of [`lattice`] / [`TARGETS`] as CSV files in a fresh folder.
fn files(name: &str) -> (Dir, String, String) {
    let dir = Dir::new(name);
    let (_, f, pts) = lattice();
    let rows: Vec<Vec<f64>> = pts.iter().zip(&f).map(|(q, &v)| vec![q[0], q[1], 0.01, v]).collect();
    let p = dir.write("p.csv", csv_text(&["x", "y", "vol", "f"], &rows));
    let t = dir.write(
        "t.csv",
        csv_text(&["x", "y"], &[TARGETS[..2].to_vec(), TARGETS[2..].to_vec()]),
    );
    (dir, p, t)
}

#[test]
fn cli_fallback_adds_order_used_and_leaves_higher_derivatives_empty() {
    let (_dir, p, tgt) = files("fallback");
    let base = [
        "approx",
        "--particles",
        &p,
        "--targets",
        &tgt,
        "--order",
        "2",
        "--kernel",
        "wendland-c4",
        "--h",
        "0.13",
    ];
    // Default: no order_used column, the corner fails, --strict exits 1.
    let run = ksph(&[&base[..], &["--strict"]].concat());
    assert_eq!(run.code, Some(1), "{}", run.stderr);
    let t = Table::parse(&run.stdout);
    assert_eq!(
        t.header,
        [
            "x", "y", "f", "f_x", "f_y", "f_xx", "f_xy", "f_yy", "rcond", "lambda", "status"
        ]
    );
    assert_eq!(t.status(1), "too_few_neighbors");
    assert!(run.stderr.contains("1 ok, 1 too_few_neighbors"), "{}", run.stderr);

    let run = ksph(&[&base[..], &["--fallback", "lower-order", "--strict"]].concat());
    assert_eq!(run.code, Some(0), "a rescued target counts as ok: {}", run.stderr);
    assert!(run.stderr.contains("2 ok (1 at a lower order)"), "{}", run.stderr);
    let t = Table::parse(&run.stdout);
    assert_eq!(
        t.header,
        [
            "x",
            "y",
            "f",
            "f_x",
            "f_y",
            "f_xx",
            "f_xy",
            "f_yy",
            "rcond",
            "lambda",
            "order_used",
            "status"
        ]
    );
    assert_eq!((t.cell(0, "order_used"), t.status(0)), ("2", "ok"));
    assert!(t.rows[0][2..9].iter().all(|c| !c.is_empty()), "{:?}", t.rows[0]);
    let corner = &t.rows[1];
    assert_eq!((t.cell(1, "order_used"), t.status(1)), ("1", "ok"), "{corner:?}");
    // Order 1 reproduces the linear field (docs/method.md §3): |c_α − D^α f| h^{|α|} ≤ C ε κ₁ max|f_j|
    // with κ₁ of the corner's order-1 reference assembly.
    let tol = corner_bound(1);
    let (value, fx, fy) = (t.num(1, "f"), t.num(1, "f_x"), t.num(1, "f_y"));
    assert!(
        (value - linear(-0.05, -0.05)).abs() <= tol,
        "{corner:?} (tolerance {tol:e})"
    );
    assert!(
        (fx - 2.0).abs() * H <= tol && (fy + 3.0).abs() * H <= tol,
        "{corner:?} (tolerance {:e})",
        tol / H
    );
    assert!(
        ["f_xx", "f_xy", "f_yy"].iter().all(|c| t.cell(1, c).is_empty()),
        "second derivatives: {corner:?}"
    );
    assert!(t.num(1, "rcond") > 0.0);

    // `none` is the default spelled out; anything else, or with --plain, is a usage error.
    let run = ksph(&[&base[..], &["--fallback", "none"]].concat());
    assert_eq!(run.code, Some(0));
    assert!(!run.stdout.contains("order_used"));
    for extra in [
        &["--fallback", "higher"][..],
        &["--fallback", "lower-order", "--plain"],
        &["--refine", "--plain"],
    ] {
        let run = ksph(&[&base[..], extra].concat());
        assert_eq!(run.code, Some(2), "{extra:?}: {}", run.stderr);
        assert!(run.stdout.is_empty());
    }
}

#[test]
fn cli_refine_keeps_the_columns_and_agrees_within_rounding() {
    let (_dir, p, _) = files("refine");
    let base = [
        "approx",
        "--particles",
        &p,
        "--order",
        "2",
        "--kernel",
        "wendland-c4",
        "--h",
        "0.13",
    ];
    let plain = ksph(&base);
    let refined = ksph(&[&base[..], &["--refine"]].concat());
    assert_eq!((plain.code, refined.code), (Some(0), Some(0)), "{}", refined.stderr);
    let (a, b) = (Table::parse(&plain.stdout), Table::parse(&refined.stdout));
    assert_eq!(a.header, b.header);
    assert_eq!(a.rows.len(), b.rows.len());
    for r in 0..a.rows.len() {
        // Same status and rcond.
        assert_eq!((a.cell(r, "rcond"), a.status(r)), (b.cell(r, "rcond"), b.status(r)));
        if a.status(r) != "ok" {
            continue;
        }
        // The field is linear, so both runs reproduce it to docs/method.md §3's bound
        // C ε κ₁ max_j |f_j| (scaled, κ₁ of the target's reference assembly): they agree to
        // twice it, h^{-|α|} in the columns' units.
        let tol = 2.0 * reproduction_bound([a.num(r, "x"), a.num(r, "y")], 2);
        for (name, degree) in [("f", 0), ("f_x", 1), ("f_y", 1)] {
            let (x, y) = (a.num(r, name), b.num(r, name));
            assert!(
                (x - y).abs() * H.powi(degree) <= tol,
                "target {r} {name}: {x} vs {y} (tolerance {:e})",
                tol / H.powi(degree)
            );
        }
    }
}
