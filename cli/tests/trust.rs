//! Issue 10 on the command line, each against the library call behind it, bit for bit: the
//! amplification indicator Λ̂ (`ksph approx`'s `lambda` column, `--lambda-max`, the status
//! `unstable_stencil`), the adaptive support (`--support adaptive`, the `h_used` column) and
//! refinement against the data (`--refine data`); and Λ̂ in `ksph audit` (distribution, worst
//! targets, the `.vtu` field, the map) and `ksph tradeoff` (median and max, status counts).

use crate::common::{EPS, c_reproduction, condition};
use crate::util::*;
use ksph::kernel::{Kernel, KernelKind};
use ksph::scene::{self, Layout, TestFunction};
use ksph::system::default_lambda_max;
use ksph::{Approximator, Config, Evaluation, Method, ParticleSet, Refinement, Request, Smoothing, Stencils, Support};
use serde_json::Value;

// ---------------------------------------------------------------------------------------------
// Scenes and the comparison with the library

/// A jittered 12 × 12 lattice in the unit square, volumes Δx², fields `f` (Franke) and
/// `g = sin 3x cos 2y`, as a file and as the library's particle set.
struct Scene {
    path: String,
    set: ParticleSet,
    coords: Vec<f64>,
    fields: Vec<Vec<f64>>,
    dx: f64,
}

impl Scene {
    fn new(dir: &Dir) -> Scene {
        let (pts, dx) = scene::layout(Layout::Jittered, 2, 144, 7);
        let f: Vec<f64> = pts.iter().map(|p| TestFunction::Franke.value(p, 2)).collect();
        let g: Vec<f64> = pts.iter().map(|p| (3.0 * p[0]).sin() * (2.0 * p[1]).cos()).collect();
        let rows: Vec<Vec<f64>> = pts
            .iter()
            .enumerate()
            .map(|(i, p)| vec![p[0], p[1], dx * dx, f[i], g[i]])
            .collect();
        let coords: Vec<f64> = pts.iter().flat_map(|p| [p[0], p[1]]).collect();
        let set = ParticleSet::new(2, &coords)
            .unwrap()
            .with_volumes(vec![dx * dx; pts.len()])
            .unwrap();
        Scene {
            path: dir.write("p.csv", csv_text(&["x", "y", "vol", "f", "g"], &rows)),
            set,
            coords,
            fields: vec![f, g],
            dx,
        }
    }

    fn evaluate(&self, config: Config) -> Evaluation {
        let fields: Vec<&[f64]> = self.fields.iter().map(Vec::as_slice).collect();
        Approximator::new(&self.set, config)
            .unwrap()
            .evaluate(&self.coords, &fields)
            .unwrap()
    }
}

/// The cell the command writes for a number the library returned: shortest round trip, empty
/// where there is none or it is not finite.
fn cell(v: Option<f64>) -> String {
    v.filter(|v| v.is_finite()).map(fmt).unwrap_or_default()
}

/// Every cell of `t` is what the library's `eval` says, text for text: each kept derivative of
/// each of `fields` (named by [`ksph::MultiIndex::column_name`]), `rcond`, `lambda`, `h_used`
/// when the table has it (`Evaluation::scale`), and `status`; `lambda` sits right after `rcond`.
#[track_caller]
fn assert_table_is(t: &Table, eval: &Evaluation, fields: &[&str], what: &str) {
    assert_eq!(t.rows.len(), eval.len(), "{what}: rows");
    assert_eq!(t.col("lambda"), t.col("rcond") + 1, "{what}: lambda follows rcond");
    assert_eq!(t.header.last().map(String::as_str), Some("status"), "{what}");
    let h_used = t.header.iter().any(|h| h == "h_used");
    for r in 0..eval.len() {
        for (i, alpha) in eval.derivatives().iter().enumerate() {
            for (field, name) in fields.iter().enumerate() {
                let column = alpha.column_name(name);
                assert_eq!(
                    t.cell(r, &column),
                    cell(eval.get(r, field, i)),
                    "{what}: row {r} {column}"
                );
            }
        }
        assert_eq!(t.cell(r, "rcond"), cell(eval.rcond(r)), "{what}: row {r} rcond");
        assert_eq!(t.cell(r, "lambda"), cell(eval.lambda(r)), "{what}: row {r} lambda");
        if h_used {
            assert_eq!(t.cell(r, "h_used"), fmt(eval.scale(r)), "{what}: row {r} h_used");
        }
        assert_eq!(t.status(r), eval.status(r).name(), "{what}: row {r} status");
    }
}

/// `ksph approx` on `args`, exit status `code`: the table and stderr.
fn approx_run(args: &[&str], code: i32) -> (Table, String) {
    let mut all = vec!["approx"];
    all.extend_from_slice(args);
    let run = ksph(&all);
    assert_eq!(run.code, Some(code), "ksph {all:?}:\n{}", run.stderr);
    (Table::parse(&run.stdout), run.stderr)
}

// ---------------------------------------------------------------------------------------------
// The lambda column

/// With `--lambda`, the `lambda` column is `Evaluation::lambda` of `Config::amplification(true)`
/// to the bit on every corrected path the command can take: the fused pipeline (`--h`), the
/// per-target path (`--neighbors`), the reference path (order 5 is not generated in 2-D by
/// default) and a `--derivs` subset. Where the value is kept, Λ̂ ≥ Σ_j |φ_0j| ≥ |Σ_j φ_0j| = 1 up
/// to the reproduction error of the constant 1, which is at most (n + 4M) ε κ₁ (docs/method.md
/// §3, κ₁ = 1/rcond): a lambda below that is wrong whatever the library says. Without `--lambda`
/// (and always with plain SPH, which `--lambda` does not take) the whole table is the library's
/// default evaluation, which computes no Λ̂: the column is empty and the other cells are those of
/// the `--lambda` run wherever that run is ok.
#[test]
fn lambda_column_is_the_librarys_on_every_path() {
    let dir = Dir::new("lambda");
    let s = Scene::new(&dir);
    let h = 1.5 * s.dx;
    let hs = fmt(h);
    let gradient: Request = "gradient".parse().unwrap();
    let c4 = KernelKind::WendlandC4;
    let cases: Vec<(Vec<&str>, Config, bool)> = vec![
        (
            vec!["--order", "2", "--kernel", "wendland-c4", "--h", &hs],
            Config::new(c4, 2, Smoothing::Fixed(h)),
            true,
        ),
        (
            vec!["--order", "3", "--kernel", "gaussian", "--neighbors", "20"],
            Config::new(KernelKind::Gaussian, 3, Smoothing::Adaptive { neighbours: 20 }),
            true,
        ),
        (
            vec!["--order", "2", "--kernel", "wendland-c4", "--h", &hs, "--plain"],
            Config::new(c4, 2, Smoothing::Fixed(h)).method(Method::PlainSph),
            false,
        ),
        (
            vec!["--order", "5", "--kernel", "gaussian", "--h", &hs],
            Config::new(KernelKind::Gaussian, 5, Smoothing::Fixed(h)),
            true,
        ),
        (
            vec![
                "--order",
                "2",
                "--kernel",
                "wendland-c4",
                "--h",
                &hs,
                "--derivs",
                "gradient",
            ],
            gradient.config(c4, Some(2), Smoothing::Fixed(h), 2).unwrap(),
            false,
        ),
    ];
    for (flags, config, value_kept) in cases {
        let mut args = vec!["--particles", s.path.as_str()];
        args.extend_from_slice(&flags);
        let what = format!("{flags:?}");
        // Λ̂ is on by default for the corrected method (issue 22): `--no-lambda` is the run
        // without it, which plain SPH is by default.
        let plain = config.method == Method::PlainSph;
        let mut off_args = args.clone();
        if !plain {
            off_args.push("--no-lambda");
        }
        let (off, _) = approx_run(&off_args, 0);
        assert_table_is(&off, &s.evaluate(config.clone().amplification(false)), &["f", "g"], &what);
        assert!(
            (0..off.rows.len()).all(|r| off.cell(r, "lambda").is_empty() && off.status(r) != "unstable_stencil"),
            "{what}: Λ̂ with --no-lambda"
        );
        if plain {
            continue;
        }
        // The default run is the `--lambda` run.
        let (default, _) = approx_run(&args, 0);
        assert_table_is(&default, &s.evaluate(config.clone()), &["f", "g"], &format!("{what} (default)"));
        args.push("--lambda");
        let (t, _) = approx_run(&args, 0);
        assert_eq!(t.rows, default.rows, "{what}: --lambda is the default");
        let config = config.amplification(true);
        let eval = s.evaluate(config.clone());
        let what = format!("{what} --lambda");
        assert_table_is(&t, &eval, &["f", "g"], &what);
        // Λ̂ only adds its column and its judgement: a target it passes keeps every other cell.
        let lambda = t.col("lambda");
        for r in 0..t.rows.len() {
            if t.status(r) == "unstable_stencil" {
                assert_eq!(off.status(r), "ok", "{what}: row {r}");
                continue;
            }
            let mut without = t.rows[r].clone();
            without[lambda].clear();
            assert_eq!(without, off.rows[r], "{what}: row {r}");
        }
        let with_lambda = (0..eval.len()).filter(|&r| !t.cell(r, "lambda").is_empty()).count();
        assert!(
            with_lambda > eval.len() / 2,
            "{what}: only {with_lambda} targets have a lambda"
        );
        if !value_kept {
            continue;
        }
        let m = ksph::multi_index::count(2, config.order);
        for r in (0..eval.len()).filter(|&r| t.status(r) == "ok") {
            let floor = 1.0 - c_reproduction(eval.neighbour_count(r), m) * EPS / t.num(r, "rcond");
            assert!(
                t.num(r, "lambda") >= floor,
                "{what}: row {r} lambda {} < {floor}",
                t.num(r, "lambda")
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The error estimate (issue 22)

/// Every written column has its `_err` column, after all the value columns and in their order,
/// holding `Evaluation::error_estimate` (a sum's: its parts' summed) text for text, and
/// `fit_ratio` follows `lambda` with `Evaluation::fit_ratio`; `--no-lambda` empties the top-order
/// estimates only. Through the pipeline (`--h`) and the per-target path (`--neighbors`), a
/// `--derivs` subset with the Laplacian.
#[test]
fn error_estimate_columns_are_the_librarys() {
    let dir = Dir::new("estimate");
    let s = Scene::new(&dir);
    let h = 1.5 * s.dx;
    let hs = fmt(h);
    let c4 = KernelKind::WendlandC4;
    let request: Request = "value,gradient,laplacian".parse().unwrap();
    let cases: Vec<(Vec<&str>, Config)> = vec![
        (vec!["--order", "2", "--kernel", "wendland-c4", "--h", &hs], Config::new(c4, 2, Smoothing::Fixed(h))),
        (
            vec!["--order", "2", "--kernel", "wendland-c4", "--h", &hs, "--no-lambda"],
            Config::new(c4, 2, Smoothing::Fixed(h)).amplification(false),
        ),
        (
            vec!["--order", "3", "--kernel", "gaussian", "--neighbors", "20"],
            Config::new(KernelKind::Gaussian, 3, Smoothing::Adaptive { neighbours: 20 }),
        ),
        (
            vec!["--order", "2", "--kernel", "wendland-c4", "--h", &hs, "--derivs", "value,gradient,laplacian"],
            request.config(c4, Some(2), Smoothing::Fixed(h), 2).unwrap(),
        ),
    ];
    for (flags, config) in cases {
        let mut args = vec!["approx", "--particles", s.path.as_str()];
        args.extend_from_slice(&flags);
        let what = format!("{flags:?}");
        let run = ksph(&args);
        assert_eq!(run.code, Some(0), "{what}: {}", run.stderr);
        let t = Table::parse_all(&run.stdout);
        let eval = s.evaluate(config.clone());
        let rcond = t.col("rcond");
        let values: Vec<String> = t.header[2..rcond].iter().filter(|n| !n.ends_with("_err")).cloned().collect();
        let errs: Vec<String> = t.header[2..rcond].iter().filter(|n| n.ends_with("_err")).cloned().collect();
        let want: Vec<String> = values.iter().map(|n| format!("{n}_err")).collect();
        assert_eq!(errs, want, "{what}: one _err per column, in order");
        assert_eq!(t.header[2 + values.len()], want[0], "{what}: after the values");
        assert_eq!(t.col("fit_ratio"), t.col("lambda") + 1, "{what}");
        let columns = config.columns.clone().unwrap_or_else(|| {
            eval.derivatives().iter().map(|&a| ksph::Column::Derivative(a)).collect()
        });
        let (mut top, mut lower) = (0, 0);
        for r in 0..eval.len() {
            for (field, name) in ["f", "g"].iter().enumerate() {
                for c in &columns {
                    let est = c.error_estimate(&eval, 2, r, field);
                    let column = format!("{}_err", c.name(name));
                    assert_eq!(t.cell(r, &column), cell(est), "{what}: row {r} {column}");
                    if est.is_some() {
                        if c.parts(2).iter().all(|a| a.degree() == config.order) {
                            top += 1;
                        } else {
                            lower += 1;
                        }
                    }
                }
            }
            assert_eq!(t.cell(r, "fit_ratio"), cell(eval.fit_ratio(r)), "{what}: row {r} fit_ratio");
        }
        assert!(lower > eval.len(), "{what}: {lower} lower-order estimates");
        assert_eq!(top > 0, config.amplification, "{what}: {top} top-order estimates");
    }
}

// ---------------------------------------------------------------------------------------------
// --lambda-max

/// A threshold at the median Λ̂ of a `--lambda` run (which the default threshold keeps whole):
/// the targets above it are unstable_stencil with their rcond and lambda and no numbers, the
/// others are untouched; the threshold is "above", so the largest Λ̂ itself as threshold flags
/// nothing and the next smaller `f64` flags that target. `--lambda-max` turns Λ̂ on by itself
/// (with `--lambda` too it is the same run), and the library with the same `Config::lambda_max`
/// writes the same table; `inf` judges nothing.
#[test]
fn lambda_max_flags_unstable_stencils_with_empty_cells() {
    let dir = Dir::new("lambda-max");
    let s = Scene::new(&dir);
    let h = 1.5 * s.dx;
    let hs = fmt(h);
    let base = [
        "--particles",
        s.path.as_str(),
        "--order",
        "2",
        "--kernel",
        "wendland-c4",
        "--h",
        &hs,
    ];
    let with = |extra: &[&str], code: i32| {
        let mut args = base.to_vec();
        args.extend_from_slice(extra);
        approx_run(&args, code)
    };
    let (judged, _) = with(&["--lambda"], 0);
    let n = judged.rows.len();
    assert!(
        (0..n).all(|r| judged.status(r) == "ok"),
        "the default threshold keeps this scene"
    );
    let lambdas: Vec<f64> = (0..n).map(|r| judged.num(r, "lambda")).collect();
    let mut sorted = lambdas.clone();
    sorted.sort_by(f64::total_cmp);
    let x = sorted[n / 2];
    let xs = fmt(x);

    let (t, stderr) = with(&["--lambda-max", &xs], 0);
    assert_eq!(t.header, judged.header);
    let mut unstable = 0;
    for (r, &lambda) in lambdas.iter().enumerate() {
        if lambda > x {
            unstable += 1;
            assert_eq!(t.status(r), "unstable_stencil", "row {r}: lambda {lambda} > {x}");
            let numbers: Vec<&String> = t.header[2..t.col("rcond")].iter().collect();
            for name in numbers {
                assert_eq!(
                    t.cell(r, name),
                    "",
                    "row {r} {name}: an unstable stencil has no numbers"
                );
            }
            // The system was solved: rcond and lambda are the ones that judged it.
            assert_eq!(t.cell(r, "rcond"), judged.cell(r, "rcond"), "row {r}");
            assert_eq!(t.cell(r, "lambda"), judged.cell(r, "lambda"), "row {r}");
        } else {
            assert_eq!(t.rows[r], judged.rows[r], "row {r}: lambda {lambda} ≤ {x}");
        }
    }
    assert!(unstable > 0 && unstable < n, "{unstable} of {n} unstable");
    assert!(
        stderr.contains(&format!("{} ok, {unstable} unstable_stencil", n - unstable)),
        "{stderr}"
    );
    let fields: Vec<&[f64]> = s.fields.iter().map(Vec::as_slice).collect();
    let library = |x: f64| {
        Approximator::new(
            &s.set,
            Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(h)).lambda_max(x),
        )
        .unwrap()
        .evaluate(&s.coords, &fields)
        .unwrap()
    };
    assert_table_is(&t, &library(x), &["f", "g"], "--lambda-max median");
    assert_eq!(with(&["--lambda", "--lambda-max", &xs], 0).0.rows, t.rows);
    with(&["--lambda-max", &xs, "--strict"], 1);

    // At the largest Λ̂ nothing is above; just below it, that target is.
    let top = sorted[n - 1];
    let worst = lambdas.iter().position(|&l| l == top).unwrap();
    let (t, _) = with(&["--lambda-max", &fmt(top), "--strict"], 0);
    assert_eq!(t.rows, judged.rows);
    let below = f64::from_bits(top.to_bits() - 1);
    let (t, _) = with(&["--lambda-max", &fmt(below)], 0);
    assert_eq!(t.status(worst), "unstable_stencil");
    assert_table_is(&t, &library(below), &["f", "g"], "--lambda-max below the largest");

    // inf: nothing is judged, everything reported.
    for spelling in ["inf", "infinity", "Inf"] {
        let (t, _) = with(&["--lambda-max", spelling, "--strict"], 0);
        assert_eq!(t.rows, judged.rows, "{spelling}");
        assert_table_is(&t, &library(f64::INFINITY), &["f", "g"], spelling);
    }
}

/// Wendland C4 at h = Δx on 300 jittered points (seed 0) in the unit square, volumes 1/N, field
/// `f` (Franke): at order 2 some stencil of this scene is above the default threshold 10³ (found
/// with `ksph tradeoff`, whose test below runs the same scene), as a file and as the library's
/// particle set.
struct Sparse {
    path: String,
    pts: Vec<[f64; 3]>,
    hs: String,
    set: ParticleSet,
    coords: Vec<f64>,
    f: Vec<f64>,
    dx: f64,
}

impl Sparse {
    fn new(dir: &Dir) -> Sparse {
        let (pts, dx) = scene::layout(Layout::Jittered, 2, 300, 0);
        let n = pts.len();
        let rows: Vec<Vec<f64>> = pts
            .iter()
            .map(|p| vec![p[0], p[1], 1.0 / n as f64, TestFunction::Franke.value(p, 2)])
            .collect();
        let coords: Vec<f64> = pts.iter().flat_map(|p| [p[0], p[1]]).collect();
        let set = ParticleSet::new(2, &coords)
            .unwrap()
            .with_volumes(vec![1.0 / n as f64; n])
            .unwrap();
        Sparse {
            path: dir.write("p.csv", csv_text(&["x", "y", "vol", "f"], &rows)),
            pts,
            hs: fmt(dx),
            set,
            coords,
            f: rows.iter().map(|r| r[3]).collect(),
            dx,
        }
    }

    /// `ksph approx` at order 2 with Wendland C4 at h = Δx, then `extra`: the table and stderr.
    fn approx(&self, extra: &[&str]) -> (Table, String) {
        let mut args = vec![
            "--particles",
            self.path.as_str(),
            "--order",
            "2",
            "--kernel",
            "wendland-c4",
            "--h",
            self.hs.as_str(),
        ];
        args.extend_from_slice(extra);
        approx_run(&args, 0)
    }

    /// The library's configuration of [`Sparse::approx`] without flags.
    fn config(&self) -> Config {
        Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(self.dx))
    }

    fn evaluate(&self, config: Config) -> Evaluation {
        Approximator::new(&self.set, config)
            .unwrap()
            .evaluate(&self.coords, &[&self.f])
            .unwrap()
    }
}

/// With `--lambda`, a target the default threshold flags is reported with its lambda above
/// 10^(m+1) and its rcond at or above the rcond threshold, and an ok target has its lambda at
/// most that: the whole table is the library's `Config::amplification(true)`, bit for bit.
/// `--lambda-max inf` gives the flagged targets their numbers: the library's `lambda_max(inf)`,
/// bit for bit.
#[test]
fn the_default_threshold_is_the_librarys() {
    let dir = Dir::new("lambda-default");
    let s = Sparse::new(&dir);
    let n = s.f.len();
    let (t, stderr) = s.approx(&["--lambda"]);
    let flagged: Vec<usize> = (0..n).filter(|&r| t.status(r) == "unstable_stencil").collect();
    assert!(!flagged.is_empty(), "no unstable stencil in this scene: {stderr}");
    assert!(
        stderr.contains(&format!("{} unstable_stencil", flagged.len())),
        "{stderr}"
    );
    for &r in &flagged {
        assert!(t.num(r, "lambda") > default_lambda_max(2), "row {r}: {:?}", t.rows[r]);
        assert!(
            t.num(r, "rcond") >= ksph::system::DEFAULT_RCOND_MIN,
            "not ill_conditioned"
        );
    }
    for r in (0..n).filter(|&r| t.status(r) == "ok") {
        assert!(t.num(r, "lambda") <= default_lambda_max(2), "row {r}");
    }
    assert_table_is(&t, &s.evaluate(s.config().amplification(true)), &["f"], "--lambda");
    let (all, _) = s.approx(&["--lambda-max", "inf"]);
    assert_table_is(
        &all,
        &s.evaluate(s.config().lambda_max(f64::INFINITY)),
        &["f"],
        "--lambda-max inf",
    );
    for &r in &flagged {
        assert_eq!(all.status(r), "ok");
        assert_eq!(all.cell(r, "lambda"), t.cell(r, "lambda"));
    }
}

/// Λ̂ is opt-in: on the scene above, without `--lambda` the lambda column is empty everywhere, no
/// target is unstable_stencil (nor does the summary name one), and the table is the library's
/// default evaluation, bit for bit, which computes no Λ̂ (`Evaluation::lambda` is `None`). The
/// targets `--lambda` flags are exactly those the library's `amplification(true)` flags, and
/// without `--lambda` they are ok with the numbers `--lambda-max inf` gives them: every cell but
/// lambda of the two runs is the same text.
#[test]
fn without_lambda_the_column_is_empty_and_nothing_is_unstable() {
    let dir = Dir::new("lambda-off");
    let s = Sparse::new(&dir);
    let n = s.f.len();
    let (off, stderr) = s.approx(&[]);
    assert!(!stderr.contains("unstable_stencil"), "{stderr}");
    for r in 0..n {
        assert_eq!(off.cell(r, "lambda"), "", "row {r}: Λ̂ without --lambda");
        assert_ne!(off.status(r), "unstable_stencil", "row {r}");
    }
    let library = s.evaluate(s.config());
    assert!((0..n).all(|r| library.lambda(r).is_none()), "the library computed Λ̂");
    assert_table_is(&off, &library, &["f"], "no --lambda");

    let judged = s.evaluate(s.config().amplification(true));
    let want: Vec<usize> = (0..n)
        .filter(|&r| judged.status(r) == ksph::Status::UnstableStencil)
        .collect();
    assert!(!want.is_empty(), "the scene was chosen to have an unstable stencil");
    let (on, _) = s.approx(&["--lambda"]);
    let flagged: Vec<usize> = (0..n).filter(|&r| on.status(r) == "unstable_stencil").collect();
    assert_eq!(flagged, want, "--lambda flags what amplification(true) flags");
    for &r in &flagged {
        assert_eq!(off.status(r), "ok", "row {r}");
    }

    let (all, _) = s.approx(&["--lambda-max", "inf"]);
    let lambda = all.col("lambda");
    assert_eq!(all.header, off.header);
    for r in 0..n {
        assert!(!all.cell(r, "lambda").is_empty() || all.status(r) != "ok", "row {r}");
        let mut without = all.rows[r].clone();
        without[lambda].clear();
        assert_eq!(without, off.rows[r], "row {r}");
    }
}

#[test]
fn bad_lambda_max_exits_2_naming_the_flag() {
    let dir = Dir::new("lambda-bad");
    let s = Scene::new(&dir);
    let base = [
        "approx",
        "--particles",
        s.path.as_str(),
        "--order",
        "1",
        "--kernel",
        "gaussian",
        "--h",
        "0.2",
    ];
    for bad in ["0", "-1", "-0", "-inf", "nan", "NaN", "0e0"] {
        let mut args = base.to_vec();
        args.extend_from_slice(&["--lambda-max", bad]);
        assert_rejected(&ksph(&args), &["--lambda-max", "must be positive"]);
        // The audit shares the check and the message.
        args[0] = "audit";
        let audit = ksph(&args);
        assert_rejected(&audit, &["--lambda-max", "must be positive"]);
        args[0] = "approx";
        assert_eq!(audit.stderr, ksph(&args).stderr, "{bad}");
    }
    // Not a number, no value, or with plain SPH (which has no threshold), also `--lambda`, which
    // judges by one, and a value for `--lambda`, which takes none: clap's usage errors.
    for extra in [
        &["--lambda-max", "abc"][..],
        &["--lambda-max", ""],
        &["--lambda-max"],
        &["--lambda-max", "10", "--plain"],
        &["--lambda", "--plain"],
        &["--lambda=10"],
    ] {
        let mut args = base.to_vec();
        args.extend_from_slice(extra);
        let run = ksph(&args);
        assert_eq!(run.code, Some(2), "{extra:?}: {}", run.stderr);
        assert!(run.stdout.is_empty(), "{extra:?}");
        let flag = extra[0].split('=').next().unwrap();
        assert!(run.stderr.contains(flag), "{extra:?}: {}", run.stderr);
    }
}

// ---------------------------------------------------------------------------------------------
// --support adaptive

/// A cell-centred 10 × 10 lattice on the unit square (Δx = 0.1), volumes Δx², `f = 1 + 2x − 3y`;
/// targets in the interior, beyond the corner (three particles inside h = 0.13's support, too
/// few for order 2's six unknowns) and at the box's vertex.
fn lattice(dir: &Dir) -> (String, String, ParticleSet, Vec<[f64; 3]>, Vec<f64>) {
    let pts: Vec<[f64; 3]> = (0..100)
        .map(|i| [((i % 10) as f64 + 0.5) * 0.1, ((i / 10) as f64 + 0.5) * 0.1, 0.0])
        .collect();
    let f: Vec<f64> = pts.iter().map(|p| linear(p[0], p[1])).collect();
    let rows: Vec<Vec<f64>> = pts.iter().zip(&f).map(|(q, &v)| vec![q[0], q[1], 0.01, v]).collect();
    let p = dir.write("p.csv", csv_text(&["x", "y", "vol", "f"], &rows));
    let t = dir.write(
        "t.csv",
        csv_text(&["x", "y"], &[vec![0.5, 0.5], vec![-0.05, -0.05], vec![0.0, 0.0]]),
    );
    let coords: Vec<f64> = pts.iter().flat_map(|p| [p[0], p[1]]).collect();
    let set = ParticleSet::new(2, &coords)
        .unwrap()
        .with_volumes(vec![0.01; 100])
        .unwrap();
    (p, t, set, pts, f)
}

fn linear(x: f64, y: f64) -> f64 {
    1.0 + 2.0 * x - 3.0 * y
}

const TARGETS: [f64; 6] = [0.5, 0.5, -0.05, -0.05, 0.0, 0.0];
const H: f64 = 0.13;

/// The corner target fails with a fixed support and is solved with a grown one: h_used is above
/// h and at most twice it, the whole table is the library's `Support::adaptive()` evaluation bit
/// for bit, and the linear field is reproduced at the corner to docs/method.md §3's bound
/// `(n + 4M) ε κ₁ max_j |f_j|` on the neighbourhood of the h used (brute force, κ₁ of its reference
/// assembly). Targets that were ok keep their h.
#[test]
fn adaptive_support_recovers_a_corner_target_and_writes_h_used() {
    let dir = Dir::new("support");
    let (p, tgt, set, pts, f) = lattice(&dir);
    let hs = fmt(H);
    let base = [
        "--particles",
        p.as_str(),
        "--targets",
        &tgt,
        "--order",
        "2",
        "--kernel",
        "wendland-c4",
        "--h",
        &hs,
    ];
    let with = |extra: &[&str], code: i32| {
        let mut args = base.to_vec();
        args.extend_from_slice(extra);
        approx_run(&args, code)
    };
    let (fixed, _) = with(&["--strict"], 1);
    assert_eq!(fixed.status(1), "too_few_neighbors");
    assert!(!fixed.header.iter().any(|h| h == "h_used"), "{:?}", fixed.header);
    let (spelled, _) = with(&["--support", "fixed"], 0);
    assert_eq!((&spelled.header, &spelled.rows), (&fixed.header, &fixed.rows));

    let (t, stderr) = with(&["--support", "adaptive", "--strict"], 0);
    assert!(stderr.contains("3 targets: 3 ok"), "{stderr}");
    let mut header = fixed.header.clone();
    header.insert(header.len() - 1, "h_used".into());
    assert_eq!(t.header, header);
    let config = Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(H)).support(Support::adaptive());
    let eval = Approximator::new(&set, config)
        .unwrap()
        .evaluate(&TARGETS, &[&f])
        .unwrap();
    assert_table_is(&t, &eval, &["f"], "--support adaptive");
    let used = t.num(1, "h_used");
    assert!(used > H && used <= 2.0 * H, "corner h_used {used}");
    for r in [0, 2] {
        assert_eq!(t.cell(r, "h_used"), hs, "row {r} was ok at h");
        assert_eq!(
            t.rows[r][..t.col("h_used")],
            fixed.rows[r][..fixed.col("status")],
            "row {r}"
        );
    }
    let radius = KernelKind::WendlandC4.support_radius() * used;
    let nb = brute_neighbourhood(&pts, &[0.01; 100], 2, &[-0.05, -0.05, 0.0], radius, used);
    let kernel = Kernel::new(KernelKind::WendlandC4, 2, 2).unwrap();
    let tol = c_reproduction(nb.len(), 6) * EPS * condition(&nb, &kernel, 2) * max_abs(&nb, &f);
    for (name, degree, want) in [("f", 0, linear(-0.05, -0.05)), ("f_x", 1, 2.0), ("f_y", 1, -3.0)] {
        let err = (t.num(1, name) - want).abs() * used.powi(degree);
        assert!(err <= tol, "corner {name}: scaled error {err:e} > {tol:e}");
    }
    for name in ["f_xx", "f_xy", "f_yy"] {
        let err = t.num(1, name).abs() * used * used;
        assert!(err <= tol, "corner {name}: scaled error {err:e} > {tol:e}");
    }

    // With --neighbors the per-target h grows just the same, as in the library.
    let mut args = vec![
        "--particles",
        p.as_str(),
        "--targets",
        &tgt,
        "--order",
        "2",
        "--kernel",
        "wendland-c4",
    ];
    args.extend_from_slice(&["--neighbors", "6", "--support", "adaptive"]);
    let (t, _) = approx_run(&args, 0);
    let config =
        Config::new(KernelKind::WendlandC4, 2, Smoothing::Adaptive { neighbours: 6 }).support(Support::adaptive());
    let eval = Approximator::new(&set, config)
        .unwrap()
        .evaluate(&TARGETS, &[&f])
        .unwrap();
    assert_table_is(&t, &eval, &["f"], "--neighbors 6 --support adaptive");
}

#[test]
fn support_flags_that_cannot_work_exit_2() {
    let dir = Dir::new("support-bad");
    let (p, _, _, _, _) = lattice(&dir);
    // The per-particle h column is not grown: --support adaptive needs --h or --neighbors.
    let q = dir.write("q.csv", "x,y,h,f\n0,0,0.2,1\n0.1,0,0.2,2\n0,0.1,0.2,3\n0.1,0.1,0.2,4\n");
    let run = ksph(&[
        "approx",
        "--particles",
        &q,
        "--order",
        "1",
        "--kernel",
        "gaussian",
        "--support",
        "adaptive",
    ]);
    assert_rejected(&run, &["--support adaptive", "--h", "--neighbors"]);
    for extra in [
        &["--support", "adaptive", "--plain"][..],
        &["--support", "wide"],
        &["--support"],
    ] {
        let mut args = vec![
            "approx",
            "--particles",
            p.as_str(),
            "--order",
            "1",
            "--kernel",
            "gaussian",
            "--h",
            "0.2",
        ];
        args.extend_from_slice(extra);
        let run = ksph(&args);
        assert_eq!(run.code, Some(2), "{extra:?}: {}", run.stderr);
        assert!(
            run.stdout.is_empty() && run.stderr.contains("--support"),
            "{extra:?}: {}",
            run.stderr
        );
    }
}

// ---------------------------------------------------------------------------------------------
// --refine data

/// `--refine data` is the library's `Refinement::Data`, `--refine` alone and `--refine system`
/// its `Refinement::Compensated`, bit for bit, on the fused pipeline's settings (`--h`) and the
/// per-target path's (`--neighbors`); refinement against the data changes some numbers (the
/// flag reaches the library) and no status on this scene, far from the thresholds (its rcond
/// and lambda may move in the last bits: with `--h` the library refines against the data on
/// the per-target path, not the fused pipeline). With plain SPH, or an unknown mode, it is a
/// usage error.
#[test]
fn refine_data_is_the_librarys_refinement_against_the_data() {
    let dir = Dir::new("refine-data");
    let s = Scene::new(&dir);
    let h = 1.3 * s.dx;
    let hs = fmt(h);
    for (flags, smoothing) in [
        (vec!["--h", hs.as_str()], Smoothing::Fixed(h)),
        (vec!["--neighbors", "12"], Smoothing::Adaptive { neighbours: 12 }),
    ] {
        let mut base = vec![
            "--particles",
            s.path.as_str(),
            "--order",
            "2",
            "--kernel",
            "wendland-c4",
        ];
        base.extend_from_slice(&flags);
        let with = |extra: &[&str]| {
            let mut args = base.clone();
            args.extend_from_slice(extra);
            approx_run(&args, 0).0
        };
        let config = Config::new(KernelKind::WendlandC4, 2, smoothing);
        let none = with(&[]);
        let data = with(&["--refine", "data"]);
        assert_table_is(
            &data,
            &s.evaluate(config.clone().refine(Refinement::Data)),
            &["f", "g"],
            "data",
        );
        assert_eq!(with(&["--refine=data"]).rows, data.rows);
        let system = s.evaluate(config.clone().refine(Refinement::Compensated));
        for spelling in [&["--refine"][..], &["--refine", "system"]] {
            assert_table_is(&with(spelling), &system, &["f", "g"], &format!("{spelling:?}"));
        }
        // `--refine` alone before another flag still takes no value.
        let mut args = base.clone();
        args.insert(0, "--refine");
        assert_table_is(&approx_run(&args, 0).0, &system, &["f", "g"], "--refine first");
        let moved = (0..none.rows.len()).filter(|&r| none.rows[r] != data.rows[r]).count();
        assert!(moved > 0, "{flags:?}: --refine data changed no number");
        for r in 0..none.rows.len() {
            assert_eq!(none.status(r), data.status(r), "row {r}");
        }
    }
    for extra in [&["--refine", "data", "--plain"][..], &["--refine", "qr"]] {
        let mut args = vec![
            "approx",
            "--particles",
            s.path.as_str(),
            "--order",
            "1",
            "--kernel",
            "gaussian",
        ];
        args.extend_from_slice(&["--h", "0.2"]);
        args.extend_from_slice(extra);
        let run = ksph(&args);
        assert_eq!(run.code, Some(2), "{extra:?}: {}", run.stderr);
        assert!(run.stdout.is_empty() && run.stderr.contains("--refine"), "{extra:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// ksph audit

/// The nearest-rank percentile `p` (in per cent) of sorted values.
fn nearest_rank(sorted: &[f64], p: usize) -> f64 {
    sorted[(p * sorted.len()).div_ceil(100).max(1) - 1]
}

/// `ksph audit` computes Λ̂ without being asked (it has no `--lambda`): its `--json` `lambda` is
/// the distribution of the library's `Evaluation::lambda` with `Config::amplification(true)` over
/// the targets (min, median, nearest-rank 99th percentile, max), the default threshold the
/// library uses, and the targets of largest Λ̂; its max is the largest value of
/// `ksph approx --lambda`'s lambda column on the same file. The text report prints the same; with a threshold inside the distribution the
/// statuses count the targets above it as unstable_stencil, the `.vtu` file has them as status 3
/// with their lambda (0 where none), and the map has a Λ̂ panel.
#[test]
fn audit_reports_the_distribution_of_lambda_and_maps_it() {
    let dir = Dir::new("audit-lambda");
    let s = Scene::new(&dir);
    let h = 1.8 * s.dx;
    let hs = fmt(h);
    let base = [
        "audit",
        "--particles",
        s.path.as_str(),
        "--order",
        "2",
        "--kernel",
        "wendland-c4",
        "--h",
        &hs,
    ];
    let config = Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(h)).amplification(true);
    let approx = Approximator::new(&s.set, config).unwrap();
    let eval = approx.evaluate(&s.coords, &[]).unwrap();
    let lambdas: Vec<Option<f64>> = (0..eval.len()).map(|t| eval.lambda(t)).collect();
    let mut sorted: Vec<f64> = lambdas.iter().flatten().copied().collect();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    assert_eq!(n, s.coords.len() / 2, "every target of this scene has a stencil");
    let median = if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    };

    let mut args = base.to_vec();
    args.extend_from_slice(&["--json", "--worst", "4"]);
    let run = ksph(&args);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    let v: Value = serde_json::from_str(&run.stdout).unwrap();
    let l = &v["lambda"];
    for (key, want) in [
        ("min", sorted[0]),
        ("median", median),
        ("p99", nearest_rank(&sorted, 99)),
        ("max", sorted[n - 1]),
        ("threshold", default_lambda_max(2)),
    ] {
        assert_eq!(l[key].as_f64(), Some(want), "lambda {key}: {l}");
    }
    let worst = l["worst"].as_array().unwrap();
    assert_eq!(worst.len(), 4);
    let mut previous = f64::INFINITY;
    for w in worst {
        let t = w["target"].as_u64().unwrap() as usize;
        let value = w["lambda"].as_f64().unwrap();
        assert_eq!(Some(value), lambdas[t], "{w}");
        assert!(value <= previous, "largest first: {worst:?}");
        assert_eq!(w["status"], "ok");
        previous = value;
    }
    assert_eq!(worst[0]["lambda"].as_f64(), Some(sorted[n - 1]));
    let (t, _) = approx_run(
        &[
            "--particles",
            &s.path,
            "--order",
            "2",
            "--kernel",
            "wendland-c4",
            "--h",
            &hs,
            "--lambda",
        ],
        0,
    );
    let column_max = (0..t.rows.len()).map(|r| t.num(r, "lambda")).fold(0.0, f64::max);
    assert_eq!(column_max, sorted[n - 1], "the audit's Λ̂ is approx's lambda");

    let run = ksph(&base);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    let line = run.stdout.lines().find(|l| l.starts_with("Λ̂ = ")).expect("a Λ̂ line");
    assert!(
        line.contains("unstable_stencil above 1.00e3") && line.contains("99 %"),
        "{line}"
    );
    assert_eq!(
        run.stdout.matches(": Λ̂ ").count(),
        5,
        "the default five worst:\n{}",
        run.stdout
    );

    // A threshold near the median: the targets above it are unstable_stencil everywhere. It lies
    // halfway between two targets' Λ̂ that differ by more than rounding: the audit's evaluate and
    // stencil paths each compute Λ̂ to rounding, and a threshold within that of a target's Λ̂ can
    // judge it otherwise on the two paths, which the audit counts as a failure of the target.
    let i = (n / 2..n - 1)
        .find(|&i| sorted[i + 1] - sorted[i] > 1e-9 * sorted[i + 1])
        .expect("distinct values above the median");
    let x = 0.5 * (sorted[i] + sorted[i + 1]);
    let above = lambdas.iter().filter(|l| l.is_some_and(|l| l > x)).count();
    assert!(above > 0);
    let xs = fmt(x);
    let vtu = dir.path("a.vtu");
    let svg = dir.path("m.svg");
    let mut args = base.to_vec();
    args.extend_from_slice(&["--lambda-max", &xs, "--json", "--vtu", &vtu, "--plot", &svg]);
    let run = ksph(&args);
    assert_eq!(
        run.code,
        Some(0),
        "every ok target passes: {}\n{}",
        run.stderr,
        run.stdout
    );
    let v: Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(v["statuses"]["unstable_stencil"].as_u64(), Some(above as u64));
    assert_eq!(v["statuses"]["ok"].as_u64(), Some((n - above) as u64));
    assert_eq!(v["lambda"]["threshold"].as_f64(), Some(x));
    assert_eq!(
        v["lambda"]["max"].as_f64(),
        Some(sorted[n - 1]),
        "unstable targets keep their Λ̂"
    );
    let text = std::fs::read_to_string(&vtu).unwrap();
    let decode = |name: &str| -> Vec<u8> {
        use base64::Engine as _;
        let doc = roxmltree::Document::parse(&text).unwrap();
        let node = doc
            .descendants()
            .find(|n| n.attribute("Name") == Some(name))
            .unwrap_or_else(|| panic!("no array {name}"));
        let data = base64::engine::general_purpose::STANDARD
            .decode(node.text().unwrap().trim())
            .unwrap();
        data[8..].to_vec()
    };
    let vtu_lambda: Vec<f64> = decode("lambda")
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    let want: Vec<f64> = lambdas.iter().map(|l| l.unwrap_or(0.0)).collect();
    assert_eq!(vtu_lambda, want);
    let status: Vec<i32> = decode("status")
        .chunks_exact(4)
        .map(|c| i32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    for (t, l) in lambdas.iter().enumerate() {
        let code = if l.unwrap() > x { 3 } else { 0 };
        assert_eq!(status[t], code, "target {t}: lambda {l:?}, threshold {x}");
    }
    let map = std::fs::read_to_string(&svg).unwrap();
    assert!(map.contains("Λ̂ = max_α H^|α| Σ_j |φ_αj|"), "no Λ̂ panel");
    assert!(
        map.matches("<rect").count() >= 5 * n,
        "a square per target in five panels"
    );
}

// ---------------------------------------------------------------------------------------------
// ksph tradeoff

/// `ksph tradeoff` reports Λ̂ and judges nothing by it. Its Λ̂ median and max are those of the
/// library's stencils with `Config::lambda_max(inf)` (computed, never judged) on the same scene,
/// bit for bit, in the JSON and the CSV; every status count is the library's, and no target is
/// unstable_stencil although the scene ([`Sparse`]: Wendland C4 at h = Δx on 300 jittered
/// points) has a stencil above the default threshold at order 2, so the text names only the
/// other statuses under the timing table. Computing Λ̂ changes nothing else: the stencils are
/// those of the library's default configuration (no Λ̂), status for status and weight for
/// weight, and the largest error of every derivative over all targets is that of those stencils
/// applied to the field, bit for bit.
#[test]
fn tradeoff_reports_lambda_and_judges_nothing() {
    let dir = Dir::new("tradeoff-lambda");
    let json = dir.path("t.json");
    let csv_path = dir.path("t.csv");
    let args = [
        "tradeoff",
        "--n",
        "300",
        "--layout",
        "jittered",
        "--h-over-dx",
        "1",
        "--kernels",
        "wendland-c4",
    ];
    let run_with = |out: &str| {
        let mut all = args.to_vec();
        all.extend_from_slice(&["--max-order", "2", "--out", out]);
        let run = ksph(&all);
        assert_eq!(run.code, Some(0), "{}", run.stderr);
        run
    };
    let run = run_with(&json);
    run_with(&csv_path);
    assert!(
        run.stdout.contains("Λ̂ med") && run.stdout.contains("Λ̂ max"),
        "{}",
        run.stdout
    );
    assert!(!run.stdout.contains("unstable_stencil"), "{}", run.stdout);
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let mut reader = csv::Reader::from_path(&csv_path).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    };

    let s = Sparse::new(&dir);
    let n = s.f.len();
    let judged = s.evaluate(s.config().amplification(true));
    assert!(
        (0..n).any(|t| judged.status(t) == ksph::Status::UnstableStencil),
        "the scene was chosen to have an unstable stencil at the default threshold"
    );
    let ms = v["measurements"].as_array().unwrap();
    assert_eq!(ms.len(), rows.len());
    let mut maxima_checked = 0;
    for (m, row) in ms.iter().zip(&rows) {
        let label = m["label"].as_str().unwrap();
        let method = if m["method"] == "plain" {
            Method::PlainSph
        } else {
            Method::Corrected
        };
        let order = m["order"].as_u64().unwrap() as u32;
        let config = Config::new(KernelKind::WendlandC4, order, Smoothing::Fixed(s.dx)).method(method);
        let stencils =
            |config: Config| -> Stencils { Approximator::new(&s.set, config).unwrap().stencils(&s.coords).unwrap() };
        let reported = stencils(config.clone().lambda_max(f64::INFINITY));
        let mut lambdas: Vec<f64> = (0..n)
            .filter_map(|t| reported.lambda(t))
            .filter(|l| l.is_finite())
            .collect();
        lambdas.sort_by(f64::total_cmp);
        let k = lambdas.len();
        assert!(k > n / 2, "{label}: only {k} targets have a Λ̂");
        let median = if k % 2 == 1 {
            lambdas[k / 2]
        } else {
            0.5 * (lambdas[k / 2 - 1] + lambdas[k / 2])
        };
        assert_eq!(m["lambda"]["median"].as_f64(), Some(median), "{label}");
        assert_eq!(m["lambda"]["max"].as_f64(), Some(lambdas[k - 1]), "{label}");
        assert_eq!(row[col("lambda_median")].parse::<f64>().unwrap(), median, "{label}");
        assert_eq!(
            row[col("lambda_max")].parse::<f64>().unwrap(),
            lambdas[k - 1],
            "{label}"
        );
        let mut not_ok = Vec::new();
        for status in ksph::Status::ALL {
            let count = (0..n).filter(|&t| reported.outcome(t).status == status).count();
            assert_eq!(
                m["statuses"][status.name()].as_u64(),
                Some(count as u64),
                "{label} {status}"
            );
            if !status.is_ok() {
                assert_eq!(
                    row[col(status.name())].parse::<usize>().unwrap(),
                    count,
                    "{label} {status}"
                );
                if count > 0 {
                    not_ok.push(format!("{count} {status}"));
                }
            }
        }
        assert_eq!(m["statuses"]["unstable_stencil"].as_u64(), Some(0), "{label}");
        assert_eq!(row[col("unstable_stencil")].parse::<usize>().unwrap(), 0, "{label}");
        assert_eq!(
            m["failed"]["all"].as_u64(),
            Some((n - m["statuses"]["ok"].as_u64().unwrap() as usize) as u64)
        );
        let line = format!("not ok: {label}: {}", not_ok.join(", "));
        assert_eq!(
            run.stdout.contains(&line),
            !not_ok.is_empty(),
            "{line:?} in:\n{}",
            run.stdout
        );

        // Without Λ̂: the same stencils, so the same errors.
        let plain = stencils(config);
        for t in 0..n {
            assert_eq!(
                plain.outcome(t).status,
                reported.outcome(t).status,
                "{label}: target {t}"
            );
            assert_eq!(plain.lambda(t), None, "{label}: target {t}");
            assert_eq!(plain.weights(t), reported.weights(t), "{label}: target {t}");
        }
        let eval = plain.apply(&[&s.f]).unwrap();
        for &alpha in eval.derivatives() {
            let name = alpha.column_name("f");
            let max = (0..n)
                .filter_map(|t| {
                    Some((eval.derivative(t, 0, alpha)? - TestFunction::Franke.derivative(alpha, &s.pts[t], 2)).abs())
                })
                .fold(0.0, f64::max);
            assert_eq!(m["errors"]["all"][&name]["max"].as_f64(), Some(max), "{label} {name}");
            maxima_checked += 1;
        }
    }
    assert!(maxima_checked >= 10, "only {maxima_checked} maxima checked");
}
