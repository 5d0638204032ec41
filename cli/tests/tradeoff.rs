//! `ksph tradeoff`, run as a user runs it. Its numbers are checked against independent
//! computations: the errors against a brute-force recomputation from the library's own
//! evaluation of the same scene, the rates against least-squares slopes of the reported errors
//! and against the method's theory on a 1-D jittered lattice, the Pareto front against a
//! brute-force dominance check, `--want` against the definition of "cheapest that met it"; and
//! the output contract: JSON and CSV agree, the SVG is written, bad input exits 2 with one line.
//! Helpers for running the binary are shared with `audit.rs`.

use crate::util::*;
use ksph::scene::{self, Layout, TestFunction};
use ksph::{Approximator, Config, KernelKind, Method, MultiIndex, ParticleSet, Smoothing};
use serde_json::Value;

// ---------------------------------------------------------------------------------------------
// Helpers (also used by audit.rs)

/// `ksph tradeoff ARGS --out DIR/t.json`, which must exit with `code`; the parsed JSON.
fn tradeoff_json(dir: &Dir, args: &[&str], code: i32) -> (Value, Run) {
    let out = dir.path("t.json");
    let mut all = vec!["tradeoff"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--out", &out]);
    let run = ksph(&all);
    assert_eq!(run.code, Some(code), "ksph {all:?}:\n{}\n{}", run.stdout, run.stderr);
    let text = std::fs::read_to_string(&out).unwrap();
    (serde_json::from_str(&text).expect("the output is JSON"), run)
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("{v} is not a number"))
}

fn measurements(report: &Value) -> &Vec<Value> {
    report["measurements"].as_array().expect("measurements")
}

/// `|a − b| ≤ rel · |b| + floor`.
#[track_caller]
fn assert_near(a: f64, b: f64, rel: f64, floor: f64, what: &str) {
    assert!(
        (a - b).abs() <= rel * b.abs() + floor,
        "{what}: reported {a:e}, recomputed {b:e}"
    );
}

/// `|a − b| ≤ rel · |b|`.
#[track_caller]
fn assert_close(a: f64, b: f64, rel: f64, what: &str) {
    assert_near(a, b, rel, 1e-300, what);
}

// ---------------------------------------------------------------------------------------------
// Brute-force recomputation of the errors

/// RMS and max of a list, and its length.
fn stats(v: &[f64]) -> (f64, f64, usize) {
    let n = v.len();
    let rms = (v.iter().map(|e| e * e).sum::<f64>() / n as f64).sqrt();
    (rms, v.iter().copied().fold(0.0, f64::max), n)
}

/// Recomputes every error statistic of every measurement in `report` from scratch: the scene
/// from `scene::layout` with the same seed, an `Approximator` evaluating (not the stencils the
/// command applies), the exact derivatives, the boundary band `dist < R·h`, and the norms written
/// out here.
fn check_against_brute_force(report: &Value, layout: Layout, function: TestFunction, seed: u64, support_over_dx: f64) {
    let dim = report["scene"]["dim"].as_u64().unwrap() as usize;
    let mut checked = 0;
    for m in measurements(report) {
        let n = m["n"].as_u64().unwrap() as usize;
        let kernel: KernelKind = m["kernel"].as_str().unwrap().parse().unwrap();
        let order = m["order"].as_u64().unwrap() as u32;
        let method = if m["method"] == "plain" {
            Method::PlainSph
        } else {
            Method::Corrected
        };
        let (pts, dx) = scene::layout(layout, dim, n, seed);
        assert_eq!(pts.len(), n, "the scene regenerates with the reported count");
        assert_close(num(&m["dx"]), dx, 1e-15, "dx");
        let h = support_over_dx * dx / kernel.support_radius();
        assert_close(num(&m["h"]), h, 1e-12, "h");
        let coords: Vec<f64> = pts.iter().flat_map(|p| p[..dim].to_vec()).collect();
        let particles = ParticleSet::new(dim, &coords)
            .unwrap()
            .with_volumes(vec![1.0 / n as f64; n])
            .unwrap();
        let f: Vec<f64> = pts.iter().map(|p| function.value(p, dim)).collect();
        let approx = Approximator::new(
            &particles,
            Config::new(kernel, order, Smoothing::Fixed(h)).method(method),
        )
        .unwrap();
        let eval = approx.evaluate(&coords, &[&f]).unwrap();
        let derivs = ksph::multi_index::up_to(dim, order);
        // errors[region][quantity] lists; region 0 interior, 1 boundary, 2 all.
        let mut errs: Vec<std::collections::BTreeMap<String, Vec<f64>>> = vec![Default::default(); 3];
        let mut counts = [0usize; 3];
        let mut failed = [0usize; 3];
        for (t, p) in pts.iter().enumerate() {
            let dist = p[..dim].iter().map(|&c| c.min(1.0 - c)).fold(f64::INFINITY, f64::min);
            let region = if dist < kernel.support_radius() * h { 1 } else { 0 };
            counts[region] += 1;
            counts[2] += 1;
            if !eval.status(t).is_ok() {
                failed[region] += 1;
                failed[2] += 1;
                continue;
            }
            let e = |a: MultiIndex| eval.derivative(t, 0, a).unwrap() - function.derivative(a, p, dim);
            let mut add = |name: String, v: f64| {
                for r in [region, 2] {
                    errs[r].entry(name.clone()).or_default().push(v);
                }
            };
            for &a in &derivs {
                add(a.column_name("f"), e(a).abs());
            }
            let unit = |i: usize| {
                let mut a = [0u8; 3];
                a[i] = 1;
                MultiIndex(a)
            };
            if order >= 1 {
                add(
                    "gradient".into(),
                    (0..dim).map(|i| e(unit(i)).powi(2)).sum::<f64>().sqrt(),
                );
            }
            if order >= 2 {
                let mut frob = 0.0;
                let mut lap = 0.0;
                for i in 0..dim {
                    for j in 0..dim {
                        let mut a = [0u8; 3];
                        a[i] += 1;
                        a[j] += 1;
                        frob += e(MultiIndex(a)).powi(2);
                    }
                    let mut a = [0u8; 3];
                    a[i] = 2;
                    lap += e(MultiIndex(a));
                }
                add("hessian".into(), frob.sqrt());
                add("laplacian".into(), lap.abs());
            }
        }
        for (r, region) in ["interior", "boundary", "all"].iter().enumerate() {
            let label = format!("{} N={n} {region}", m["label"]);
            assert_eq!(
                m["targets"][region].as_u64().unwrap() as usize,
                counts[r],
                "{label}: targets"
            );
            assert_eq!(
                m["failed"][region].as_u64().unwrap() as usize,
                failed[r],
                "{label}: failed"
            );
            let reported = m["errors"][region].as_object().unwrap();
            let want: Vec<&String> = errs[r].keys().collect();
            if counts[r] > failed[r] {
                let mut got: Vec<&String> = reported.keys().collect();
                got.sort();
                let mut want = want.clone();
                want.sort();
                assert_eq!(got, want, "{label}: quantities");
            }
            for (name, list) in &errs[r] {
                let (rms, max, count) = stats(list);
                let s = &reported[name];
                assert_eq!(s["count"].as_u64().unwrap() as usize, count, "{label} {name}: count");
                // The command applies stencils and this evaluates: the same numbers up to rounding,
                // which is all there is where a target's system interpolates (n = M).
                assert_near(num(&s["rms"]), rms, 1e-7, 1e-10, &format!("{label} {name} rms"));
                assert_near(num(&s["max"]), max, 1e-7, 1e-10, &format!("{label} {name} max"));
                checked += 1;
            }
        }
    }
    assert!(checked >= 20, "only {checked} statistics checked");
}

#[test]
fn errors_match_a_brute_force_recomputation_2d() {
    let dir = Dir::new("bf2");
    let args = [
        "--layout",
        "jittered",
        "--function",
        "sine",
        "--n",
        "300,600",
        "--kernels",
        "wendland-c4,quintic-spline",
        "--max-order",
        "2",
        "--seed",
        "5",
    ];
    let (report, _) = tradeoff_json(&dir, &args, 0);
    assert_eq!(
        measurements(&report).len(),
        2 * 2 * 4,
        "2 resolutions × 2 kernels × (plain + 3 orders)"
    );
    check_against_brute_force(&report, Layout::Jittered, TestFunction::SineProduct, 5, 4.0);
}

#[test]
fn errors_match_a_brute_force_recomputation_1d_and_3d() {
    let dir = Dir::new("bf13");
    let (report, _) = tradeoff_json(
        &dir,
        &[
            "--dim",
            "1",
            "--layout",
            "random",
            "--function",
            "exp",
            "--n",
            "90",
            "--kernels",
            "cubic-spline",
            "--max-order",
            "2",
            "--seed",
            "3",
        ],
        0,
    );
    check_against_brute_force(&report, Layout::Random, TestFunction::Exponential, 3, 4.0);
    let (report, _) = tradeoff_json(
        &dir,
        &[
            "--dim",
            "3",
            "--layout",
            "halton",
            "--n",
            "343",
            "--kernels",
            "wendland-c2",
            "--max-order",
            "1",
            "--support-over-dx",
            "3",
        ],
        0,
    );
    check_against_brute_force(&report, Layout::Halton, TestFunction::Franke, 0, 3.0);
}

// ---------------------------------------------------------------------------------------------
// Rates

/// The method's claim (docs/method.md §2–§3) on a 1-D jittered lattice: order k converges like
/// h^{k+1−|α|} in the interior and at the boundary alike; plain SPH does not converge at all on
/// irregular points. The reported rates are also recomputed as least-squares slopes.
#[test]
fn rates_are_least_squares_slopes_and_follow_the_theory() {
    let dir = Dir::new("rates");
    let (report, run) = tradeoff_json(
        &dir,
        &[
            "--dim",
            "1",
            "--layout",
            "jittered",
            "--function",
            "sine",
            "--n",
            "100,200,400,800",
            "--kernels",
            "gaussian",
            "--max-order",
            "3",
        ],
        0,
    );
    assert!(run.stdout.contains("observed rates"), "{}", run.stdout);
    let ms = measurements(&report);
    let rates = report["rates"].as_array().unwrap();
    let mut checked = 0;
    for r in rates {
        let (label, region, q) = (
            r["label"].as_str().unwrap(),
            r["region"].as_str().unwrap(),
            r["quantity"].as_str().unwrap(),
        );
        // Least squares of log RMS against log h, recomputed from the reported points.
        let pts: Vec<(f64, f64)> = ms
            .iter()
            .filter(|m| m["label"] == label)
            .map(|m| (num(&m["h"]).ln(), num(&m["errors"][region][q]["rms"]).ln()))
            .collect();
        assert_eq!(pts.len(), 4, "{label}");
        let mx = pts.iter().map(|p| p.0).sum::<f64>() / 4.0;
        let my = pts.iter().map(|p| p.1).sum::<f64>() / 4.0;
        let slope = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
            / pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
        let got = num(&r["rate"]);
        assert_close(got, slope, 1e-9, &format!("{label} {region} {q} rate"));
        // Theory for the derivatives of order |α| ≤ 2, per region (the whole scene mixes two
        // regions whose proportions change with N).
        if region == "all" {
            continue;
        }
        let degree = match q {
            "f" => 0,
            "f_x" | "gradient" => 1,
            "f_xx" | "hessian" | "laplacian" => 2,
            _ => continue,
        };
        let order = r["order"].as_i64().unwrap();
        let expected = if r["method"] == "plain" {
            -degree as f64
        } else {
            (order + 1 - degree) as f64
        };
        assert!(
            (got - expected).abs() < 0.25,
            "{label} {region} {q}: rate {got:.2}, theory {expected}"
        );
        checked += 1;
    }
    assert!(checked >= 2 * 5 * 2, "{checked} rates checked");
}

// ---------------------------------------------------------------------------------------------
// Pareto fronts and --want

fn total(m: &Value) -> f64 {
    num(&m["time_us_per_target"]["total"])
}

fn all_ok(m: &Value) -> bool {
    m["failed"]["all"].as_u64() == Some(0)
}

#[test]
fn pareto_front_is_the_set_of_non_dominated_configurations() {
    let dir = Dir::new("pareto");
    let (report, _) = tradeoff_json(
        &dir,
        &[
            "--n",
            "200,500",
            "--kernels",
            "gaussian,wendland-c2",
            "--max-order",
            "2",
        ],
        0,
    );
    let ms = measurements(&report);
    let finest = ms.iter().map(|m| m["n"].as_u64().unwrap()).max().unwrap();
    let mut fronts = 0;
    for q in ["f", "gradient", "hessian"] {
        let cands: Vec<&Value> = ms
            .iter()
            .filter(|m| m["n"].as_u64() == Some(finest) && all_ok(m) && !m["errors"]["all"][q].is_null())
            .collect();
        let err = |m: &Value| num(&m["errors"]["all"][q]["max"]);
        for m in ms {
            let on = m["pareto"].as_array().unwrap().iter().any(|v| v == q);
            let candidate = cands.iter().any(|c| std::ptr::eq(*c, m));
            let dominated = candidate
                && cands
                    .iter()
                    .any(|c| total(c) <= total(m) && err(c) <= err(m) && (total(c) < total(m) || err(c) < err(m)));
            assert_eq!(
                on,
                candidate && !dominated,
                "{} N={} on the {q} front",
                m["label"],
                m["n"]
            );
            fronts += usize::from(on);
        }
    }
    assert!(fronts >= 3, "every quantity has a front");
}

#[test]
fn want_names_the_cheapest_configuration_that_met_it() {
    let dir = Dir::new("want");
    // Both kernels are smooth to order 4, so that no configuration computes a fifth derivative.
    let args = [
        "--dim",
        "1",
        "--layout",
        "jittered",
        "--function",
        "sine",
        "--n",
        "60,120",
        "--kernels",
        "wendland-c4,quintic-spline",
        "--max-order",
        "3",
    ];
    let (first, _) = tradeoff_json(&dir, &args, 0);
    // A tolerance that some configurations meet and others do not (the errors do not depend on
    // the run; the timings do, so the choice is checked within the second run).
    let mut errs: Vec<f64> = measurements(&first)
        .iter()
        .filter(|m| all_ok(m))
        .filter_map(|m| m["errors"]["all"]["f_x"]["max"].as_f64())
        .collect();
    errs.sort_by(f64::total_cmp);
    let tol = errs[errs.len() / 2] * 1.0001;
    let want = format!("f_x={tol:e}");
    let mut with_want = args.to_vec();
    with_want.extend_from_slice(&["--want", &want, "--want", "f=1e-300", "--want", "f_xxxxx=1"]);
    // Two of the three cannot be met: exit 1.
    let (report, run) = tradeoff_json(&dir, &with_want, 1);
    let answers = report["want"].as_array().unwrap();
    assert_eq!(answers.len(), 3);
    let ms = measurements(&report);
    let met: Vec<&Value> = ms
        .iter()
        .filter(|m| all_ok(m) && m["errors"]["all"]["f_x"]["max"].as_f64().is_some_and(|e| e <= tol))
        .collect();
    assert!(!met.is_empty() && met.len() < ms.len());
    let cost = |m: &Value| total(m) * num(&m["n"]);
    let best = met.iter().min_by(|a, b| cost(a).total_cmp(&cost(b))).unwrap();
    assert_eq!(answers[0]["met"], true);
    assert_eq!(answers[0]["label"], best["label"]);
    assert_eq!(answers[0]["n"], best["n"]);
    assert!(num(&answers[0]["max_error"]) <= tol);
    let line = run
        .stdout
        .lines()
        .find(|l| l.starts_with("want f_x"))
        .expect("an answer line");
    assert!(
        line.contains(&format!(
            "cheapest {} at N = {}",
            best["label"].as_str().unwrap(),
            best["n"]
        )),
        "{line}"
    );
    assert_eq!(answers[1]["met"], false);
    assert!(
        run.stdout.contains("want f ≤ 1e-300: no measured configuration met it"),
        "{}",
        run.stdout
    );
    assert_eq!(answers[2]["met"], false);
    assert!(
        answers[2]["why"]
            .as_str()
            .unwrap()
            .contains("no configuration computes f_xxxxx"),
        "{}",
        answers[2]
    );
}

// ---------------------------------------------------------------------------------------------
// Output formats

#[test]
fn csv_and_json_carry_the_same_numbers_and_the_plot_is_written() {
    let dir = Dir::new("csv");
    let args = [
        "--n",
        "150,300",
        "--kernels",
        "wendland-c4",
        "--max-order",
        "2",
        "--layout",
        "clustered",
        "--seed",
        "2",
    ];
    let (report, run) = tradeoff_json(&dir, &args, 0);
    for needle in [
        "N = 150",
        "N = 300",
        "errors, interior",
        "errors, boundary band",
        "wendland-c4 k=2",
        "observed rates",
    ] {
        assert!(run.stdout.contains(needle), "{needle:?} missing from:\n{}", run.stdout);
    }
    let csv_path = dir.path("t.csv");
    let svg_path = dir.path("t.svg");
    let mut all = vec!["tradeoff"];
    all.extend_from_slice(&args);
    all.extend_from_slice(&["--out", &csv_path, "--plot", &svg_path]);
    let run = ksph(&all);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    let mut reader = csv::Reader::from_path(&csv_path).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    let ms = measurements(&report);
    assert_eq!(rows.len(), ms.len());
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    };
    for (row, m) in rows.iter().zip(ms) {
        assert_eq!(&row[col("label")], m["label"].as_str().unwrap());
        assert_eq!(row[col("n")].parse::<u64>().unwrap(), m["n"].as_u64().unwrap());
        for (q, region) in [
            ("f", "interior"),
            ("gradient", "boundary"),
            ("hessian", "all"),
            ("f_xy", "interior"),
        ] {
            for stat in ["rms", "max"] {
                let cell = &row[col(&format!("{q}_{region}_{stat}"))];
                match m["errors"][region][q][stat].as_f64() {
                    // Both written in shortest round-trip form from the same f64.
                    Some(v) => assert_eq!(cell.parse::<f64>().unwrap(), v, "{q} {region} {stat}"),
                    None => assert!(cell.is_empty(), "{q} {region} {stat}: {cell:?}"),
                }
            }
        }
    }
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    for needle in [
        "(a) f: max error vs time",
        "(b) wendland-c4: ∇f RMS error vs h",
        "Pareto front",
        "k=2: ",
    ] {
        assert!(svg.contains(needle), "{needle:?} missing from the SVG");
    }
    assert!(!svg.to_lowercase().contains("nan"), "no NaN coordinates in the SVG");
}

#[test]
fn adaptive_smoothing_and_the_defaults() {
    let dir = Dir::new("adaptive");
    let (report, _) = tradeoff_json(
        &dir,
        &[
            "--n",
            "250",
            "--neighbors",
            "24",
            "--max-order",
            "2",
            "--kernels",
            "wendland-c6",
        ],
        0,
    );
    assert_eq!(report["scene"]["smoothing"]["kind"], "adaptive");
    for m in measurements(&report) {
        assert!(
            (num(&m["neighbours"]) - 24.0).abs() < 1.0,
            "{}: {} neighbours",
            m["label"],
            m["neighbours"]
        );
    }
    // The built-in scene's defaults, at a small size: Franke on Halton points in 2-D, gaussian
    // and wendland-c4, orders 0..3.
    let (report, run) = tradeoff_json(&dir, &["--n", "200"], 0);
    assert!(
        run.stdout.contains("franke on N = 200 halton points in [0, 1]^2"),
        "{}",
        run.stdout
    );
    let labels: Vec<&str> = measurements(&report)
        .iter()
        .map(|m| m["label"].as_str().unwrap())
        .collect();
    let mut want = Vec::new();
    for k in ["gaussian", "wendland-c4"] {
        want.push(format!("{k} plain"));
        want.extend((0..=3).map(|o| format!("{k} k={o}")));
    }
    assert_eq!(labels, want);
}

#[test]
fn bad_input_is_rejected_with_one_line() {
    let dir = Dir::new("bad");
    let unwritable = dir.path("no/such/dir/x.svg");
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (vec!["--dim", "4"], vec!["--dim 4", "1, 2 or 3"]),
        (
            vec!["--layout", "hexagonal"],
            vec!["--layout hexagonal", "lattice, jittered, halton, random, clustered"],
        ),
        (vec!["--function", "poly"], vec!["--function poly", "franke, sine, exp"]),
        (
            vec!["--kernels", "gauss"],
            vec!["--kernels", "\"gauss\"", "wendland-c6"],
        ),
        (vec!["--n", "1"], vec!["--n 1", "at least 2"]),
        (vec!["--max-order", "11"], vec!["--max-order 11", "up to 10"]),
        (vec!["--h-over-dx", "-1"], vec!["--h-over-dx -1", "> 0"]),
        (vec!["--support-over-dx", "nan"], vec!["--support-over-dx NaN", "> 0"]),
        (
            vec!["--want", "f_q=1"],
            vec!["--want f_q=1", "unknown quantity \"f_q\""],
        ),
        (vec!["--want", "f_z=1"], vec!["--want f_z=1", "in 2-D"]),
        (vec!["--want", "f_x"], vec!["--want f_x", "NAME=TOL"]),
        (vec!["--want", "f_x=0"], vec!["--want f_x=0", "> 0"]),
        (vec!["--want", "f_x=abc"], vec!["--want f_x=abc", "not a number"]),
        (vec!["--out", "t.txt"], vec!["--out t.txt", ".csv or .json"]),
        (
            vec!["--neighbors", "5", "--max-order", "2"],
            vec!["--neighbors 5", "fewer than the 6 needed at order 2 in 2-D"],
        ),
        (vec!["--plot", &unwritable], vec!["cannot write", "x.svg"]),
        (vec!["--repeat", "0"], vec!["--repeat 0"]),
    ];
    for (args, needles) in cases {
        let mut all = vec!["tradeoff", "--n", "50"];
        all.extend_from_slice(&args);
        let run = ksph(&all);
        assert_rejected(&run, &needles);
    }
}
