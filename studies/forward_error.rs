//! The constant `C` of docs/method.md §3, measured: how far ksph's `f64` solutions are from the exact
//! ones, in units of `ε κ₁(Â) max|f|`.
//!
//! 1. **The solve.** On random irregular neighbourhoods (interior, edge, corner; fixed and
//!    per-particle `h`; `h = 2^e` so that scaling is exact), the scaled system `Â`, `W` assembled in
//!    `f64` by `reference::assemble` is solved exactly (256-bit binary floats, b̂ = W f formed
//!    exactly) and compared with ksph's generated-path solution (`system::solve`) and its reference
//!    path: `C = max_α |ĉ_α − ĉ*_α| / (ε κ₁ max(‖ĉ*‖∞, max|f|))` for random fields `f ∈ [−1, 1]`
//!    (for arbitrary data `ĉ` may exceed `max|f|` by up to `κ₁`; the normwise bound of a
//!    backward-stable solve is `ε κ₁ ‖ĉ‖`).
//! 2. **The whole pipeline.** Polynomial fields of degree `k`, `h = 10^e` with `|e| ≤ 6`: ksph's
//!    derivatives (`system::solve`, generated path) against the exact derivatives of the
//!    polynomial (computed in high precision from its coefficients):
//!    `C = max_α |c_α − D^α p| h^{|α|} / (ε κ₁ max|f|)`, as the reproduction tests check with
//!    the bound `C ≤ n + 4M`.
//!
//! 3. **Refinement** (`-- --refine`): the same systems solved again with one step of iterative
//!    refinement (`SystemSpec::refine`, residual in `f64` with FMA or compensated), on both
//!    paths: the same `C` of 1. and 2., plus, on the reference path (whose `f64` system can be
//!    rebuilt here bit for bit: `Â` from `reference::assemble`, `b̂ = fl(W f)`), the error against
//!    the exact solution of *that* system and the backward errors
//!    `η = ‖b̂ − Âĉ‖∞ / (‖Â‖∞ ‖ĉ‖∞ + ‖b̂‖∞)` (normwise) and
//!    `ω = max_i |b̂ − Âĉ|_i / (|Â| |ĉ| + |b̂|)_i` (componentwise), residuals computed exactly.
//!
//! Run with `cargo run --release -p ksph-studies --example forward_error` (`-- --samples N` per row,
//! `-- --refine` for part 3).

#[path = "../tests/common/highprec.rs"]
mod highprec;
mod support;

use highprec::{Big, PREC, big};
use ksph::kernel::Kernel;
use ksph::multi_index::{self, MultiIndex};
use ksph::scene::SplitMix64;
use ksph::system::{self, Backend, SystemSpec, Workspace};
use ksph::testing::Polynomial;
use ksph::{KernelKind, Refinement, reference};
use nalgebra::{DMatrix, DVector};
use std::collections::BTreeMap;
use support::*;

const EPS: f64 = f64::EPSILON;

fn main() {
    let samples: usize = arg("--samples", 200);
    let refine = std::env::args().any(|a| a == "--refine");
    println!("# Forward error, in units of ε κ₁(Â)\n");
    println!(
        "`cargo run --release -p ksph-studies --example forward_error -- --samples {samples}`; {}; generated pairs {:?}.\n",
        machine(),
        ksph::generated::GENERATED_PAIRS
    );
    println!(
        "{samples} random neighbourhoods per row: n from M + 2 to 4M + 12 neighbours in the interior, at an edge \
         or in a corner, fixed or per-particle h. κ₁ is the exact condition number of the f64 matrix Â. \
         *Solve*: random f in [−1, 1], h = 2^e (|e| ≤ 20), against the exact solution ĉ* of the f64 system, \
         C = ‖ĉ − ĉ*‖∞ / (ε κ₁ max(‖ĉ*‖∞, max|f|)) (generated path; `ref max` is the reference nalgebra path). *Pipeline*: polynomials of degree k, \
         h = 10^e (|e| ≤ 6), against their exact derivatives, C = max_α |c_α − D^α p| h^|α| / (ε κ₁ max|f|) \
         as in docs/method.md §3. The tests allow C ≤ n + 4M (`bound min` is \
         its smallest value in the row).\n"
    );
    println!(
        "| d | k | kernel | κ₁ median | κ₁ max | solve C median | p95 | max | ref max | pipeline C median | p95 | max | bound min |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut overall: Vec<f64> = Vec::new();
    let mut overall_pipe: Vec<f64> = Vec::new();
    let mut pooled: Vec<(usize, u32, Row)> = Vec::new();
    for &(d, k) in ksph::generated::GENERATED_PAIRS {
        if k == 0 {
            continue;
        }
        let mut pair = Row {
            kappa: Vec::new(),
            solve: Vec::new(),
            reference: Vec::new(),
            pipeline: Vec::new(),
            bound: usize::MAX,
            refined: BTreeMap::new(),
        };
        for kind in kernels_for(k) {
            let row = measure(d, k, kind, samples, refine);
            for (key, v) in &row.refined {
                pair.refined.entry(key.clone()).or_default().extend_from_slice(v);
            }
            overall.extend_from_slice(&row.solve);
            overall_pipe.extend_from_slice(&row.pipeline);
            pair.kappa.extend_from_slice(&row.kappa);
            pair.solve.extend_from_slice(&row.solve);
            pair.reference.extend_from_slice(&row.reference);
            pair.pipeline.extend_from_slice(&row.pipeline);
            pair.bound = pair.bound.min(row.bound);
            let Row {
                mut kappa,
                mut solve,
                mut reference,
                mut pipeline,
                bound,
                ..
            } = row;
            println!(
                "| {d} | {k} | {kind} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                cell(quantile(&mut kappa, 0.5)),
                cell(quantile(&mut kappa, 1.0)),
                cell(quantile(&mut solve, 0.5)),
                cell(quantile(&mut solve, 0.95)),
                cell(quantile(&mut solve, 1.0)),
                cell(quantile(&mut reference, 1.0)),
                cell(quantile(&mut pipeline, 0.5)),
                cell(quantile(&mut pipeline, 0.95)),
                cell(quantile(&mut pipeline, 1.0)),
                bound
            );
        }
        pooled.push((d, k, pair));
    }
    if refine {
        print_refinement(&mut pooled);
    }
    println!("\n## Per (d, k), every kernel smooth enough pooled\n");
    println!("`median / 95th percentile / max`.\n");
    println!(
        "| d | k | systems | κ₁ median | κ₁ max | solve C | reference-path C max | pipeline C | bound min (n + 4M) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for (d, k, mut r) in pooled {
        println!(
            "| {d} | {k} | {} | {} | {} | {} | {} | {} | {} |",
            r.solve.len(),
            cell(quantile(&mut r.kappa, 0.5)),
            cell(quantile(&mut r.kappa, 1.0)),
            three(&mut r.solve),
            cell(quantile(&mut r.reference, 1.0)),
            three(&mut r.pipeline),
            r.bound
        );
    }
    println!(
        "\nOver all {} solve and {} pipeline systems: solve C median {}, 95th percentile {}, max {}; pipeline C median {}, \
         95th percentile {}, max {}.",
        overall.len(),
        overall_pipe.len(),
        cell(quantile(&mut overall, 0.5)),
        cell(quantile(&mut overall, 0.95)),
        cell(quantile(&mut overall, 1.0)),
        cell(quantile(&mut overall_pipe, 0.5)),
        cell(quantile(&mut overall_pipe, 0.95)),
        cell(quantile(&mut overall_pipe, 1.0))
    );
}

/// `median / 95th percentile / max`.
fn three(v: &mut [f64]) -> String {
    format!(
        "{} / {} / {}",
        cell(quantile(v, 0.5)),
        cell(quantile(v, 0.95)),
        cell(quantile(v, 1.0))
    )
}

/// The refinement tables: for each measure, without refinement, with the FMA residual and with
/// the compensated one, on the same systems.
fn print_refinement(pooled: &mut [(usize, u32, Row)]) {
    let tables: [(&str, &str, &str); 5] = [
        (
            "Solve C, generated path (against the exact solution of the reference f64 system, b̂ = W f exact)",
            "gen",
            "C",
        ),
        ("Solve C, reference path (same yardstick)", "ref", "C"),
        (
            "Reference path against the exact solution of the f64 system it formed (Â, fl(W f))",
            "formed",
            "C",
        ),
        ("Reference path, normwise backward error η / ε", "eta", "η/ε"),
        ("Reference path, componentwise backward error ω / ε", "omega", "ω/ε"),
    ];
    for (title, key, unit) in tables {
        println!("\n## Refinement: {title}\n");
        println!("`median / 95th percentile / max` of {unit}, the same systems in each column.\n");
        println!("| d | k | systems | none | FMA residual | compensated residual |");
        println!("|---|---|---|---|---|---|");
        for (d, k, r) in pooled.iter_mut() {
            let mut col = |how: &str| three(r.refined.entry(format!("{key} {how}")).or_default());
            let (a, b, c) = (col("none"), col("fma"), col("comp"));
            let n = r.refined[&format!("{key} none")].len();
            println!("| {d} | {k} | {n} | {a} | {b} | {c} |");
        }
    }
    println!(
        "\n## Refinement: pipeline C (polynomials of degree k, generated path, against their exact derivatives)\n"
    );
    println!("| d | k | systems | none | FMA residual | compensated residual |");
    println!("|---|---|---|---|---|---|");
    for (d, k, r) in pooled.iter_mut() {
        let n = r.pipeline.len();
        let a = three(&mut r.pipeline.clone());
        let mut col = |how: &str| three(r.refined.entry(format!("pipe {how}")).or_default());
        let (b, c) = (col("fma"), col("comp"));
        println!("| {d} | {k} | {n} | {a} | {b} | {c} |");
    }
}

struct Row {
    kappa: Vec<f64>,
    solve: Vec<f64>,
    reference: Vec<f64>,
    pipeline: Vec<f64>,
    bound: usize,
    /// Part 3, keyed `"<measure> <none|fma|comp>"`.
    refined: BTreeMap<String, Vec<f64>>,
}

impl Row {
    fn push(&mut self, key: &str, how: &str, v: f64) {
        self.refined.entry(format!("{key} {how}")).or_default().push(v);
    }
}

const HOWS: [(Refinement, &str); 3] = [
    (Refinement::None, "none"),
    (Refinement::Fma, "fma"),
    (Refinement::Compensated, "comp"),
];

/// `‖b − A c‖∞`-based backward errors of `c` for `A c = b`, the residual exact:
/// normwise `η` and componentwise `ω`, both in units of ε.
fn backward_errors(a: &DMatrix<f64>, b: &DVector<f64>, c: &[f64]) -> (f64, f64) {
    let ac = highprec::mat_vec(a, c);
    let m = a.nrows();
    let r: Vec<f64> = (0..m).map(|i| highprec::abs_diff(b[i], &ac[i])).collect();
    let cnorm = c.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    let anorm = (0..m)
        .map(|i| (0..m).map(|j| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let bnorm = b.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    let eta = r.iter().fold(0.0f64, |s, v| s.max(*v)) / (anorm * cnorm + bnorm);
    let omega = (0..m)
        .map(|i| r[i] / ((0..m).map(|j| a[(i, j)].abs() * c[j].abs()).sum::<f64>() + b[i].abs()))
        .fold(0.0, f64::max);
    (eta / EPS, omega / EPS)
}

/// Systems whose exact κ₁ exceeds this are skipped: their exact solution is not what `f64` can
/// be asked for (ksph flags them `ill_conditioned` at its default threshold anyway).
const KAPPA_MAX: f64 = 1e13;

fn measure(d: usize, k: u32, kind: KernelKind, samples: usize, refine: bool) -> Row {
    let kernel = Kernel::new(kind, d, k).unwrap();
    let m = multi_index::count(d, k);
    let alphas = multi_index::up_to(d, k);
    let mut rng = SplitMix64::new(0x5eed + 1000 * d as u64 + 10 * k as u64 + kind as u64);
    let mut row = Row {
        kappa: Vec::new(),
        solve: Vec::new(),
        reference: Vec::new(),
        pipeline: Vec::new(),
        bound: usize::MAX,
        refined: BTreeMap::new(),
    };
    let mut ws = Workspace::default();
    let mut spec = SystemSpec::new(kernel.clone(), k);
    spec.rcond_min = 0.0;
    let mut ref_spec = spec.clone();
    ref_spec.backend = Backend::Reference;
    let mut out = vec![0.0; m];
    for _ in 0..samples {
        let n = m + 2 + (rng.next_u64() % (3 * m as u64 + 10)) as usize;
        let region = random_region(&mut rng);
        let variable = rng.next_u64().is_multiple_of(2);

        // 1. The solve, h a power of two: y_j and the unscaling are exact.
        let h = 2f64.powi((rng.next_u64() % 41) as i32 - 20);
        let nb = random_spec(&mut rng, d, n, region, h, variable).build(kind.support_radius());
        let (a, w, _) = reference::assemble(&nb, &kernel, k);
        let kappa = highprec::condition(&a);
        if kappa.is_nan() || kappa >= KAPPA_MAX {
            continue;
        }
        let f: Vec<f64> = (0..n).map(|_| uniform(&mut rng, -1.0, 1.0)).collect();
        let fmax = f.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        let exact = highprec::solve(&a, &highprec::mat_vec(&w, &f)).expect("κ is finite");
        // For arbitrary data ĉ can be far larger than max|f| (up to κ₁ times): the normwise
        // bound of a backward-stable solve is ε κ₁ ‖ĉ‖, so measure against max(‖ĉ‖∞, max|f|).
        let cmax = exact.iter().map(|v| highprec::to_f64(v).abs()).fold(fmax, f64::max);
        let scale = nb.scale;
        let c_of = |out: &[f64]| -> f64 {
            alphas
                .iter()
                .enumerate()
                .map(|(i, al)| highprec::abs_diff(out[i] * scale.powi(al.degree() as i32), &exact[i]))
                .fold(0.0, f64::max)
                / (EPS * kappa * cmax)
        };
        let o = system::solve(&nb, &spec, &[&f], &mut ws, &mut out);
        assert!(o.status.is_ok(), "{o:?} with κ = {kappa:e}");
        row.solve.push(c_of(&out));
        let o = system::solve(&nb, &ref_spec, &[&f], &mut ws, &mut out);
        assert!(o.status.is_ok(), "{o:?}");
        row.reference.push(c_of(&out));
        row.kappa.push(kappa);
        if refine {
            // The reference path's own f64 system: Â as assembled, b̂ = fl(W f) (the field's
            // power-of-two scaling commutes with the rounding).
            let b = &w * DVector::from_column_slice(&f);
            let formed: Vec<Big> = b.iter().map(|&v| big(v, PREC)).collect();
            let exact_formed = highprec::solve(&a, &formed).expect("κ is finite");
            let cmax_formed = exact_formed
                .iter()
                .map(|v| highprec::to_f64(v).abs())
                .fold(fmax, f64::max);
            let scaled = |out: &[f64]| -> Vec<f64> {
                alphas
                    .iter()
                    .enumerate()
                    .map(|(i, al)| out[i] * scale.powi(al.degree() as i32))
                    .collect()
            };
            for (how, name) in HOWS {
                let mut s = spec.clone();
                s.refine = how;
                let o = system::solve(&nb, &s, &[&f], &mut ws, &mut out);
                assert!(o.status.is_ok(), "{o:?}");
                row.push("gen", name, c_of(&out));
                s.backend = Backend::Reference;
                let o = system::solve(&nb, &s, &[&f], &mut ws, &mut out);
                assert!(o.status.is_ok(), "{o:?}");
                row.push("ref", name, c_of(&out));
                let c = scaled(&out);
                let err = c
                    .iter()
                    .zip(&exact_formed)
                    .map(|(&v, e)| highprec::abs_diff(v, e))
                    .fold(0.0, f64::max);
                row.push("formed", name, err / (EPS * kappa * cmax_formed));
                let (eta, omega) = backward_errors(&a, &b, &c);
                row.push("eta", name, eta);
                row.push("omega", name, omega);
            }
        }

        // 2. The pipeline on a polynomial, h = 10^e.
        let h = 10f64.powf(uniform(&mut rng, -6.0, 6.0));
        let nb = random_spec(&mut rng, d, n, region, h, variable).build(kind.support_radius());
        let (a, _, _) = reference::assemble(&nb, &kernel, k);
        let kappa = highprec::condition(&a);
        if kappa.is_nan() || kappa >= KAPPA_MAX {
            continue;
        }
        let poly = random_polynomial(&mut rng, d, k);
        let f: Vec<f64> = nb.offset.iter().map(|o| poly.at_offset(o, nb.scale)).collect();
        let fmax = f.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        // docs/method.md §3's C of a solution: the worst scaled error against the exact derivatives.
        let pipeline_c = |out: &[f64]| -> f64 {
            let mut worst = 0.0f64;
            for (i, &al) in alphas.iter().enumerate() {
                let mut got = out[i];
                for _ in 0..al.degree() {
                    got *= nb.scale;
                }
                worst = worst.max(highprec::abs_diff(got, &scaled_derivative(&poly, al)));
            }
            worst / (EPS * kappa * fmax)
        };
        let o = system::solve(&nb, &spec, &[&f], &mut ws, &mut out);
        assert!(o.status.is_ok(), "{o:?}");
        row.pipeline.push(pipeline_c(&out));
        if refine {
            for (how, name) in &HOWS[1..] {
                let mut s = spec.clone();
                s.refine = *how;
                let o = system::solve(&nb, &s, &[&f], &mut ws, &mut out);
                assert!(o.status.is_ok(), "{o:?}");
                row.push("pipe", name, pipeline_c(&out));
            }
        }
        row.bound = row.bound.min(nb.len() + 4 * m);
    }
    row
}

/// `H^{|α|} D^α p` at the target in high precision: `Σ_{β ≥ α} a_β β!/(β − α)! (−s)^{β − α}`.
fn scaled_derivative(p: &Polynomial, alpha: MultiIndex) -> Big {
    let mut sum = big(0.0, PREC);
    for &(b, a) in &p.terms {
        if !b.dominates(alpha) {
            continue;
        }
        let rest = minus(b, alpha);
        // β!/(β − α)! is an integer, so the f64 division is exact.
        let mut t = &big(a, PREC) * &big(b.factorial() / rest.factorial(), PREC);
        for axis in 0..3 {
            for _ in 0..rest.0[axis] {
                t = &t * &big(-p.shift[axis], PREC);
            }
        }
        sum = &sum + &t;
    }
    sum
}
