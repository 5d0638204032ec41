//! Kernel normalisations and derivatives against exact SymPy values
//! (`sympy_ref/data/kernel_values.json`, written by `sympy_ref/export_kernel_values.py`).
//!
//! The reference holds, for every kernel, d = 1, 2, 3 and 14 sample points `y` (17 for
//! gaussian-uncut, whose cut at 6.5 lies beyond the others' last point; binary64
//! numbers, so both sides evaluate at the same point), the exact `(D^r K)(y; h = 1)` (σ included)
//! for every `|r| ≤ min(smoothness, 4)`, rounded to 25 digits, and a rounding-error scale `S(y)`.
//!
//! Tolerance: `|rust − exact| ≤ C · ε · S(y)`, `C = 64`, `ε = 2^-52`. Why:
//! `S(y) = σ Σ_m (Σ_β |c_{r,m,β} y^β|) · (Ã_m(q) + q |F_m'(q)|)`, with `Ã_m` the absolute-value
//! evaluation of `F_m` in the better of its two standard forms (expanded Laurent polynomial or
//! `(a − q)^{p−m} ×` cofactor). By the standard forward error bounds for Horner's rule and sums
//! (Higham, *Accuracy and Stability of Numerical Algorithms*, ch. 3-4 and §5.1), evaluating
//! `σ Σ_m P_{r,m}(y) F_m(q)` in floating point errs by at most `γ_N S(y)`, `γ_N ≈ N u`,
//! `u = ε/2`, where `N` counts the roundings on the longest path: Horner on ≤ 12 coefficients
//! (≤ 24), the power `q^{low}` of a Laurent polynomial (≤ 4) or the edge factor `(a − q)^p`
//! (≤ 9), the monomial `y^β` and its coefficient (≤ 5), the sum over `β` (≤ 10) and over `m`
//! (≤ 4), the products by `F_m` and `σ` (2), the relative error of `q = |y|` (≤ 3, which enters
//! through the `q |F_m'|` term) and of `σ` itself (computed by Gauss–Legendre quadrature: ≤ 30).
//! That is `N < 100`, so `γ_N S ≤ 50 ε S`; `C = 64` leaves a modest margin and nothing more.
//! (Observed: the largest error is below 3 ε S, from σ; the test prints it with --nocapture.)
//! Outside the support `S = 0`: the value must be exactly zero; at `y = 0` odd derivatives
//! must be exactly zero as well (every term has a factor `y_i`).
//!
//! `σ_d` is checked to `64 ε σ_d` relative, by the same count.

use ksph::MultiIndex;
use ksph::kernel::{Kernel, KernelKind};
use serde_json::Value;

const C: f64 = 64.0;

fn reference() -> Value {
    // KSPH_SYMPY_VALUES overrides the file (to check that a corrupted copy fails).
    let path = std::env::var("KSPH_SYMPY_VALUES")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/sympy_ref/data/kernel_values.json").to_string());
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path} is not JSON: {e}"))
}

/// A decimal string, parsed with Rust's correctly rounded `str::parse`.
fn num(v: &Value) -> f64 {
    let s = v
        .as_str()
        .unwrap_or_else(|| panic!("expected a decimal string, got {v}"));
    s.parse().unwrap_or_else(|e| panic!("bad number {s:?}: {e}"))
}

fn multi_index(v: &Value) -> MultiIndex {
    let mut e = [0u8; 3];
    for (slot, c) in e.iter_mut().zip(v.as_array().expect("multi-index")) {
        *slot = c.as_u64().expect("exponent") as u8;
    }
    MultiIndex(e)
}

fn kernels(data: &Value) -> impl Iterator<Item = (KernelKind, &Value)> {
    data["kernels"].as_array().expect("kernels").iter().map(|k| {
        let name = k["name"].as_str().expect("name");
        (name.parse::<KernelKind>().unwrap_or_else(|e| panic!("{name}: {e}")), k)
    })
}

fn dims(k: &Value) -> impl Iterator<Item = (usize, &Value)> {
    k["dims"]
        .as_array()
        .expect("dims")
        .iter()
        .map(|d| (d["d"].as_u64().expect("d") as usize, d))
}

#[test]
fn sympy_reference_covers_every_kernel() {
    let data = reference();
    let names: Vec<&str> = kernels(&data).map(|(kind, _)| kind.name()).collect();
    assert_eq!(names, KernelKind::names());
    for (kind, k) in kernels(&data) {
        let top = k["max_order"].as_u64().unwrap() as u32;
        assert_eq!(top, kind.smoothness().unwrap_or(4).min(4), "{kind}");
        assert_eq!(k["support_radius"].as_f64().unwrap(), kind.support_radius(), "{kind}");
        assert_eq!(dims(k).map(|(d, _)| d).collect::<Vec<_>>(), [1, 2, 3], "{kind}");
    }
}

#[test]
fn normalisations_match_sympy() {
    let data = reference();
    let mut checked = 0;
    for (kind, k) in kernels(&data) {
        let top = k["max_order"].as_u64().unwrap() as u32;
        for (dim, d) in dims(k) {
            let exact = num(&d["sigma"]);
            for order in 0..=top {
                let got = Kernel::new(kind, dim, order).unwrap().normalisation();
                let err = (got - exact).abs();
                assert!(
                    err <= C * f64::EPSILON * exact,
                    "{kind} d={dim} order {order}: sigma = {got:e}, exact {exact:e}, error {:.1} eps relative",
                    err / exact / f64::EPSILON
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 0);
}

#[test]
fn derivatives_match_sympy() {
    let data = reference();
    let mut failures = Vec::new();
    let (mut checked, mut worst, mut worst_at) = (0usize, 0.0f64, String::new());
    for (kind, k) in kernels(&data) {
        let top = k["max_order"].as_u64().unwrap() as u32;
        for (dim, d) in dims(k) {
            // One kernel per order, so each r is evaluated by a kernel built for exactly |r|,
            // and once more by the kernel built for the highest order.
            let by_order: Vec<Kernel> = (0..=top).map(|o| Kernel::new(kind, dim, o).unwrap()).collect();
            let rs: Vec<MultiIndex> = d["multi_indices"].as_array().unwrap().iter().map(multi_index).collect();
            for p in d["points"].as_array().unwrap() {
                let mut y = [0.0; 3];
                for (slot, v) in y.iter_mut().zip(p["y"].as_array().unwrap()) {
                    *slot = num(v);
                }
                let values = p["values"].as_array().unwrap();
                let scales = p["scales"].as_array().unwrap();
                assert_eq!(values.len(), rs.len());
                assert_eq!(scales.len(), rs.len());
                for ((&r, v), s) in rs.iter().zip(values).zip(scales) {
                    let (exact, scale) = (num(v), num(s));
                    let tol = C * f64::EPSILON * scale;
                    for kernel in [&by_order[r.degree() as usize], &by_order[top as usize]] {
                        let got = kernel.derivative(r, &y);
                        let err = (got - exact).abs();
                        let at = format!(
                            "{kind} d={dim} r={} y={:?} (q = {}), built for order {}: rust {got:e}, exact {exact:e}",
                            r.letters(),
                            &y[..dim],
                            p["q"].as_str().unwrap(),
                            kernel.order()
                        );
                        if err.is_nan() || err > tol {
                            failures.push(format!("{at}: error {err:e} > tol {tol:e} (S = {scale:e})"));
                        } else if scale > 0.0 && err / (f64::EPSILON * scale) > worst {
                            worst = err / (f64::EPSILON * scale);
                            worst_at = at;
                        }
                        checked += 1;
                    }
                }
            }
        }
    }
    println!("{checked} values checked; largest error {worst:.2} eps S (allowed {C}) at {worst_at}");
    assert!(
        failures.is_empty(),
        "{} of {checked} kernel values differ from SymPy beyond C eps S:\n{}",
        failures.len(),
        failures.iter().take(30).cloned().collect::<Vec<_>>().join("\n")
    );
}
