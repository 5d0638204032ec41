//! The generated path against the reference path, **in an optimised build**: every generated
//! (d, k) pair, Halton particles, a Gaussian kernel, several hundred targets each; `rcond` and
//! every derivative must agree within the bounds of `tests/agreement.rs`.
//!
//! Why a study and not only that test: the tests run unoptimised, and a miscompilation shows only
//! with optimisation. One did: rustc 1.95 (its LLVM) miscompiled the `f64::max` reduction of
//! `‖Â‖₁` inlined into the AVX-512 code, so that `rcond` was up to 8 % high at some targets (2-D,
//! k = 3, 2 of 401 targets on this scene) in release builds only (`src/solve/fast.rs`, `norm1`).
//! `.ci/run` runs this after its release build, so a bug of that kind fails CI.
//!
//! ```sh
//! cargo run --release -p ksph-studies --example release_agreement
//! # every instruction-set level this processor has, one run each (what .ci/run does):
//! for l in $(target/release/examples/release_agreement --available); do
//!   KSPH_ISA=$l target/release/examples/release_agreement
//! done
//! ```
//!
//! It prints the level it ran at (`ksph::isa::active`); with `KSPH_ISA` set to a level the
//! processor has, a run at any other level is a failure, so a loop over `--available` checks
//! each level's generated code.
//!
//! Bounds (tests/agreement.rs): `|r₁/r₂ − 1| ≤ max(10⁻⁶, 100 ε κ)` for `rcond`, and per scaled
//! derivative `|c₁ − c₂| H^{|α|} ≤ 2 (n + 4M) ε κ (max|f| + max_α |c_α| H^{|α|})`, with `κ` the
//! reference's `1/rcond`, `n` the neighbours, `M` the unknowns. The Gaussian kernel keeps the
//! effect of the paths' different roundings of the kernel's argument inside that bound
//! (`|q W'(q)/W(q)| = 2q² ≤ 18` below its cut); a target whose two neighbour counts differ (a
//! particle on the cut, rounded to either side) is left out and counted.

use ksph::scene::{Layout, TestFunction, layout};
use ksph::system::Backend;
use ksph::{Approximator, Config, KernelKind, ParticleSet, Smoothing};

const EPS: f64 = f64::EPSILON;

/// The worst ratio of a difference to its bound over one pair's targets.
struct Pair {
    d: usize,
    k: u32,
    compared: usize,
    skipped: usize,
    rcond: f64,
    values: f64,
}

fn pair(d: usize, k: u32) -> Pair {
    let n = [0, 400, 1600, 3000][d];
    let (pts, dx) = layout(Layout::Halton, d, n, 0);
    let coords: Vec<f64> = pts.iter().flat_map(|p| p[..d].to_vec()).collect();
    let set = ParticleSet::new(d, &coords)
        .unwrap()
        .with_volumes(vec![dx.powi(d as i32); pts.len()])
        .unwrap();
    let f: Vec<f64> = pts.iter().map(|p| TestFunction::Franke.value(p, d)).collect();
    let fmax = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // Enough neighbours for every order, the targets inside and slightly outside the box.
    let h = (1.3 + 0.25 * k as f64) * dx;
    let (tpts, _) = layout(Layout::Halton, d, 500, 0);
    let targets: Vec<f64> = tpts
        .iter()
        .skip(7)
        .flat_map(|p| p[..d].iter().map(|x| 1.1 * x - 0.05).collect::<Vec<_>>())
        .collect();
    let run = |backend| {
        let config = Config::new(KernelKind::Gaussian, k, Smoothing::Fixed(h))
            .backend(backend)
            .rcond_min(1e-12);
        let approx = Approximator::new(&set, config).unwrap();
        let eval = approx.evaluate(&targets, &[&f]).unwrap();
        (eval, approx.derivatives())
    };
    let ((fast, alphas), (slow, _)) = (run(Backend::Auto), run(Backend::Reference));
    let m = alphas.len();
    let mut out = Pair {
        d,
        k,
        compared: 0,
        skipped: 0,
        rcond: 0.0,
        values: 0.0,
    };
    for t in 0..fast.len() {
        if !(fast.status(t).is_ok() && slow.status(t).is_ok()) {
            continue;
        }
        if fast.neighbour_count(t) != slow.neighbour_count(t) {
            out.skipped += 1;
            continue;
        }
        out.compared += 1;
        let (r1, r2) = (fast.rcond(t).unwrap(), slow.rcond(t).unwrap());
        let kappa = 1.0 / r2;
        out.rcond = out.rcond.max((r1 / r2 - 1.0).abs() / 1e-6f64.max(100.0 * EPS * kappa));
        let scale = slow.scale(t);
        let scaled = |e: &ksph::Evaluation, i: usize| e.get(t, 0, i).unwrap() * scale.powi(alphas[i].degree() as i32);
        let cmax = (0..m).map(|i| scaled(&slow, i).abs()).fold(0.0, f64::max);
        let bound = 2.0 * (slow.neighbour_count(t) + 4 * m) as f64 * EPS * kappa * (fmax + cmax);
        for i in 0..m {
            out.values = out.values.max((scaled(&fast, i) - scaled(&slow, i)).abs() / bound);
        }
    }
    out
}

fn main() {
    if std::env::args().nth(1).as_deref() == Some("--available") {
        for level in ksph::isa::available() {
            println!("{level}");
        }
        return;
    }
    let level = ksph::isa::active();
    println!(
        "instruction set: {level} (available: {})",
        ksph::isa::available().join(", ")
    );
    if let Ok(want) = std::env::var("KSPH_ISA")
        && ksph::isa::available().contains(&want.as_str())
        && want != level
    {
        eprintln!("release_agreement: KSPH_ISA={want} but the generated code ran at {level}");
        std::process::exit(1);
    }
    let mut failed = false;
    println!("generated against reference, optimised build: worst difference / bound per (d, k)");
    for &(d, k) in ksph::generated::GENERATED_PAIRS {
        let p = pair(d, k);
        let ok = p.rcond <= 1.0 && p.values <= 1.0 && p.compared > p.skipped;
        failed |= !ok;
        println!(
            "d={} k={}: {} targets compared ({} left out: a neighbour on the cut); rcond {:.2e}, derivatives {:.2e}: {}",
            p.d,
            p.k,
            p.compared,
            p.skipped,
            p.rcond,
            p.values,
            if ok { "ok" } else { "DISAGREE" }
        );
    }
    if failed {
        eprintln!("release_agreement: the optimised generated path ({level}) disagrees with the reference path");
        std::process::exit(1);
    }
}
