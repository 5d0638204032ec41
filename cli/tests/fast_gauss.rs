//! `--fast-gauss` (issue 15): `ksph approx` on the fast Gauss transform against the direct run
//! on the same uncut kernel, within the difference the transform's moment errors can make; every
//! refusal, before any work, naming its flag; and `ksph tradeoff --fast-gauss`, whose rows are
//! recomputed from the library, written to JSON, CSV and the figure, and recommended by `--want`.

use crate::common::fast_gauss_bound::{inverse_norm, moment_sensitivity};
use crate::common::{EPS, c_reproduction, condition};
use crate::util::*;
use ksph::fast_gauss::Plan;
use ksph::kernel::{Kernel, KernelKind};
use ksph::multi_index::{self, MultiIndex};
use ksph::scene::{self, Layout, TestFunction};
use ksph::{Approximator, Backend, Config, ParticleSet, Smoothing};
use serde_json::Value;

// ---------------------------------------------------------------------------------------------
// Helpers

/// `ksph tradeoff ARGS --out DIR/NAME`, which must exit with `code`.
fn tradeoff(dir: &Dir, name: &str, args: &[&str], code: i32) -> (String, Run) {
    let out = dir.path(name);
    let mut all = vec!["tradeoff"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--out", &out]);
    let run = ksph(&all);
    assert_eq!(run.code, Some(code), "ksph {all:?}:\n{}\n{}", run.stdout, run.stderr);
    (std::fs::read_to_string(&out).unwrap(), run)
}

fn json(text: &str) -> Value {
    serde_json::from_str(text).expect("the output is JSON")
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("{v} is not a number"))
}

fn measurements(report: &Value) -> &Vec<Value> {
    report["measurements"].as_array().expect("measurements")
}

fn is_fast(m: &Value) -> bool {
    m["backend"] == "fast-gauss"
}

// ---------------------------------------------------------------------------------------------
// ksph approx --fast-gauss

/// A jittered 12 × 12 layout in the unit square, volumes Δx², Franke's function + 2.
fn scene_2d(dir: &Dir) -> (String, Vec<[f64; 3]>, Vec<f64>, Vec<f64>, f64) {
    let (pts, dx) = scene::layout(Layout::Jittered, 2, 144, 7);
    let vol = vec![dx * dx; pts.len()];
    let f: Vec<f64> = pts.iter().map(|p| TestFunction::Franke.value(p, 2) + 2.0).collect();
    let rows: Vec<Vec<f64>> = pts.iter().zip(&f).map(|(p, &v)| vec![p[0], p[1], dx * dx, v]).collect();
    let path = dir.write("p.csv", csv_text(&["x", "y", "vol", "f"], &rows));
    (path, pts, vol, f, dx)
}

/// Both runs solve the same scaled system `Â ĉ = b̂` (docs/method.md §3–§4), the transform from
/// moments each within `tol · Σ|weights|` of the direct sums: `tol Σ_j |q_j|` for those of `Â`
/// (`q_j = σ ΔΩ_j / h^d`) and `tol Σ_j |q_j f_j|` for those of `b̂`. That moves `Â` by `E` with
/// `‖E‖∞ ≤ s_A tol Σ|q|` and `b̂` by `e` with `‖e‖∞ ≤ s_b tol Σ|q f|` ([`moment_sensitivity`]),
/// so while `‖Â⁻¹‖∞ ‖E‖∞ ≤ ½` the scaled derivatives differ by at most
/// `2 ‖Â⁻¹‖∞ (‖e‖∞ + ‖E‖∞ ‖ĉ‖∞)`, plus each path's rounding `(n + 4M) ε κ₁ (max|f| + ‖ĉ‖∞)`.
/// The bound is computed per target from the direct neighbourhood (every particle within the
/// uncut kernel's 6.5 h, where its weight is below 1e-18). The transform must have run: some cell
/// differs from the direct run's, and the plan's note replaces the reference-path note.
#[test]
fn approx_agrees_with_the_direct_run_within_the_propagated_moment_errors() {
    let dir = Dir::new("fg-approx");
    let (p, pts, vol, f, dx) = scene_2d(&dir);
    let (dim, k) = (2usize, 2u32);
    let h = 1.5 * dx;
    let hs = fmt(h);
    let base = [
        "--particles",
        &p,
        "--kernel",
        "gaussian-uncut",
        "--order",
        "2",
        "--h",
        &hs,
    ];
    let (direct, _) = approx_ok(&base);
    let kernel = Kernel::new(KernelKind::GaussianUncut, dim, k).unwrap();
    let sigma = kernel.normalisation();
    let q: Vec<f64> = vol.iter().map(|v| sigma * v / h.powi(dim as i32)).collect();
    let mass: f64 = q.iter().sum();
    let field_mass: f64 = q.iter().zip(&f).map(|(q, f)| q * f.abs()).sum();
    let f_max = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let (s_a, s_b) = moment_sensitivity(dim, k);
    let alphas = multi_index::up_to(dim, k);
    let names: Vec<String> = alphas.iter().map(|a| a.column_name("f")).collect();
    let m = alphas.len();
    let radius = KernelKind::GaussianUncut.support_radius() * h;
    // Per target: ‖Â⁻¹‖∞, κ₁ and the neighbour count do not depend on the tolerance.
    let systems: Vec<(f64, f64, usize)> = pts
        .iter()
        .map(|x| {
            let nb = brute_neighbourhood(&pts, &vol, dim, x, radius, h);
            let (a, _, _) = ksph::reference::assemble(&nb, &kernel, k);
            (inverse_norm(&a), condition(&nb, &kernel, k), nb.len())
        })
        .collect();
    for tol in [1e-6, 1e-10] {
        let tols = format!("{tol:e}");
        let mut args = vec!["approx"];
        args.extend_from_slice(&base);
        args.extend_from_slice(&["--fast-gauss", &tols]);
        let run = Ksph::new(&args).keep_reference_note().run();
        assert_eq!(run.code, Some(0), "{}", run.stderr);
        assert!(reference_note(&run.stderr).is_none(), "{}", run.stderr);
        let plan = Plan::new(tol, dim, 2 * k).unwrap();
        let note = format!(
            "ksph: note: fast Gauss transform at tolerance {tols} (moments of degree ≤ 4 for order 2): clusters of \
             radius ≤ {:.2} h, Taylor expansions truncated below degree {},",
            plan.cluster_radius,
            plan.max_order()
        );
        assert!(run.stderr.contains(&note), "{note:?} missing from:\n{}", run.stderr);
        let fast = Table::parse(&run.stdout);
        assert_eq!(fast.header, direct.header);
        assert_eq!(fast.rows.len(), pts.len());
        let mut differs = 0;
        let mut worst = 0.0f64;
        let mut widest = 0.0f64;
        for (t, &(inv, kappa, n)) in systems.iter().enumerate() {
            assert_eq!(direct.status(t), "ok", "direct target {t}");
            assert_eq!(fast.status(t), "ok", "fast target {t}");
            let scaled = |table: &Table, i: usize| table.num(t, &names[i]) * h.powi(alphas[i].degree() as i32);
            let c_max = (0..m).map(|i| scaled(&direct, i).abs()).fold(0.0, f64::max);
            let e_a = s_a * tol * mass;
            let e_b = s_b * tol * field_mass;
            assert!(
                inv * e_a <= 0.5,
                "target {t}: the perturbation bound needs ‖Â⁻¹‖ ‖E‖ ≤ ½"
            );
            let allowed = 2.0 * inv * (e_b + e_a * c_max) + 2.0 * c_reproduction(n, m) * EPS * kappa * (f_max + c_max);
            widest = widest.max(allowed / c_max);
            for (i, name) in names.iter().enumerate() {
                let diff = (scaled(&fast, i) - scaled(&direct, i)).abs();
                differs += usize::from(diff > 0.0);
                worst = worst.max(diff / allowed);
                assert!(
                    diff <= allowed,
                    "tol {tol:e}, target {t}, {name}: fast {} direct {}: difference {diff:e} > {allowed:e}",
                    fast.cell(t, name),
                    direct.cell(t, name)
                );
            }
        }
        assert!(
            differs > 0,
            "tol {tol:e}: the same numbers as the direct run: was the transform used?"
        );
        // The bound is not vacuous: at the tighter tolerance it allows far less than the values.
        if tol < 1e-8 {
            assert!(widest < 1e-3, "tol {tol:e}: the bound allows {widest:e} of ‖ĉ‖");
        }
        println!("fast-gauss approx tol {tol:e}: worst difference / bound {worst:.2e}, bound / ‖ĉ‖ ≤ {widest:.1e}");
    }
}

/// Every refusal is one line naming the flag, exit 2, no output written. Those that need no
/// file are made with a particle file that does not exist: the message is the flag's, so
/// nothing was read.
#[test]
fn approx_refusals_name_their_flag_before_any_work() {
    let dir = Dir::new("fg-refusals");
    let missing = dir.path("no-such-file.csv");
    let out = dir.path("out.csv");
    // The request that runs (with a file), then what spoils it.
    let run_with = |kernel: &str, order: &str, h: Option<&str>, extra: &[&str]| {
        let mut args = vec!["approx", "--particles", &missing, "--kernel", kernel, "--order", order];
        if let Some(h) = h {
            args.extend_from_slice(&["--h", h]);
        }
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--out", &out]);
        let run = ksph(&args);
        assert!(!std::path::Path::new(&out).exists(), "{args:?} wrote an output");
        run
    };
    let ok = |extra: &[&str]| run_with("gaussian-uncut", "2", Some("0.1"), extra);
    let cases: Vec<(Run, Vec<&str>)> = vec![
        (
            ok(&["--fast-gauss", "2"]),
            vec!["--fast-gauss: the fast Gauss transform's tolerance must be in (0, 1), got 2"],
        ),
        (ok(&["--fast-gauss", "0"]), vec!["--fast-gauss:", "(0, 1), got 0"]),
        (ok(&["--fast-gauss", "1"]), vec!["--fast-gauss:", "(0, 1), got 1"]),
        (
            ok(&["--fast-gauss", "-1e-8"]),
            vec!["--fast-gauss:", "(0, 1), got -0.00000001"],
        ),
        (ok(&["--fast-gauss", "nan"]), vec!["--fast-gauss:", "(0, 1), got NaN"]),
        (
            run_with("gaussian", "2", Some("0.1"), &["--fast-gauss", "1e-8"]),
            vec![
                "--kernel gaussian --fast-gauss 1e-8",
                "not gaussian",
                "cut at 3h",
                "use --kernel gaussian-uncut",
            ],
        ),
        (
            run_with("wendland-c4", "2", Some("0.1"), &["--fast-gauss", "1e-8"]),
            vec!["--kernel wendland-c4", "not wendland-c4", "use --kernel gaussian-uncut"],
        ),
        (
            run_with("gaussian-uncut", "5", Some("0.1"), &["--fast-gauss", "1e-8"]),
            vec!["--order 5 --fast-gauss 1e-8", "cannot serve order 5", "up to 4"],
        ),
        (
            run_with(
                "gaussian-uncut",
                "2",
                None,
                &["--neighbors", "20", "--fast-gauss", "1e-8"],
            ),
            vec![
                "--neighbors 20 --fast-gauss 1e-8",
                "adaptive or per-particle smoothing",
                "give one --h H",
            ],
        ),
        (
            run_with("gaussian-uncut", "2", None, &["--fast-gauss", "1e-8"]),
            vec![
                "--fast-gauss 1e-8 with the per-particle h column",
                "adaptive or per-particle smoothing lengths",
                "give one --h H",
            ],
        ),
        (
            ok(&["--fast-gauss", "1e-8", "--plain"]),
            vec!["--plain --fast-gauss 1e-8", "plain SPH"],
        ),
        (
            ok(&["--fast-gauss", "1e-8", "--periodic", "--box", "0,0:1,1"]),
            vec!["--periodic --box 0,0:1,1 --fast-gauss 1e-8", "periodic boxes"],
        ),
        (
            ok(&["--fast-gauss", "1e-8", "--periodic", "x", "--box", "0,0:1,1"]),
            vec!["--periodic x --box 0,0:1,1 --fast-gauss 1e-8", "periodic boxes"],
        ),
        (
            ok(&["--fast-gauss", "1e-8", "--lambda"]),
            vec!["--lambda --fast-gauss 1e-8", "amplification indicator"],
        ),
        (
            ok(&["--fast-gauss", "1e-8", "--lambda-max", "100"]),
            vec!["--lambda-max 100 --fast-gauss 1e-8", "amplification indicator"],
        ),
        (
            ok(&["--fast-gauss", "1e-8", "--refine"]),
            vec!["--refine system --fast-gauss 1e-8", "iterative refinement"],
        ),
        (
            ok(&["--fast-gauss", "1e-8", "--refine", "data"]),
            vec!["--refine data --fast-gauss 1e-8", "iterative refinement"],
        ),
        (
            ok(&["--fast-gauss", "1e-8", "--fallback", "lower-order"]),
            vec!["--fallback lower-order --fast-gauss 1e-8", "lower-order fallback"],
        ),
        (
            ok(&["--fast-gauss", "1e-8", "--support", "adaptive"]),
            vec!["--support adaptive --fast-gauss 1e-8", "adaptive support"],
        ),
        // The tolerance is checked first, whatever else is wrong.
        (
            run_with("wendland-c4", "2", None, &["--neighbors", "9", "--fast-gauss", "7"]),
            vec!["--fast-gauss:", "got 7"],
        ),
    ];
    for (run, needles) in &cases {
        assert_rejected(run, needles);
    }
    // What the transform accepts reaches the file: the same request without a spoiler.
    let run = ok(&["--fast-gauss", "1e-8", "--fallback", "none", "--support", "fixed"]);
    assert_rejected(&run, &["no-such-file.csv"]);
    // A value that is not a number is clap's usage error.
    let run = ok(&["--fast-gauss", "tight"]);
    assert_eq!(run.code, Some(2), "{}", run.stderr);
    assert!(run.stderr.contains("--fast-gauss"), "{}", run.stderr);
}

/// The expansion's rounding floor depends on the dimension: a 3-D file at an order and tolerance
/// whose plan the library refuses is refused with the order, the tolerance and the dimension,
/// and the same order in 1-D runs.
#[test]
fn approx_refuses_an_order_the_plan_cannot_serve_in_that_dimension() {
    let dir = Dir::new("fg-plan");
    // Order and tolerance chosen from the library's plans, not assumed: refused in 3-D, served in 1-D.
    let (order, tol) = [(4u32, 1e-12), (3, 1e-12), (4, 1e-10), (2, 1e-12)]
        .into_iter()
        .find(|&(k, t)| Plan::new(t, 3, 2 * k).is_err() && Plan::new(t, 1, 2 * k).is_ok())
        .expect("an order the 3-D plan refuses and the 1-D plan serves");
    let why = Plan::new(tol, 3, 2 * order).unwrap_err();
    let n: usize = 4;
    let mut rows = Vec::new();
    for i in 0..n * n * n {
        let c = |a: usize| ((i / n.pow(a as u32)) % n) as f64 / n as f64 + 0.125;
        rows.push(vec![c(0), c(1), c(2), 1.0 / 64.0, 1.0]);
    }
    let p3 = dir.write("p3.csv", csv_text(&["x", "y", "z", "vol", "f"], &rows));
    let (orders, tols) = (order.to_string(), format!("{tol:e}"));
    let run = ksph(&[
        "approx",
        "--particles",
        &p3,
        "--kernel",
        "gaussian-uncut",
        "--order",
        &orders,
        "--h",
        "0.3",
        "--fast-gauss",
        &tols,
    ]);
    assert_rejected(
        &run,
        &[
            &format!("--order {order} --fast-gauss {tols} (3-D)"),
            &format!("cannot serve order {order} at tolerance {tols}"),
            &why,
        ],
    );
    let rows1: Vec<Vec<f64>> = (0..40).map(|i| vec![(i as f64 + 0.5) / 40.0, 0.025, 1.0]).collect();
    let p1 = dir.write("p1.csv", csv_text(&["x", "vol", "f"], &rows1));
    let (t, _) = approx_ok(&[
        "--particles",
        &p1,
        "--kernel",
        "gaussian-uncut",
        "--order",
        &orders,
        "--h",
        "0.04",
        "--fast-gauss",
        &tols,
    ]);
    assert_eq!(t.rows.len(), 40);
}

/// A snapshot whose header says its box is periodic is wrapped without a flag: the transform
/// refuses it naming the header and --no-periodic, which runs.
#[cfg(feature = "hdf5")]
#[test]
fn approx_refuses_a_periodic_snapshot_box_and_runs_with_no_periodic() {
    let dir = Dir::new("fg-swift");
    let snap = dir.path("snap.hdf5");
    let mut s = crate::snapshots::Swift::new(2, 100);
    s.periodic = true;
    s.write(&snap);
    let args = [
        "approx",
        "--particles",
        &snap,
        "--fields",
        "InternalEnergies",
        "--kernel",
        "gaussian-uncut",
        "--order",
        "1",
        "--h",
        "0.15",
        "--fast-gauss",
        "1e-6",
    ];
    let run = ksph(&args);
    assert_rejected(
        &run,
        &[
            "--fast-gauss 1e-6 with the header's periodic box",
            "--no-periodic",
            "periodic boxes",
        ],
    );
    let mut open = args.to_vec();
    open.push("--no-periodic");
    let run = ksph(&open);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
}

// ---------------------------------------------------------------------------------------------
// ksph tradeoff --fast-gauss

/// RMS and max over a list.
fn stats(v: &[f64]) -> (f64, f64, usize) {
    let rms = (v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64).sqrt();
    (rms, v.iter().copied().fold(0.0, f64::max), v.len())
}

/// The errors of one measurement recomputed from the library: the scene, the h the docs give
/// (`S Δx / R`, gaussian-uncut taking gaussian's R = 3), an evaluation on the row's backend, the
/// boundary band `dist < R h`.
fn recompute(m: &Value, dim: usize, support_over_dx: f64) {
    let n = m["n"].as_u64().unwrap() as usize;
    let kernel: KernelKind = m["kernel"].as_str().unwrap().parse().unwrap();
    let order = m["order"].as_u64().unwrap() as u32;
    let (pts, dx) = scene::layout(Layout::Halton, dim, n, 0);
    let r = if kernel == KernelKind::GaussianUncut {
        KernelKind::Gaussian.support_radius()
    } else {
        kernel.support_radius()
    };
    let h = support_over_dx * dx / r;
    assert!(
        (num(&m["h"]) - h).abs() <= 1e-12 * h,
        "{}: h {} against {h}",
        m["label"],
        m["h"]
    );
    let coords: Vec<f64> = pts.iter().flat_map(|p| p[..dim].to_vec()).collect();
    let particles = ParticleSet::new(dim, &coords)
        .unwrap()
        .with_volumes(vec![1.0 / n as f64; n])
        .unwrap();
    let f: Vec<f64> = pts.iter().map(|p| TestFunction::Franke.value(p, dim)).collect();
    let mut config = Config::new(kernel, order, Smoothing::Fixed(h));
    if m["method"] == "plain" {
        config = config.method(ksph::Method::PlainSph);
    }
    let fast = is_fast(m);
    if fast {
        let tolerance = num(&m["fast_gauss_tolerance"]);
        config = config.backend(Backend::FastGauss { tolerance });
    }
    let eval = Approximator::new(&particles, config)
        .unwrap()
        .evaluate(&coords, &[&f])
        .unwrap();
    let mut errs: [Vec<f64>; 3] = Default::default();
    let mut counts = [0usize; 3];
    for (t, p) in pts.iter().enumerate() {
        let dist = p[..dim].iter().map(|&c| c.min(1.0 - c)).fold(f64::INFINITY, f64::min);
        let region = usize::from(dist < r * h);
        counts[region] += 1;
        counts[2] += 1;
        if eval.status(t).is_ok() {
            let e = eval.derivative(t, 0, MultiIndex::ZERO).unwrap() - TestFunction::Franke.value(p, dim);
            errs[region].push(e.abs());
            errs[2].push(e.abs());
        }
    }
    for (i, region) in ["interior", "boundary", "all"].iter().enumerate() {
        let label = format!("{} N={n} {region}", m["label"]);
        assert_eq!(
            m["targets"][region].as_u64().unwrap() as usize,
            counts[i],
            "{label}: targets"
        );
        let s = &m["errors"][region]["f"];
        if errs[i].is_empty() {
            assert!(s.is_null(), "{label}: {s}");
            continue;
        }
        let (rms, max, count) = stats(&errs[i]);
        assert_eq!(s["count"].as_u64().unwrap() as usize, count, "{label}: count");
        // The fast rows are the same evaluation as here; the direct rows apply stencils, the same
        // numbers up to rounding.
        let rel = if fast { 1e-12 } else { 1e-7 };
        for (got, want, what) in [(num(&s["rms"]), rms, "rms"), (num(&s["max"]), max, "max")] {
            assert!(
                (got - want).abs() <= rel * want + 1e-15,
                "{label} f {what}: {got:e} against {want:e}"
            );
        }
    }
}

/// `--fast-gauss 1e-6,1e-10` beside `--kernels gaussian-uncut` (the direct path on the same
/// kernel): the rows, their JSON fields, their errors recomputed from the library, the table's
/// dashes and the figure's series.
#[test]
fn tradeoff_rows_json_and_figure() {
    let dir = Dir::new("fg-tradeoff");
    let svg = dir.path("t.svg");
    let args = [
        "--n",
        "64,144",
        "--kernels",
        "gaussian-uncut",
        "--max-order",
        "2",
        "--fast-gauss",
        "1e-6,1e-10,1e-6",
        "--plot",
        &svg,
    ];
    let (text, run) = tradeoff(&dir, "t.json", &args, 0);
    let report = json(&text);
    assert_eq!(report["scene"]["fast_gauss"], serde_json::json!([1e-6, 1e-10]));
    // gaussian-uncut is sized with gaussian's R = 3, the fast rows share its h.
    assert_eq!(
        num(&report["scene"]["smoothing"]["h_over_dx"]["gaussian-uncut"]),
        4.0 / 3.0
    );
    let ms = measurements(&report);
    let mut want = vec!["gaussian-uncut plain".to_string()];
    want.extend((0..=2).map(|k| format!("gaussian-uncut k={k}")));
    for tol in ["1e-6", "1e-10"] {
        want.extend((0..=2).map(|k| format!("gaussian-uncut fast-gauss {tol} k={k}")));
    }
    for n in [64, 144] {
        let labels: Vec<&str> = ms
            .iter()
            .filter(|m| m["n"] == n)
            .map(|m| m["label"].as_str().unwrap())
            .collect();
        assert_eq!(labels, want, "N = {n}");
    }
    for m in ms {
        let label = m["label"].as_str().unwrap();
        let t = &m["time_us_per_target"];
        if label.contains("fast-gauss") {
            assert!(is_fast(m), "{label}");
            assert_eq!(m["method"], "corrected", "{label}");
            let tol = if label.contains("1e-10") { 1e-10 } else { 1e-6 };
            assert_eq!(num(&m["fast_gauss_tolerance"]), tol, "{label}");
            assert!(t["search"].is_null() && t["apply"].is_null(), "{label}: {t}");
            assert!(
                num(&t["assembly"]) > 0.0 && num(&t["assembly"]) == num(&t["total"]),
                "{label}: {t}"
            );
            assert!(
                m["lambda"]["median"].is_null() && m["lambda"]["max"].is_null(),
                "{label}"
            );
            let counted: u64 = m["statuses"]
                .as_object()
                .unwrap()
                .values()
                .map(|v| v.as_u64().unwrap())
                .sum();
            assert_eq!(
                counted,
                m["n"].as_u64().unwrap(),
                "{label}: every target's status counted"
            );
        } else {
            assert_eq!(m["backend"], "direct", "{label}");
            assert!(m["fast_gauss_tolerance"].is_null(), "{label}");
            assert!(num(&t["search"]) > 0.0 && num(&t["apply"]) > 0.0, "{label}: {t}");
        }
        recompute(m, 2, 4.0);
    }
    // The rates carry the backend too.
    let rates = report["rates"].as_array().unwrap();
    assert!(rates.iter().any(|r| r["backend"] == "fast-gauss"
        && r["fast_gauss_tolerance"] == 1e-10
        && r["label"] == "gaussian-uncut fast-gauss 1e-10 k=2"));
    // The table: search and apply are dashes on the fast rows, numbers on the direct ones.
    let row = |label: &str| {
        let line = run
            .stdout
            .lines()
            .find(|l| l.starts_with(label) && l[label.len()..].starts_with("  "))
            .unwrap_or_else(|| panic!("no row {label:?} in:\n{}", run.stdout));
        line[label.len()..]
            .split_whitespace()
            .map(String::from)
            .collect::<Vec<_>>()
    };
    // Columns after the label: h, nbrs, search, assembly, apply, total, failed, Λ̂ med, Λ̂ max.
    let fast_row = row("gaussian-uncut fast-gauss 1e-10 k=2");
    assert_eq!(
        (fast_row[2].as_str(), fast_row[4].as_str(), fast_row[7].as_str()),
        ("—", "—", "—"),
        "{fast_row:?}"
    );
    assert_eq!(fast_row[3], fast_row[5], "{fast_row:?}");
    let direct_row = row("gaussian-uncut k=2");
    assert!(
        direct_row[2].parse::<f64>().is_ok() && direct_row[4].parse::<f64>().is_ok(),
        "{direct_row:?}"
    );
    assert!(
        run.stdout
            .contains("fast-gauss TOL rows: gaussian-uncut on the fast Gauss transform"),
        "{}",
        run.stdout
    );
    // The figure: a series (marker and legend entry) per tolerance, and panels (b) for each.
    let svg = std::fs::read_to_string(&svg).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    for needle in [
        "\ngaussian-uncut fast-gauss 1e-6\n</text>",
        "\ngaussian-uncut fast-gauss 1e-10\n</text>",
        "(b) gaussian-uncut fast-gauss 1e-6: f RMS error vs h",
        "(b) gaussian-uncut fast-gauss 1e-10: ∇f RMS error vs h",
        "(b) gaussian-uncut: H RMS error vs h",
    ] {
        assert!(svg.contains(needle), "{needle:?} missing from the SVG");
    }
    assert!(!svg.to_lowercase().contains("nan"), "no NaN coordinates in the SVG");
}

/// Only order 3 computes f_xxx, and cubic-spline is smooth to order 2 only: the fast-Gauss
/// `k=3` rows are the only configurations that compute it, so `--want f_xxx=1e30` must name
/// one of them, the one of least total time for its scene; the CSV carries the rows, and the
/// orders above 4 are skipped with a note.
#[test]
fn tradeoff_want_names_a_fast_gauss_row_and_csv_carries_them() {
    let dir = Dir::new("fg-want");
    let args = [
        "--dim",
        "1",
        "--layout",
        "jittered",
        "--n",
        "40,80",
        "--kernels",
        "cubic-spline",
        "--max-order",
        "3",
        "--fast-gauss",
        "1e-6,1e-10",
        "--want",
        "f_xxx=1e30",
    ];
    let (text, run) = tradeoff(&dir, "t.json", &args, 0);
    let report = json(&text);
    let ms = measurements(&report);
    let computes = |m: &&Value| !m["errors"]["all"]["f_xxx"].is_null();
    let candidates: Vec<&Value> = ms.iter().filter(computes).collect();
    assert!(!candidates.is_empty());
    assert!(
        candidates.iter().all(|m| is_fast(m) && m["order"] == 3),
        "only fast k=3 rows compute f_xxx"
    );
    let cost = |m: &Value| num(&m["time_us_per_target"]["total"]) * num(&m["n"]);
    let best = candidates
        .iter()
        .filter(|m| m["failed"]["all"] == 0)
        .min_by(|a, b| cost(a).total_cmp(&cost(b)))
        .expect("an all-ok candidate");
    let answer = &report["want"][0];
    assert_eq!(answer["met"], true, "{answer}");
    assert_eq!(answer["label"], best["label"]);
    assert_eq!(answer["n"], best["n"]);
    assert_eq!(answer["backend"], "fast-gauss");
    assert_eq!(answer["fast_gauss_tolerance"], best["fast_gauss_tolerance"]);
    let line = format!(
        "want f_xxx ≤ 1e30: cheapest {} at N = {}",
        best["label"].as_str().unwrap(),
        best["n"]
    );
    assert!(run.stdout.contains(&line), "{line:?} missing from:\n{}", run.stdout);

    // The CSV, with --max-order 5: orders 0..=4, 5 skipped with the reason.
    let csv_args = [
        "--dim",
        "1",
        "--layout",
        "jittered",
        "--n",
        "30",
        "--kernels",
        "cubic-spline",
        "--max-order",
        "5",
        "--fast-gauss",
        "1e-8",
    ];
    assert!(Plan::new(1e-8, 1, 8).is_ok(), "order 4 is served in 1-D at 1e-8");
    let (text, run) = tradeoff(&dir, "t.csv", &csv_args, 0);
    assert!(
        run.stdout.contains(
            "note: gaussian-uncut fast-gauss 1e-8: orders 5..=5 skipped (the fast Gauss transform cannot serve \
             order 5 at tolerance 1e-8: it serves orders up to 4; lower the order or loosen the tolerance)"
        ),
        "{}",
        run.stdout
    );
    let t = Table::parse(&text);
    let fast: Vec<usize> = (0..t.rows.len())
        .filter(|&r| t.cell(r, "backend") == "fast-gauss")
        .collect();
    let labels: Vec<&str> = fast.iter().map(|&r| t.cell(r, "label")).collect();
    let want: Vec<String> = (0..=4)
        .map(|k| format!("gaussian-uncut fast-gauss 1e-8 k={k}"))
        .collect();
    assert_eq!(labels, want);
    for &r in &fast {
        assert_eq!(t.num(r, "fast_gauss_tolerance"), 1e-8);
        assert_eq!(t.cell(r, "method"), "corrected");
        assert!(t.cell(r, "search_us").is_empty() && t.cell(r, "apply_us").is_empty());
        assert_eq!(t.num(r, "assembly_us"), t.num(r, "total_us"));
        assert!(t.cell(r, "lambda_median").is_empty());
    }
    for r in (0..t.rows.len()).filter(|r| !fast.contains(r)) {
        assert_eq!(t.cell(r, "backend"), "direct");
        assert!(t.cell(r, "fast_gauss_tolerance").is_empty());
        assert!(t.num(r, "search_us") > 0.0);
    }
}

/// The plan's refusal in 3-D skips the orders it cannot serve, with the library's reason;
/// adaptive h and bad tolerances are refused before any work.
#[test]
fn tradeoff_skips_unserved_orders_and_refuses_bad_requests() {
    let dir = Dir::new("fg-tradeoff-bad");
    let tol = 1e-12;
    let first = (0..=4u32)
        .find(|&k| Plan::new(tol, 3, 2 * k).is_err())
        .expect("some order the 3-D plan refuses at 1e-12");
    let why = Plan::new(tol, 3, 2 * first).unwrap_err();
    let (text, run) = tradeoff(
        &dir,
        "t.json",
        &[
            "--dim",
            "3",
            "--n",
            "27",
            "--kernels",
            "wendland-c2",
            "--max-order",
            "4",
            "--fast-gauss",
            "1e-12",
        ],
        0,
    );
    let note = format!(
        "note: gaussian-uncut fast-gauss 1e-12: orders {first}..=4 skipped (the fast Gauss transform cannot serve \
         order {first} at tolerance 1e-12: {why}; lower the order or loosen the tolerance)"
    );
    assert!(run.stdout.contains(&note), "{note:?} missing from:\n{}", run.stdout);
    let orders: Vec<u64> = measurements(&json(&text))
        .iter()
        .filter(|m| is_fast(m))
        .map(|m| m["order"].as_u64().unwrap())
        .collect();
    assert_eq!(orders, (0..u64::from(first)).collect::<Vec<_>>());

    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["--fast-gauss", "1e-6,2"],
            vec!["--fast-gauss: the fast Gauss transform's tolerance must be in (0, 1), got 2"],
        ),
        (vec!["--fast-gauss", "-1"], vec!["--fast-gauss:", "got -1"]),
        (
            vec!["--fast-gauss", "1e-8", "--neighbors", "20"],
            vec![
                "--neighbors 20 --fast-gauss 1e-8",
                "adaptive or per-particle smoothing",
                "--support-over-dx",
            ],
        ),
    ];
    for (extra, needles) in cases {
        let mut all = vec!["tradeoff", "--n", "50"];
        all.extend_from_slice(&extra);
        assert_rejected(&ksph(&all), &needles);
    }
    let run = ksph(&["tradeoff", "--n", "50", "--fast-gauss", "tight"]);
    assert_eq!(run.code, Some(2), "{}", run.stderr);
}
