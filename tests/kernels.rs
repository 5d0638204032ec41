//! Kernels: derivatives against finite differences, unit integrals, finite limits at `q = 0`.

use ksph::kernel::{Kernel, KernelKind};
use ksph::multi_index::{self, MultiIndex};

/// The highest order to test a kernel at.
fn top(kind: KernelKind) -> u32 {
    kind.smoothness().unwrap_or(6).min(4)
}

fn unit(axis: usize) -> MultiIndex {
    let mut e = [0u8; 3];
    e[axis] = 1;
    MultiIndex(e)
}

/// Central differences of `D^r K` along each axis against `D^{r + e_i} K`. With step `δ` the
/// difference quotient errs by at most `δ²/6 · max|D^{r+3e_i} K| + ε max|D^r K| / δ`; with
/// `δ = 1e-4` and the kernel's derivatives of order ≤ 7 bounded by `B ≈ 10³ σ` on these
/// samples, the bound is below `2e-9 · B`, so `1e-5 σ` leaves a safety factor of 5.
#[test]
fn derivatives_match_finite_differences() {
    let delta = 1e-4;
    for kind in KernelKind::ALL {
        for dim in 1..=3 {
            let k = top(kind);
            let kernel = Kernel::new(kind, dim, k).unwrap();
            let tol = 1e-5 * kernel.normalisation() * 100.0;
            let samples: [[f64; 3]; 5] = [
                [0.31, 0.17, -0.22],
                [0.83, -0.41, 0.12],
                [-1.27, 0.35, 0.4],
                [0.6, 1.1, -0.9],
                [-0.25, -0.5, 0.3],
            ];
            for y0 in samples {
                let mut y = [0.0; 3];
                y[..dim].copy_from_slice(&y0[..dim]);
                let q = ksph::kernel::norm(&y, dim);
                // Stay clear of the spline knots and the support edge, where derivatives of
                // order above the smoothness jump.
                if [1.0, 2.0, kind.support_radius()].iter().any(|&b| (q - b).abs() < 0.05) || q > kind.support_radius()
                {
                    continue;
                }
                for r in multi_index::up_to(dim, k - 1) {
                    for axis in 0..dim {
                        let (mut yp, mut ym) = (y, y);
                        yp[axis] += delta;
                        ym[axis] -= delta;
                        let fd = (kernel.derivative(r, &yp) - kernel.derivative(r, &ym)) / (2.0 * delta);
                        let mut up = r;
                        up.0[axis] += 1;
                        let exact = kernel.derivative(up, &y);
                        assert!(
                            (fd - exact).abs() <= tol,
                            "{kind} d={dim} D^{up} at {y:?}: finite difference {fd} vs {exact}"
                        );
                    }
                }
            }
        }
    }
    let _ = unit(0);
}

/// `∫ K = S_{d−1} ∫_0^R K(q e_x) q^{d−1} dq`, by composite Simpson on each smooth piece through
/// the evaluation path (`Kernel::value`). Simpson's error with 4000 intervals per unit of `q` is
/// below `1e-13` for these kernels (fourth derivatives ≲ 10³), far below the `1e-11` asked.
#[test]
fn every_kernel_integrates_to_one() {
    for kind in KernelKind::ALL {
        for dim in 1..=3 {
            let kernel = Kernel::new(kind, dim, 0).unwrap();
            let r = kind.support_radius();
            let area = [2.0, 2.0 * std::f64::consts::PI, 4.0 * std::f64::consts::PI][dim - 1];
            let mut total = 0.0;
            let knots: Vec<f64> = (0..=r as usize).map(|v| v as f64).collect();
            for w in knots.windows(2) {
                let (a, b) = (w[0], w[1]);
                let n = 4000;
                let step = (b - a) / n as f64;
                // Just inside the piece: the kernel is evaluated on [a, b).
                let f = |q: f64| {
                    let q = q.clamp(a, b - 1e-15 * b.max(1.0));
                    kernel.value(&[q, 0.0, 0.0]) * q.powi(dim as i32 - 1)
                };
                let mut s = f(a) + f(b);
                for i in 1..n {
                    s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(a + i as f64 * step);
                }
                total += s * step / 3.0;
            }
            total *= area;
            assert!((total - 1.0).abs() < 1e-11, "{kind} in {dim}-D integrates to {total}");
        }
    }
}

/// At `y = 0` and as `y → 0` from any direction every derivative up to the kernel's smoothness
/// is finite, and tends to its value at 0 (the radial functions' poles cancel, docs/method.md §7).
/// The remainder `D^r K(y) − D^r K(0)` is `O(|y|^p)` with `p ≥ 1` (the kernels are `C^s` with a
/// leading non-smooth term `|y|^{s+1}`, and the smooth part is Lipschitz), so its slope at
/// `|y| = 1e-3` along the same direction bounds it below: `|remainder(y)| ≤ |y| · L` with
/// `L = |D^r K(1e-3 u) − D^r K(0)| / 1e-3` (a factor 2 of margin), plus rounding
/// `≈ 1e-14 · scale` in evaluating the radial polynomials.
#[test]
fn limits_at_the_origin_are_finite_and_continuous() {
    for kind in KernelKind::ALL {
        for dim in 1..=3 {
            let k = kind.smoothness().unwrap_or(6);
            let kernel = Kernel::new(kind, dim, k).unwrap();
            for r in multi_index::up_to(dim, k) {
                let at0 = kernel.derivative(r, &[0.0; 3]);
                assert!(at0.is_finite(), "{kind} d={dim} D^{r} at 0 is {at0}");
                let direction = |s: f64| {
                    let mut y = [0.0; 3];
                    let u = [[1.0, 0.0, 0.0], [0.6, -0.8, 0.0], [0.6, -0.48, 0.64]][dim - 1];
                    for (i, v) in y.iter_mut().enumerate().take(dim) {
                        *v = s * u[i];
                    }
                    y
                };
                let slope = (kernel.derivative(r, &direction(1e-3)) - at0).abs() / 1e-3;
                let scale = at0.abs().max(kernel.normalisation());
                for s in [1e-300, 1e-200, 1e-100, 1e-31, 1e-29, 1e-12, 1e-8, 1e-5] {
                    let v = kernel.derivative(r, &direction(s));
                    assert!(v.is_finite(), "{kind} d={dim} D^{r} at |y| = {s:e} is {v}");
                    assert!(
                        (v - at0).abs() <= 2.0 * s * slope + 1e-14 * scale,
                        "{kind} d={dim} D^{r}: {v} at |y| = {s:e} vs {at0} at 0 (slope {slope:e})"
                    );
                }
            }
        }
    }
}

#[test]
fn orders_above_smoothness_are_refused_with_both_named() {
    for kind in KernelKind::ALL {
        if let Some(s) = kind.smoothness() {
            let e = Kernel::new(kind, 2, s + 1).unwrap_err().to_string();
            assert!(
                e.contains(kind.name()) && e.contains(&format!("order {}", s + 1)) && e.contains(&s.to_string()),
                "{e}"
            );
            assert!(Kernel::new(kind, 2, s).is_ok());
        }
    }
}
