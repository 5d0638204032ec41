//! The reproducing-polynomial audit, as a library function and as `ksph audit`. Its numbers are
//! checked against independent computations: the scaled errors against a solve written here from
//! the reference assembly (`Â`, `W`) and nalgebra, on monomials evaluated here; the moment defects
//! against brute-force sums over every particle; `μ₂` against closed forms (the B-splines'
//! variances, the truncated Gaussian's) and Cartesian quadrature; rcond against the reference
//! path. Then the command: its JSON keys and numbers against the library, its exit statuses, the
//! `.vtu` file parsed back with roxmltree and base64, the SVG map, bad input; and property tests on
//! random layouts built from the exported strategies.

use crate::common::replay;
use crate::util::{Dir, assert_rejected, csv_text, ksph};
use ksph::audit::{self, AuditOptions, TargetErrors, Verdict};
use ksph::kernel::{Kernel, KernelKind};
use ksph::multi_index;
use ksph::scene::{self, Layout};
use ksph::testing::{LayoutCase, consistency_case, particle_layout};
use ksph::{Approximator, Config, Neighbourhood, ParticleSet, Smoothing, Status, reference};
use nalgebra::DVector;
use proptest::prelude::*;
use serde_json::Value;

const EPS: f64 = f64::EPSILON;

/// A jittered lattice in the unit square with volumes 1/N and its coordinates.
fn jittered(n: usize, seed: u64) -> (ParticleSet, Vec<f64>, f64) {
    let (pts, dx) = scene::layout(Layout::Jittered, 2, n, seed);
    let coords: Vec<f64> = pts.iter().flat_map(|p| [p[0], p[1]]).collect();
    let count = pts.len();
    let set = ParticleSet::new(2, &coords)
        .unwrap()
        .with_volumes(vec![1.0 / count as f64; count])
        .unwrap();
    (set, coords, dx)
}

/// The scaled errors of every monomial at one target, computed here: the reference assembly,
/// nalgebra's LU, monomials `y^β` and their exact scaled derivatives `β! δ_αβ`.
fn independent_errors(approx: &Approximator, x: &[f64; 3], degree: u32) -> (Vec<f64>, f64) {
    let mut nb = Neighbourhood::default();
    approx.neighbourhood(x, &mut nb);
    let spec = approx.spec();
    let (a, w, _) = reference::assemble(&nb, &spec.kernel, spec.order);
    let rcond = reference::reciprocal_condition(&a);
    let lu = a.lu();
    let dim = nb.dim;
    let alphas = multi_index::up_to(dim, spec.order);
    let mut errors = Vec::new();
    for beta in multi_index::up_to(dim, degree) {
        let f: Vec<f64> = nb
            .offset
            .iter()
            .map(|o| {
                (0..dim)
                    .map(|i| (o[i] / nb.scale).powi(beta.0[i] as i32))
                    .product::<f64>()
            })
            .collect();
        let fmax = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        // Â ĉ = W f gives ĉ_α = H^{|α|} D^α f (docs/method.md §4).
        let c = lu.solve(&(&w * DVector::from_vec(f))).expect("nonsingular");
        for (i, &alpha) in alphas.iter().enumerate() {
            let fact: f64 = beta.0.iter().map(|&b| (1..=b as u32).product::<u32>() as f64).product();
            let exact = if alpha == beta { fact } else { 0.0 };
            errors.push((c[i] - exact).abs() / fmax);
        }
    }
    (errors, rcond)
}

#[test]
fn scaled_errors_match_an_independent_solve() {
    let (particles, coords, dx) = jittered(225, 11);
    for (kind, order, ratio) in [
        (KernelKind::WendlandC4, 2, 2.0),
        (KernelKind::Gaussian, 3, 1.5),
        (KernelKind::QuinticSpline, 1, 1.3),
    ] {
        let approx = Approximator::new(&particles, Config::new(kind, order, Smoothing::Fixed(ratio * dx))).unwrap();
        let degree = order + 1;
        let report = audit::audit(
            &approx,
            &coords,
            &AuditOptions {
                degree: Some(degree),
                constant: None,
            },
        )
        .unwrap();
        assert!(report.passed(), "{kind} k={order}: {} failed", report.failed_targets());
        let nd = multi_index::count(2, order);
        let mut maxima = vec![0.0f64; report.per_monomial.len() * nd];
        for (t, x) in coords.chunks(2).enumerate() {
            let x = [x[0], x[1], 0.0];
            let e: TargetErrors = audit::target_errors(&approx, &x, Some(degree)).unwrap();
            let r = &report.targets[t];
            assert_eq!(
                (e.status, e.rcond, e.neighbours),
                (r.status, r.rcond, r.neighbours),
                "target {t}"
            );
            if !e.status.is_ok() {
                continue;
            }
            for (i, m) in maxima.iter_mut().enumerate() {
                *m = m.max(e.evaluate[i].max(e.stencil[i]));
            }
            if t % 5 != 0 {
                continue;
            }
            let (mine, rcond) = independent_errors(&approx, &x, degree);
            assert!(
                (rcond - e.rcond).abs() <= 1e-6 * rcond,
                "target {t}: rcond {} vs {rcond}",
                e.rcond
            );
            let bound = audit::default_constant(e.neighbours, nd) * EPS / rcond;
            for (b, beta) in e.monomials.iter().enumerate() {
                for a in 0..nd {
                    let i = b * nd + a;
                    let what = format!(
                        "{kind} k={order} target {t} y^{} d/{}",
                        beta.letters(),
                        e.derivatives[a].letters()
                    );
                    if beta.degree() <= order {
                        // Reproduced: both within docs/method.md §3's tolerance.
                        for got in [e.evaluate[i], e.stencil[i], mine[i]] {
                            assert!(got <= bound, "{what}: {got:e} above {bound:e}");
                        }
                    } else {
                        // Truncation constants: O(1) numbers, which both computations must agree on.
                        for got in [e.evaluate[i], e.stencil[i]] {
                            assert!(
                                (got - mine[i]).abs() <= 1e-9 * mine[i].max(1e-3),
                                "{what}: {got:e} vs {:e}",
                                mine[i]
                            );
                        }
                    }
                }
            }
        }
        // The per-monomial table is the max over the targets.
        for (b, m) in report.per_monomial.iter().enumerate() {
            assert_eq!(
                m.errors,
                maxima[b * nd..(b + 1) * nd].to_vec(),
                "{kind} monomial {}",
                m.monomial.letters()
            );
            assert_eq!(m.reproduced, m.monomial.degree() <= order);
        }
        let truncation = report
            .per_monomial
            .iter()
            .filter(|m| !m.reproduced)
            .map(|m| m.max())
            .fold(0.0, f64::max);
        assert!(
            truncation > 1e-4,
            "degree-{degree} monomials are not reproduced at order {order}: {truncation:e}"
        );
    }
}

#[test]
fn moment_defects_match_brute_force_sums() {
    let (particles, coords, dx) = jittered(144, 4);
    let kind = KernelKind::CubicSpline;
    let h = 1.6 * dx;
    let approx = Approximator::new(&particles, Config::new(kind, 1, Smoothing::Fixed(h))).unwrap();
    let report = audit::audit(&approx, &coords, &AuditOptions::default()).unwrap();
    let kernel = Kernel::new(kind, 2, 0).unwrap();
    let mu2 = audit::second_moment(kind, 2).unwrap();
    for (t, x) in coords.chunks(2).enumerate() {
        // Over every particle, not just the neighbourhood.
        let (mut m0, mut m1, mut m2) = (0.0, [0.0; 2], [[0.0; 2]; 2]);
        for (j, p) in particles.positions().iter().enumerate() {
            let y = [(p[0] - x[0]) / h, (p[1] - x[1]) / h];
            let k = kernel.value(&[y[0], y[1], 0.0]) / (h * h) * particles.volumes()[j];
            m0 += k;
            for a in 0..2 {
                m1[a] += y[a] * k;
                for b in 0..2 {
                    m2[a][b] += y[a] * y[b] * k;
                }
            }
        }
        let r = &report.targets[t].moments;
        let d2 = (0..2)
            .flat_map(|a| (0..2).map(move |b| (a, b)))
            .map(|(a, b)| (m2[a][b] - if a == b { mu2 } else { 0.0 }).abs())
            .fold(0.0, f64::max)
            / mu2;
        assert!(
            (r.zeroth_defect() - (m0 - 1.0f64).abs()).abs() < 1e-13,
            "target {t}: m0"
        );
        assert!((r.first_defect() - m1[0].hypot(m1[1])).abs() < 1e-13, "target {t}: m1");
        assert!((r.second_defect(mu2, 2) - d2).abs() < 1e-12, "target {t}: m2");
    }
    // Near a corner the uncorrected kernel misses a quarter of its mass or more.
    let worst = report.zeroth_moment_defects().unwrap();
    assert!(worst.max > 0.5, "{worst:?}");
}

#[test]
fn second_moments_match_closed_forms_and_quadrature() {
    // B-spline M_n is the n-fold convolution of boxes of width h: its variance is n/12.
    let m4 = audit::second_moment(KernelKind::CubicSpline, 1).unwrap();
    let m6 = audit::second_moment(KernelKind::QuinticSpline, 1).unwrap();
    assert!((m4 - 1.0 / 3.0).abs() < 1e-14, "{m4}");
    assert!((m6 - 0.5).abs() < 1e-14, "{m6}");
    // exp(−q²) truncated at 3: 1/2 − 3 e^{−9} / (√π erf 3).
    let erf3 = 0.999_977_909_503_001_4;
    let g = 0.5 - 3.0 * (-9.0f64).exp() / (std::f64::consts::PI.sqrt() * erf3);
    let got = audit::second_moment(KernelKind::Gaussian, 1).unwrap();
    assert!((got - g).abs() < 1e-13, "{got} vs {g}");
    // 2-D, every kernel: midpoint quadrature of ∫ y₁² K(y) dy on a fine Cartesian grid.
    for kind in KernelKind::ALL {
        let kernel = Kernel::new(kind, 2, 0).unwrap();
        let r = kind.support_radius();
        let m = 500;
        let step = 2.0 * r / m as f64;
        let mut sum = 0.0;
        for i in 0..m {
            let y0 = -r + (i as f64 + 0.5) * step;
            for j in 0..m {
                let y1 = -r + (j as f64 + 0.5) * step;
                sum += y0 * y0 * kernel.value(&[y0, y1, 0.0]);
            }
        }
        let quad = sum * step * step;
        let got = audit::second_moment(kind, 2).unwrap();
        assert!((got - quad).abs() < 2e-5 * got, "{kind}: {got} vs {quad}");
    }
}

// ---------------------------------------------------------------------------------------------
// The command

fn csv_of(coords: &[f64], dim: usize, extra: &[&str], values: &dyn Fn(usize) -> Vec<f64>) -> String {
    let mut header: Vec<&str> = ["x", "y", "z"][..dim].to_vec();
    header.extend_from_slice(extra);
    let mut s = header.join(",") + "\n";
    for (i, c) in coords.chunks(dim).enumerate() {
        let mut cells: Vec<String> = c.iter().map(|v| ryu::Buffer::new().format(*v).to_string()).collect();
        cells.extend(values(i).iter().map(|v| ryu::Buffer::new().format(*v).to_string()));
        s += &cells.join(",");
        s += "\n";
    }
    s
}

/// A particle file with volumes and a field (which the audit ignores).
fn particle_file(dir: &Dir, n: usize, seed: u64) -> (String, ParticleSet, Vec<f64>, f64) {
    let (set, coords, dx) = jittered(n, seed);
    let vol = set.volumes().to_vec();
    let text = csv_of(&coords, 2, &["vol", "f"], &|i| {
        vec![vol[i], coords[2 * i] * coords[2 * i + 1]]
    });
    (dir.write("p.csv", text), set, coords, dx)
}

fn audit_json(args: &[&str], code: i32) -> Value {
    let mut all = vec!["audit", "--json"];
    all.extend_from_slice(args);
    let run = ksph(&all);
    assert_eq!(run.code, Some(code), "ksph {all:?}:\n{}\n{}", run.stdout, run.stderr);
    serde_json::from_str(&run.stdout).expect("stdout is one JSON object")
}

/// The scene behind the documented constant (docs/tradeoff.md, "Auditing a layout"; README.md and
/// docs/stability.md: "the observed constants are below 8"): the 40 × 40 lattice, order 2,
/// Wendland C4, h = 0.05, monomials to degree 3. Its largest observed C was 7.00 on 2026-12-23
/// (debug and release round alike); the test holds the documents' figure, 8, so that a loss of
/// accuracy the bound `n + 4M` would hide (here up to 40× above 7.00) fails.
#[test]
fn the_documented_lattice_keeps_its_observed_constant() {
    let dir = Dir::new("documented-lattice");
    let n = 40;
    let rows: Vec<Vec<f64>> = (0..n * n)
        .map(|t| {
            let (i, j) = (t / n, t % n);
            let q = |v: usize| (v as f64 + 0.5) / n as f64;
            vec![q(i), q(j), 1.0 / (n * n) as f64]
        })
        .collect();
    let p = dir.write("lattice.csv", csv_text(&["x", "y", "vol"], &rows));
    let v = audit_json(
        &[
            "--particles",
            &p,
            "--order",
            "2",
            "--kernel",
            "wendland-c4",
            "--h",
            "0.05",
            "--degree",
            "3",
        ],
        0,
    );
    assert_eq!(
        (v["passed"].as_bool(), v["statuses"]["ok"].as_u64()),
        (Some(true), Some(1600)),
        "{v}"
    );
    let c = v["max_observed_constant"].as_f64().unwrap();
    eprintln!("40 × 40 lattice: largest observed C = {c:.2}");
    assert!(c > 1.0 && c <= 8.0, "largest observed C = {c} (documented: below 8)");
}

#[test]
fn json_report_has_the_keys_and_the_library_numbers() {
    let dir = Dir::new("json");
    let (p, set, coords, dx) = particle_file(&dir, 196, 8);
    let h = 1.8 * dx;
    let hs = format!("{h}");
    let v = audit_json(
        &["--particles", &p, "--order", "2", "--kernel", "wendland-c4", "--h", &hs],
        0,
    );
    for key in [
        "passed",
        "max_scaled_error",
        "targets",
        "failed_targets",
        "rcond",
        "lambda",
        "per_monomial",
        "statuses",
        "moments",
        "tolerance",
    ] {
        assert!(v.get(key).is_some(), "no key {key:?} in {v}");
    }
    assert_eq!(v["passed"], true);
    assert_eq!(v["targets"], 196);
    assert_eq!(v["failed_targets"], 0);
    assert_eq!(v["statuses"]["ok"], 196);
    let names: Vec<&str> = v["per_monomial"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["monomial"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["1", "x", "y", "xx", "xy", "yy"]);
    let derivs: Vec<&String> = v["per_monomial"][0]["errors"].as_object().unwrap().keys().collect();
    assert_eq!(derivs.len(), 6, "{derivs:?}");
    // The same audit through the library: the same numbers (the CSV round-trips every f64).
    let approx = Approximator::new(&set, Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(h))).unwrap();
    let lib = audit::audit(&approx, &coords, &AuditOptions::default()).unwrap();
    assert_eq!(v["max_scaled_error"].as_f64().unwrap(), lib.max_scaled_error());
    let rc = lib.rcond().unwrap();
    for (key, want) in [("min", rc.min), ("median", rc.median), ("max", rc.max)] {
        assert_eq!(v["rcond"][key].as_f64().unwrap(), want, "rcond {key}");
    }
    assert!(rc.min <= rc.median && rc.median <= rc.max);
    let worst = v["rcond"]["worst"].as_array().unwrap();
    assert_eq!(worst.len(), 5);
    assert_eq!(worst[0]["rcond"].as_f64().unwrap(), rc.min);
    assert_eq!(
        v["moments"]["mu2"].as_f64().unwrap(),
        audit::second_moment(KernelKind::WendlandC4, 2).unwrap()
    );
    assert_eq!(
        v["moments"]["zeroth"]["max"].as_f64().unwrap(),
        lib.zeroth_moment_defects().unwrap().max
    );
    // A pass means every error is within its own target's tolerance.
    assert!(lib.targets.iter().all(|t| t.max_scaled_error <= t.tolerance));
    assert!(lib.max_scaled_error() > 0.0 && lib.max_scaled_error() < 1e-12);
}

#[test]
fn exit_statuses_pass_fail_and_strict() {
    let dir = Dir::new("exit");
    let (p, _, _, dx) = particle_file(&dir, 144, 2);
    let hs = format!("{}", 2.0 * dx);
    let base = ["--particles", &p, "--order", "2", "--kernel", "wendland-c2", "--h", &hs];
    // C = 0: any rounding error fails, so the failure path is reached with a correct library.
    let mut args = base.to_vec();
    args.extend_from_slice(&["--constant", "0"]);
    let v = audit_json(&args, 1);
    assert_eq!(v["passed"], false);
    assert!(v["failed_targets"].as_u64().unwrap() > 0);
    assert_eq!(v["tolerance"]["constant"], 0.0);
    let f = &v["failures"][0];
    assert!(
        f["max_scaled_error"].as_f64().unwrap() > 0.0 && f["monomial"].is_string(),
        "{f}"
    );
    let mut all = vec!["audit"];
    all.extend_from_slice(&args);
    let run = ksph(&all);
    assert_eq!(run.code, Some(1));
    assert!(run.stdout.contains("reproduction: FAILED at"), "{}", run.stdout);

    // A target far outside the layout has no neighbours: counted, not a failure, unless --strict.
    let t = dir.write("t.csv", "x,y\n0.5,0.5\n0.0,1.0\n5,5\n");
    let mut args = base.to_vec();
    args.extend_from_slice(&["--targets", &t]);
    let v = audit_json(&args, 0);
    assert_eq!(v["targets"], 3);
    assert_eq!(v["statuses"]["ok"], 2);
    assert_eq!(v["statuses"]["too_few_neighbors"], 1);
    assert_eq!(v["not_ok_targets"], 1);
    assert_eq!(v["failed_targets"], 0);
    assert_eq!(
        v["rcond"]["worst"][0]["target"], 2,
        "the target with no system comes first"
    );
    args.push("--strict");
    audit_json(&args, 1);
}

/// 100 particles on the line y = x/2 in 2-D: at order 1 no target has a nonsingular system
/// (the moments of a line cannot tell y from x), so every target is ill_conditioned or
/// too_few_neighbors and the audit has nothing to check.
fn colinear_file(dir: &Dir) -> (String, ParticleSet, Vec<f64>) {
    let coords: Vec<f64> = (0..100)
        .flat_map(|i| {
            let x = i as f64 / 99.0;
            [x, 0.5 * x]
        })
        .collect();
    let set = ParticleSet::new(2, &coords)
        .unwrap()
        .with_volumes(vec![0.01; 100])
        .unwrap();
    let text = csv_of(&coords, 2, &["vol"], &|_| vec![0.01]);
    (dir.write("line.csv", text), set, coords)
}

#[test]
fn an_audit_that_checks_nothing_does_not_pass() {
    let dir = Dir::new("nothing");
    let (p, _, _) = colinear_file(&dir);
    let base = [
        "audit",
        "--particles",
        &p,
        "--order",
        "1",
        "--kernel",
        "wendland-c2",
        "--h",
        "0.05",
    ];
    let run = ksph(&base);
    assert_eq!(run.code, Some(1), "{}\n{}", run.stdout, run.stderr);
    assert!(!run.stdout.contains("PASSED"), "{}", run.stdout);
    let verdict = run
        .stdout
        .lines()
        .find(|l| l.starts_with("reproduction: "))
        .unwrap_or_else(|| panic!("no verdict line in\n{}", run.stdout));
    assert!(
        verdict.contains("NOT CHECKED") && verdict.contains("checked 0 of 100 targets"),
        "{verdict}"
    );
    assert!(verdict.contains("ill_conditioned"), "{verdict}");
    let mut args = base[1..].to_vec();
    let v = audit_json(&args, 1);
    assert_eq!(v["passed"], false);
    assert_eq!(v["verdict"], "nothing_checked");
    assert_eq!(v["checked_targets"], 0);
    assert_eq!(v["not_ok_targets"], 100);
    assert_eq!(v["failed_targets"], 0);
    args.push("--strict");
    audit_json(&args, 1);
}

#[test]
fn a_partly_checkable_audit_reports_the_count() {
    let dir = Dir::new("partly");
    let (p, _, coords, dx) = particle_file(&dir, 100, 5);
    // 80 targets at particles, then 20 far outside the layout (no neighbours).
    let mut t = String::from("x,y\n");
    for c in coords.chunks(2).take(80) {
        t += &format!(
            "{},{}\n",
            ryu::Buffer::new().format(c[0]),
            ryu::Buffer::new().format(c[1])
        );
    }
    for i in 0..20 {
        t += &format!("{},5\n", 5 + i);
    }
    let t = dir.write("t.csv", t);
    let hs = format!("{}", 2.0 * dx);
    let base = [
        "audit",
        "--particles",
        &p,
        "--targets",
        &t,
        "--order",
        "2",
        "--kernel",
        "wendland-c4",
        "--h",
        &hs,
    ];
    let run = ksph(&base);
    assert_eq!(run.code, Some(0), "{}\n{}", run.stdout, run.stderr);
    let verdict = run.stdout.lines().find(|l| l.starts_with("reproduction: ")).unwrap();
    assert!(
        verdict
            .starts_with("reproduction: PASSED on 80 of 100 targets; 20 could not be checked (20 too_few_neighbors)"),
        "{verdict}"
    );
    let mut args = base[1..].to_vec();
    let v = audit_json(&args, 0);
    assert_eq!(v["passed"], true);
    assert_eq!(v["verdict"], "passed_partly");
    assert_eq!(
        (v["targets"].as_u64(), v["checked_targets"].as_u64()),
        (Some(100), Some(80))
    );
    assert_eq!(v["not_ok_targets"], 20);
    let mut strict = args.clone();
    strict.push("--strict");
    audit_json(&strict, 1);
    // A failure among the checked targets says how many were checked and how many were not.
    args.extend_from_slice(&["--constant", "0"]);
    let v = audit_json(&args, 1);
    assert_eq!(v["verdict"], "failed");
    assert_eq!(v["passed"], false);
    let failed = v["failed_targets"].as_u64().unwrap();
    assert!(failed > 0 && failed <= 80, "{failed}");
    let mut text = vec!["audit"];
    text.extend_from_slice(&args);
    let run = ksph(&text);
    assert_eq!(run.code, Some(1));
    let verdict = run.stdout.lines().find(|l| l.starts_with("reproduction: ")).unwrap();
    assert_eq!(
        verdict,
        format!("reproduction: FAILED at {failed} of 80 ok targets; 20 could not be checked (20 too_few_neighbors):")
    );
}

/// The library says what was checked, so that no caller has to work it out from the statuses.
#[test]
fn the_verdict_counts_the_checked_targets() {
    let dir = Dir::new("verdict");
    let (_, line, line_coords) = colinear_file(&dir);
    let approx = Approximator::new(&line, Config::new(KernelKind::WendlandC2, 1, Smoothing::Fixed(0.05))).unwrap();
    let a = audit::audit(&approx, &line_coords, &AuditOptions::default()).unwrap();
    assert_eq!(a.verdict(), Verdict::NothingChecked { targets: 100 });
    assert!(!a.passed() && !a.verdict().passed());
    assert_eq!(
        (a.checked_targets(), a.unchecked_targets(), a.failed_targets()),
        (0, 100, 0)
    );
    assert!(
        a.targets
            .iter()
            .all(|t| matches!(t.status, Status::IllConditioned | Status::TooFewNeighbours))
    );
    // No targets at all: nothing checked either.
    let none = audit::audit(&approx, &[], &AuditOptions::default()).unwrap();
    assert_eq!(none.verdict(), Verdict::NothingChecked { targets: 0 });
    assert!(!none.passed());

    let (set, coords, dx) = jittered(100, 5);
    let approx = Approximator::new(&set, Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(2.0 * dx))).unwrap();
    let mut targets = coords[..160].to_vec();
    targets.extend((0..20).flat_map(|i| [5.0 + i as f64, 5.0]));
    let a = audit::audit(&approx, &targets, &AuditOptions::default()).unwrap();
    assert_eq!(
        a.verdict(),
        Verdict::PassedPartly {
            checked: 80,
            unchecked: 20
        }
    );
    assert!(a.passed() && !a.verdict().passed_everywhere());
    let a = audit::audit(&approx, &coords, &AuditOptions::default()).unwrap();
    assert_eq!(a.verdict(), Verdict::Passed);
    assert!(a.verdict().passed_everywhere());
    let strict = AuditOptions {
        degree: None,
        constant: Some(0.0),
    };
    let a = audit::audit(&approx, &targets, &strict).unwrap();
    let failed = a.failed_targets();
    assert!(failed > 0);
    assert_eq!(
        a.verdict(),
        Verdict::Failed {
            failed,
            checked: 80,
            unchecked: 20
        }
    );
    assert!(!a.passed());
    for (v, name) in [
        (Verdict::Passed, "passed"),
        (
            Verdict::PassedPartly {
                checked: 1,
                unchecked: 1,
            },
            "passed_partly",
        ),
        (
            Verdict::Failed {
                failed: 1,
                checked: 1,
                unchecked: 0,
            },
            "failed",
        ),
        (Verdict::NothingChecked { targets: 3 }, "nothing_checked"),
    ] {
        assert_eq!(v.name(), name);
    }
}

/// A `.vtu` file read back with an XML reader of its own (roxmltree) and the base64 crate: the
/// `DataArray`s by name (the points' array is named `points` here), each decoded from inline
/// binary data (a UInt64 byte count, then the little-endian values) to f64.
struct Vtu {
    number_of_points: usize,
    number_of_cells: usize,
    /// `(parent element, name, type, components, values)`.
    arrays: Vec<(String, String, String, usize, Vec<f64>)>,
}

impl Vtu {
    fn read(path: &str) -> Vtu {
        use base64::Engine;
        let text = std::fs::read_to_string(path).unwrap();
        let doc = roxmltree::Document::parse(&text).expect("the .vtu is well-formed XML");
        let root = doc.root_element();
        assert_eq!(root.tag_name().name(), "VTKFile");
        for (key, want) in [
            ("type", "UnstructuredGrid"),
            ("version", "1.0"),
            ("byte_order", "LittleEndian"),
            ("header_type", "UInt64"),
        ] {
            assert_eq!(root.attribute(key), Some(want), "VTKFile {key}");
        }
        let grid = root.first_element_child().unwrap();
        assert_eq!(grid.tag_name().name(), "UnstructuredGrid");
        let pieces: Vec<_> = grid.children().filter(|n| n.is_element()).collect();
        assert_eq!(pieces.len(), 1, "one piece");
        let piece = pieces[0];
        assert_eq!(piece.tag_name().name(), "Piece");
        let count = |key: &str| piece.attribute(key).unwrap().parse::<usize>().unwrap();
        let mut arrays = Vec::new();
        for node in piece.descendants().filter(|n| n.has_tag_name("DataArray")) {
            let parent = node.parent_element().unwrap().tag_name().name().to_string();
            assert_eq!(node.attribute("format"), Some("binary"));
            let kind = node.attribute("type").unwrap().to_string();
            let components: usize = node.attribute("NumberOfComponents").unwrap().parse().unwrap();
            let name = node
                .attribute("Name")
                .unwrap_or(if parent == "Points" { "points" } else { "" })
                .to_string();
            let bytes = base64::engine::general_purpose::STANDARD
                .decode(node.text().unwrap_or("").trim())
                .expect("base64");
            let (header, data) = bytes.split_at(8);
            assert_eq!(
                u64::from_le_bytes(header.try_into().unwrap()) as usize,
                data.len(),
                "{name}: the header counts the bytes"
            );
            let values: Vec<f64> = match kind.as_str() {
                "Float64" => data
                    .chunks_exact(8)
                    .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
                    .collect(),
                "Int32" => data
                    .chunks_exact(4)
                    .map(|c| f64::from(i32::from_le_bytes(c.try_into().unwrap())))
                    .collect(),
                "UInt64" => data
                    .chunks_exact(8)
                    .map(|c| u64::from_le_bytes(c.try_into().unwrap()) as f64)
                    .collect(),
                "UInt8" => data.iter().map(|&b| f64::from(b)).collect(),
                other => panic!("{name}: unexpected type {other}"),
            };
            arrays.push((parent, name, kind, components, values));
        }
        Vtu {
            number_of_points: count("NumberOfPoints"),
            number_of_cells: count("NumberOfCells"),
            arrays,
        }
    }

    /// The values of the array `name` under `parent`, checking its type and components.
    fn array(&self, parent: &str, name: &str, kind: &str, components: usize) -> &[f64] {
        let (_, _, k, c, v) = self
            .arrays
            .iter()
            .find(|a| a.0 == parent && a.1 == name)
            .unwrap_or_else(|| panic!("no {parent} array {name}"));
        assert_eq!((k.as_str(), *c), (kind, components), "{parent} {name}");
        v
    }
}

#[test]
fn vtu_file_parses_back_with_the_per_target_figures() {
    let dir = Dir::new("vtu");
    let (p, set, coords, dx) = particle_file(&dir, 100, 6);
    let out = dir.path("a.vtu");
    let hs = format!("{}", 1.7 * dx);
    let run = ksph(&[
        "audit",
        "--particles",
        &p,
        "--order",
        "1",
        "--kernel",
        "gaussian",
        "--h",
        &hs,
        "--vtu",
        &out,
    ]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    let approx = Approximator::new(&set, Config::new(KernelKind::Gaussian, 1, Smoothing::Fixed(1.7 * dx))).unwrap();
    let lib = audit::audit(&approx, &coords, &AuditOptions::default()).unwrap();

    let vtu = Vtu::read(&out);
    assert_eq!((vtu.number_of_points, vtu.number_of_cells), (100, 100));
    let points = vtu.array("Points", "points", "Float64", 3);
    assert_eq!(points.len(), 3 * 100);
    for (t, c) in coords.chunks(2).enumerate() {
        assert_eq!(&points[3 * t..3 * t + 3], &[c[0], c[1], 0.0]);
    }
    // One vertex cell (VTK type 1) per target.
    let ids: Vec<f64> = (0..100).map(f64::from).collect();
    assert_eq!(vtu.array("Cells", "connectivity", "UInt64", 1), ids);
    let ends: Vec<f64> = (1..=100).map(f64::from).collect();
    assert_eq!(vtu.array("Cells", "offsets", "UInt64", 1), ends);
    assert_eq!(vtu.array("Cells", "types", "UInt8", 1), [1.0; 100]);

    let t = &lib.targets;
    let f64s = |name: &str| vtu.array("PointData", name, "Float64", 1).to_vec();
    let i32s = |name: &str| vtu.array("PointData", name, "Int32", 1).to_vec();
    assert_eq!(f64s("rcond"), t.iter().map(|r| r.rcond).collect::<Vec<_>>());
    assert_eq!(f64s("scale"), t.iter().map(|r| r.scale).collect::<Vec<_>>());
    assert_eq!(
        f64s("max_scaled_error"),
        t.iter().map(|r| r.max_scaled_error).collect::<Vec<_>>()
    );
    assert_eq!(
        f64s("observed_constant"),
        t.iter().map(|r| r.observed_constant()).collect::<Vec<_>>()
    );
    assert_eq!(
        f64s("moment0_defect"),
        t.iter().map(|r| r.moments.zeroth_defect()).collect::<Vec<_>>()
    );
    assert_eq!(
        f64s("moment1_defect"),
        t.iter().map(|r| r.moments.first_defect()).collect::<Vec<_>>()
    );
    assert_eq!(
        f64s("moment2_defect"),
        t.iter()
            .map(|r| r.moments.second_defect(lib.mu2, 2))
            .collect::<Vec<_>>()
    );
    assert_eq!(
        i32s("neighbours"),
        t.iter().map(|r| r.neighbours as f64).collect::<Vec<_>>()
    );
    assert!(i32s("status").iter().all(|&s| s == 0.0));
    assert!(i32s("failed").iter().all(|&s| s == 0.0));
    // The point data is exactly these eleven arrays, in this order (lambda: tests/trust.rs).
    let names: Vec<&str> = vtu
        .arrays
        .iter()
        .filter(|a| a.0 == "PointData")
        .map(|a| a.1.as_str())
        .collect();
    assert_eq!(
        names,
        [
            "status",
            "rcond",
            "lambda",
            "neighbours",
            "scale",
            "max_scaled_error",
            "observed_constant",
            "failed",
            "moment0_defect",
            "moment1_defect",
            "moment2_defect"
        ]
    );
}

#[test]
fn vtu_statuses_of_targets_that_could_not_be_checked() {
    // A far target has no neighbours: status 1 (too_few_neighbors), no system (rcond 0). The file
    // name's extension is matched without regard to case.
    let dir = Dir::new("vtustatus");
    let (p, _, _, dx) = particle_file(&dir, 100, 6);
    let t = dir.write("t.csv", "x,y\n0.5,0.5\n9,9\n0.25,0.75\n");
    let out = dir.path("b.VTU");
    let hs = format!("{}", 1.7 * dx);
    let run = ksph(&[
        "audit",
        "--particles",
        &p,
        "--targets",
        &t,
        "--order",
        "1",
        "--kernel",
        "gaussian",
        "--h",
        &hs,
        "--vtu",
        &out,
    ]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    let vtu = Vtu::read(&out);
    assert_eq!((vtu.number_of_points, vtu.number_of_cells), (3, 3));
    assert_eq!(vtu.array("PointData", "status", "Int32", 1), [0.0, 1.0, 0.0]);
    assert_eq!(vtu.array("PointData", "neighbours", "Int32", 1)[1], 0.0);
    assert_eq!(vtu.array("PointData", "rcond", "Float64", 1)[1], 0.0);
    assert_eq!(
        vtu.array("Points", "points", "Float64", 3),
        [0.5, 0.5, 0.0, 9.0, 9.0, 0.0, 0.25, 0.75, 0.0]
    );
}

/// `cargo build` warned that code in nom 3 and quick-xml 0.22 (pulled in by vtkio 0.6) will be
/// rejected by a future Rust: none of them may come back into the workspace's lock file. (nom 7,
/// which bindgen builds MPI's bindings with under the feature `mpi`, draws no such warning.)
#[test]
fn no_dependency_with_future_incompatible_code() {
    let lock = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../Cargo.lock")).unwrap();
    let mut packages = Vec::new();
    let mut name = None;
    for line in lock.lines() {
        if let Some(n) = line.strip_prefix("name = ") {
            name = Some(n.trim_matches('"').to_string());
        } else if let (Some(v), Some(n)) = (line.strip_prefix("version = "), name.take()) {
            packages.push((n, v.trim_matches('"').to_string()));
        }
    }
    assert!(packages.iter().any(|(n, _)| n == "ksph-cli"), "read the lock file");
    for (n, v) in &packages {
        assert!(n != "vtkio", "{n} {v} is in Cargo.lock");
        if n == "nom" {
            let major: u32 = v.split('.').next().unwrap().parse().unwrap();
            assert!(major >= 7, "nom {v} is in Cargo.lock");
        }
        if n == "quick-xml" {
            let minor: u32 = v.split('.').nth(1).unwrap().parse().unwrap();
            assert!(v.starts_with("0.") && minor >= 30, "quick-xml {v} is in Cargo.lock");
        }
    }
}

#[test]
fn svg_map_for_2d_layouts_only() {
    let dir = Dir::new("map");
    let (p, _, _, dx) = particle_file(&dir, 121, 1);
    let hs = format!("{}", 2.0 * dx);
    let svg = dir.path("m.svg");
    let run = ksph(&[
        "audit",
        "--particles",
        &p,
        "--order",
        "2",
        "--kernel",
        "wendland-c4",
        "--h",
        &hs,
        "--plot",
        &svg,
    ]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"));
    for title in [
        "|Σ K ΔΩ − 1|",
        "|Σ (x_j − x) K ΔΩ| / h",
        "max |m₂ − μ₂ I| / μ₂",
        "rcond = 1/κ₁(Â)",
        "Λ̂ = max_α H^|α| Σ_j |φ_αj|",
    ] {
        assert!(text.contains(title), "{title:?} missing");
    }
    // One square per target per panel, at least.
    assert!(text.matches("<rect").count() >= 5 * 121);
    let p1 = dir.write("p1.csv", "x,vol\n0,0.1\n0.1,0.1\n0.2,0.1\n0.3,0.1\n");
    let run = ksph(&[
        "audit",
        "--particles",
        &p1,
        "--order",
        "1",
        "--kernel",
        "gaussian",
        "--h",
        "0.1",
        "--plot",
        &svg,
    ]);
    assert_rejected(&run, &["--plot", "2-D particles only", "1-D"]);
}

#[test]
fn bad_input_gets_the_same_messages_as_approx() {
    let dir = Dir::new("badaudit");
    let (p, _, _, _) = particle_file(&dir, 49, 3);
    let bad_cell = dir.write("bad.csv", "x,y,vol\n0,0,1\n0.5,abc,1\n");
    let missing = dir.path("missing.csv");
    let cases: Vec<Vec<&str>> = vec![
        vec![
            "--particles",
            &missing,
            "--order",
            "1",
            "--kernel",
            "gaussian",
            "--h",
            "0.1",
        ],
        vec![
            "--particles",
            &bad_cell,
            "--order",
            "1",
            "--kernel",
            "gaussian",
            "--h",
            "0.1",
        ],
        vec!["--particles", &p, "--order", "1", "--kernel", "gauss", "--h", "0.1"],
        vec![
            "--particles",
            &p,
            "--order",
            "3",
            "--kernel",
            "cubic-spline",
            "--h",
            "0.1",
        ],
        vec!["--particles", &p, "--order", "1", "--kernel", "gaussian", "--h", "-1"],
        vec![
            "--particles",
            &p,
            "--order",
            "2",
            "--kernel",
            "gaussian",
            "--neighbors",
            "4",
        ],
        vec!["--particles", &p, "--order", "1", "--kernel", "gaussian"],
        vec![
            "--particles",
            &p,
            "--order",
            "1",
            "--kernel",
            "gaussian",
            "--h",
            "0.1",
            "--rcond-min",
            "2",
        ],
    ];
    for args in cases {
        let mut a = vec!["audit"];
        a.extend_from_slice(&args);
        let audit_run = ksph(&a);
        a[0] = "approx";
        let approx_run = ksph(&a);
        assert_rejected(&audit_run, &[]);
        assert_eq!(
            audit_run.stderr, approx_run.stderr,
            "audit and approx differ on {args:?}"
        );
    }
    assert_rejected(
        &ksph(&[
            "audit",
            "--particles",
            &bad_cell,
            "--order",
            "1",
            "--kernel",
            "gaussian",
            "--h",
            "0.1",
        ]),
        &["bad.csv, line 3, column 2 (y)", "\"abc\" is not a number"],
    );
    let base = [
        "audit",
        "--particles",
        &p,
        "--order",
        "1",
        "--kernel",
        "gaussian",
        "--h",
        "0.2",
    ];
    for (extra, needles) in [
        (vec!["--vtu", "out.txt"], vec!["--vtu out.txt", ".vtu"]),
        (vec!["--constant", "-1"], vec!["--constant -1", "≥ 0"]),
        (vec!["--degree", "11"], vec!["--degree 11", "up to degree 10"]),
    ] {
        let mut a = base.to_vec();
        a.extend_from_slice(&extra);
        assert_rejected(&ksph(&a), &needles);
    }
}

// ---------------------------------------------------------------------------------------------
// Property tests on the exported layout strategies

#[test]
fn layout_cases_are_what_they_say() {
    let mut runner = proptest::test_runner::TestRunner::new(replay::proptest_config(file!(), 32, 0));
    runner
        .run(&particle_layout(2, 20..200, -4.0..4.0), |case: LayoutCase| {
            let pts = case.points();
            let vols = case.volumes();
            prop_assert_eq!(pts.len(), vols.len());
            for p in &pts {
                for i in 0..2 {
                    let u = (p[i] - case.origin[i]) / case.scale;
                    prop_assert!((-1e-9..=1.0 + 1e-9).contains(&u), "{:?}", p);
                }
            }
            let total: f64 = vols.iter().sum();
            let area = case.scale * case.scale;
            if case.uneven_volumes {
                prop_assert!(total > 0.4 * area && total < 2.1 * area);
            } else {
                prop_assert!((total - area).abs() < 1e-12 * area);
            }
            prop_assert!(vols.iter().all(|&v| v > 0.0));
            Ok(())
        })
        .unwrap();
}

/// A guard on `ksph audit`'s largest observed C on the random layouts below. Thirteen runs of 28
/// cases on 2026-12-23 gave maxima of 4.0 to 20.8, the large ones on 1-D order-4 Gaussian
/// lattices up to 2e4 from the origin, where `n + 4M ≈ 30–45` is itself the tighter limit
/// (above the "below 8" of the forward-error study, README and docs/stability.md). So the guard is about three times the
/// measured maximum, 64: it binds where `n + 4M` exceeds 64 (2-D from order 2, 3-D), whose
/// maxima were below 6, and fails a 30× loss of accuracy there.
const AUDIT_C_OBSERVED: f64 = 64.0;

/// Any layout, kernel, order, spacing and coordinate magnitude passes the audit: polynomial
/// reproduction holds wherever a target is ok (docs/method.md §3), with an observed constant
/// below [`AUDIT_C_OBSERVED`].
#[test]
fn audit_passes_on_random_layouts() {
    let worst = std::cell::Cell::new(0.0f64);
    for (dim, count, orders, cases) in [(1, 20..80, 0..=4, 12), (2, 60..220, 0..=3, 12), (3, 150..300, 0..=2, 4)] {
        let mut runner = proptest::test_runner::TestRunner::new(replay::proptest_config(file!(), cases, 0));
        runner
            .run(&consistency_case(dim, count, -5.0..5.0, orders, 1.3..2.2), |case| {
                let particles = case.layout.particle_set();
                let approx = Approximator::new(&particles, case.config()).unwrap();
                let coords = case.layout.coords();
                let report = audit::audit(&approx, &coords, &AuditOptions::default()).unwrap();
                let ok = report.status_counts()[0].1;
                prop_assert!(
                    report.passed(),
                    "{:?}: {} of {ok} ok targets failed, max observed C {:.1}",
                    case,
                    report.failed_targets(),
                    report.max_observed_constant()
                );
                prop_assert!(report.targets.iter().all(|t| t.status != Status::NonFinite));
                // The constant observed, far below the bound's n + 4M, is guarded too.
                worst.set(worst.get().max(report.max_observed_constant()));
                prop_assert!(
                    report.max_observed_constant() <= AUDIT_C_OBSERVED,
                    "{:?}: observed C = {:.2} above {AUDIT_C_OBSERVED}",
                    case,
                    report.max_observed_constant()
                );
                Ok(())
            })
            .unwrap();
    }
    eprintln!("random layouts: largest observed C = {:.2}", worst.get());
}
