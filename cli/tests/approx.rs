//! `ksph approx`, run as a user runs it: the built binary on files in a temporary folder.
//! Covers the output contract (column names and order, numbers that round-trip, empty
//! cells for failed targets, exit statuses, the stderr summary), polynomial reproduction
//! through the CLI, every option, and every kind of bad input (exit 2, one message naming the
//! file, line and column, nothing on stdout).

use crate::common::{ArgumentRounding, C_OBSERVED, EPS, c_reproduction, condition, replay};
use crate::util::*;
use ksph::kernel::{Kernel, KernelKind};
use ksph::neighbourhood::Neighbourhood;
use ksph::reference;
use ksph::scene::{self, Layout, SplitMix64};
use std::path::Path;

// ---------------------------------------------------------------------------------------------
// Helpers

/// Columns that hold numbers (all but `status`).
fn assert_numbers_round_trip(t: &Table) {
    for (r, row) in t.rows.iter().enumerate() {
        for (name, cell) in t.header.iter().zip(row) {
            if name == "status" || cell.is_empty() {
                continue;
            }
            let v: f64 = cell
                .parse()
                .unwrap_or_else(|_| panic!("row {r} {name}: {cell:?} does not parse"));
            assert!(v.is_finite(), "row {r} {name}: {cell}");
            assert_eq!(&fmt(v), cell, "row {r} {name}: not in shortest round-trip form");
        }
    }
}

fn assert_no_nan_or_inf(text: &str) {
    let lower = text.to_lowercase();
    assert!(
        !lower.contains("nan") && !lower.contains("inf"),
        "nan or inf in:\n{text}"
    );
}

/// The 2-D scene used by most tests: a jittered 12 × 12 lattice, volumes near Δx², and a
/// smooth field `f` and a second field `g`.
fn scene_2d() -> (Vec<[f64; 3]>, f64) {
    scene::layout(Layout::Jittered, 2, 144, 7)
}

fn franke(p: &[f64; 3]) -> f64 {
    scene::TestFunction::Franke.value(p, 2)
}

/// Particles x, y, f (Franke), g (= x y) in 2-D.
fn particles_2d(dir: &Dir) -> (String, Vec<[f64; 3]>, f64) {
    let (pts, dx) = scene_2d();
    let rows: Vec<Vec<f64>> = pts.iter().map(|p| vec![p[0], p[1], franke(p), p[0] * p[1]]).collect();
    (dir.write("p.csv", csv_text(&["x", "y", "f", "g"], &rows)), pts, dx)
}

// ---------------------------------------------------------------------------------------------
// Column names and order (docs/method.md §6, written out here independently of the library)

const NAMES_1D: [&str; 4] = ["", "_x", "_xx", "_xxx"];
const NAMES_2D: [&str; 10] = ["", "_x", "_y", "_xx", "_xy", "_yy", "_xxx", "_xxy", "_xyy", "_yyy"];
const NAMES_3D: [&str; 20] = [
    "", "_x", "_y", "_z", "_xx", "_xy", "_xz", "_yy", "_yz", "_zz", "_xxx", "_xxy", "_xxz", "_xyy", "_xyz", "_xzz",
    "_yyy", "_yyz", "_yzz", "_zzz",
];

fn expected_header(coords: &[&str], fields: &[&str], suffixes: &[&str]) -> Vec<String> {
    let mut h: Vec<String> = coords.iter().map(|c| c.to_string()).collect();
    for f in fields {
        h.extend(suffixes.iter().map(|s| format!("{f}{s}")));
    }
    h.push("rcond".into());
    h.push("lambda".into());
    h.push("status".into());
    h
}

#[test]
fn columns_1d_two_fields_order_3() {
    let dir = Dir::new("cols1");
    let rows: Vec<Vec<f64>> = (0..30)
        .map(|i| i as f64 / 29.0)
        .map(|x| vec![x * x, x, x.sin()])
        .collect();
    let p = dir.write("p.csv", csv_text(&["a", "x", "b"], &rows));
    let (t, _) = approx_ok(&["--particles", &p, "--order", "3", "--kernel", "gaussian", "--h", "0.08"]);
    assert_eq!(t.header, expected_header(&["x"], &["a", "b"], &NAMES_1D));
    assert_eq!(t.rows.len(), 30);
    // The coordinate column is x (the second column of the file), not the first.
    for (r, row) in rows.iter().enumerate() {
        assert_eq!(t.num(r, "x"), row[1]);
    }
}

#[test]
fn columns_2d_fields_in_file_order_whatever_the_column_order() {
    let dir = Dir::new("cols2");
    let (pts, dx) = scene_2d();
    let rows: Vec<Vec<f64>> = pts
        .iter()
        .map(|p| vec![franke(p), p[1], dx * dx, p[0], p[0] + p[1], 1.0])
        .collect();
    let p = dir.write("p.csv", csv_text(&["rho", "y", "vol", "x", "T", "a"], &rows));
    let h = fmt(2.0 * dx);
    for (order, n) in [(0, 1), (1, 3), (2, 6), (3, 10)] {
        let o = order.to_string();
        let (t, _) = approx_ok(&["--particles", &p, "--order", &o, "--kernel", "wendland-c6", "--h", &h]);
        assert_eq!(
            t.header,
            expected_header(&["x", "y"], &["rho", "T", "a"], &NAMES_2D[..n]),
            "order {order}"
        );
        assert_eq!((t.num(5, "x"), t.num(5, "y")), (pts[5][0], pts[5][1]));
    }
}

#[test]
fn columns_3d_orders_2_and_3() {
    let dir = Dir::new("cols3");
    let (pts, dx) = scene::layout(Layout::Jittered, 3, 216, 2);
    let rows: Vec<Vec<f64>> = pts.iter().map(|p| vec![p[2], p[0], p[1], p[0] - p[2]]).collect();
    let p = dir.write("p.csv", csv_text(&["z", "x", "y", "u"], &rows));
    let h = fmt(1.6 * dx);
    for (order, n) in [(2, 10), (3, 20)] {
        let o = order.to_string();
        let (t, _) = approx_ok(&["--particles", &p, "--order", &o, "--kernel", "gaussian", "--h", &h]);
        assert_eq!(t.header, expected_header(&["x", "y", "z"], &["u"], &NAMES_3D[..n]));
        assert_eq!(t.rows.len(), pts.len());
    }
}

#[test]
fn no_field_gives_coordinates_rcond_and_status() {
    let dir = Dir::new("nofield");
    let (pts, dx) = scene_2d();
    let rows: Vec<Vec<f64>> = pts.iter().map(|p| vec![p[0], p[1]]).collect();
    let p = dir.write("p.csv", csv_text(&["x", "y"], &rows));
    let (t, _) = approx_ok(&[
        "--particles",
        &p,
        "--order",
        "1",
        "--kernel",
        "gaussian",
        "--h",
        &fmt(1.5 * dx),
    ]);
    assert_eq!(t.header, ["x", "y", "rcond", "lambda", "status"]);
    assert!(t.rows.iter().enumerate().all(|(r, _)| t.status(r) == "ok"));
}

// ---------------------------------------------------------------------------------------------
// Polynomial reproduction through the CLI (docs/method.md §3)

/// docs/method.md §3's bound `|c_α − D^α p| H^{|α|} ≤ C ε κ max_j |f_j|`, with `κ = 1/rcond` (the
/// library's rcond is `1/(‖Â‖₁ ‖Â⁻¹‖₁)` from the computed inverse) and `C = n + 4M` for `n`
/// neighbours and `M` unknowns, as in `tests/reproduction.rs`: the neighbour sums carry a
/// relative error up to `γ_n ≈ nε`, the factorisation and solve a backward error up to `γ_{3M}`,
/// and this test's own evaluation of the exact derivatives (in f64) one rounding per term (≤ M).
/// The CLI adds nothing: its numbers round-trip exactly in both directions.
fn bound(n: usize, m: usize, rcond: f64, fmax: f64) -> f64 {
    (n + 4 * m) as f64 * f64::EPSILON * fmax / rcond
}

/// `Smoothing::Adaptive`'s support radius `R H = (d_N + d_{N+1}) / 2` at `x`: the `N` nearest
/// particles are inside.
fn adaptive_radius(pts: &[[f64; 3]], x: &[f64; 3], count: usize) -> f64 {
    let mut d: Vec<f64> = pts
        .iter()
        .map(|p| ((p[0] - x[0]).powi(2) + (p[1] - x[1]).powi(2) + (p[2] - x[2]).powi(2)).sqrt())
        .collect();
    d.sort_by(f64::total_cmp);
    0.5 * (d[count - 1] + d[count])
}

/// A target's neighbourhood, by brute force (its `scale` is the target's `H`).
type Local<'a> = &'a dyn Fn(&[f64; 3]) -> Neighbourhood;

/// Checks every derivative column of `field` (values `f` at the particles, order `k`) at every
/// ok target against `exact(suffix, x)`; `local(x)` gives the neighbourhood. Returns the worst
/// observed `C` and the number of ok targets.
///
/// The bound takes `κ₁` from the reported rcond; that rcond is checked here to be honest: within
/// `max(10⁻⁶, 100 κ ε)` relative of `1/κ₁` from the reference assembly of the brute-force
/// neighbourhood (both estimate it from an inverse computed in floating point, accurate to
/// `~κ ε`; tests/agreement.rs uses the same bound between the library's two paths).
fn check_reproduction(
    t: &Table,
    (field, f, k): (&str, &[f64], u32),
    coords: &[&str],
    suffixes: &[&str],
    exact: &dyn Fn(&str, &[f64; 3]) -> f64,
    (kernel, local): (&Kernel, Local),
) -> (f64, usize) {
    let m = suffixes.len();
    let mut worst = 0.0f64;
    let mut ok = 0;
    for r in 0..t.rows.len() {
        let mut x = [0.0; 3];
        for (i, c) in coords.iter().enumerate() {
            x[i] = t.num(r, c);
        }
        if t.status(r) != "ok" {
            continue;
        }
        ok += 1;
        let rcond = t.num(r, "rcond");
        let nb = local(&x);
        let kappa = condition(&nb, kernel, k);
        assert!(
            (rcond * kappa - 1.0).abs() <= 1e-6f64.max(100.0 * EPS * kappa),
            "target {r}: reported rcond {rcond:e}, reference assembly 1/κ₁ = {:e}",
            1.0 / kappa
        );
        let (n, fmax, h) = (nb.len(), max_abs(&nb, f), nb.scale);
        for s in suffixes {
            let degree = s.len().saturating_sub(1) as i32;
            let got = t.num(r, &format!("{field}{s}"));
            let want = exact(s, &x);
            let err = (got - want).abs() * h.powi(degree);
            let tol = bound(n, m, rcond, fmax);
            worst = worst.max(err / (tol / (n + 4 * m) as f64));
            assert!(
                err <= tol,
                "target {r} {field}{s}: got {got}, exact {want}, scaled error {err:e} > {tol:e} (n = {n}, rcond = {rcond:e})"
            );
        }
    }
    (worst, ok)
}

#[test]
fn quadratic_reproduced_to_rounding_on_a_jittered_2d_layout() {
    for seed in replay::seeds("quadratic_reproduced_on_a_jittered_2d_layout") {
        quadratic_on_a_jittered_2d_layout(&seed);
    }
}

/// The volumes are random (fresh seeds, tests/common/replay.rs).
fn quadratic_on_a_jittered_2d_layout(seed: &replay::Seed) {
    let dir = Dir::new("repro2");
    let (pts, dx) = scene::layout(Layout::Jittered, 2, 400, 3);
    let mut rng = SplitMix64::new(seed.value);
    let q = |p: &[f64; 3]| {
        let (x, y) = (p[0], p[1]);
        0.3 + 2.0 * x - 3.0 * y + 0.5 * x * x + 1.5 * x * y - 2.0 * y * y
    };
    let exact = |s: &str, p: &[f64; 3]| {
        let (x, y) = (p[0], p[1]);
        match s {
            "" => q(p),
            "_x" => 2.0 + x + 1.5 * y,
            "_y" => -3.0 + 1.5 * x - 4.0 * y,
            "_xx" => 1.0,
            "_xy" => 1.5,
            "_yy" => -4.0,
            _ => unreachable!(),
        }
    };
    let f: Vec<f64> = pts.iter().map(q).collect();
    let vol: Vec<f64> = pts.iter().map(|_| (0.5 + rng.uniform()) * dx * dx).collect();
    let rows: Vec<Vec<f64>> = (0..pts.len())
        .map(|i| vec![pts[i][0], pts[i][1], vol[i], f[i]])
        .collect();
    let p = dir.write("p.csv", csv_text(&["x", "y", "vol", "q"], &rows));
    let h = 2.0 * dx;
    let (t, _) = approx_ok(&[
        "--particles",
        &p,
        "--order",
        "2",
        "--kernel",
        "wendland-c4",
        "--h",
        &fmt(h),
    ]);
    let kernel = Kernel::new(KernelKind::WendlandC4, 2, 2).unwrap();
    let local = |x: &[f64; 3]| brute_neighbourhood(&pts, &vol, 2, x, kernel.support_radius() * h, h);
    let (worst, ok) = check_reproduction(&t, ("q", &f, 2), &["x", "y"], &NAMES_2D[..6], &exact, (&kernel, &local));
    assert!(
        ok >= pts.len() * 9 / 10,
        "only {ok} of {} targets ok, {seed}",
        pts.len()
    );
    eprintln!("2-D order 2 through the CLI: worst observed C = {worst:.2}");
    assert!(
        worst <= C_OBSERVED,
        "2-D order 2 through the CLI: observed C = {worst:.2} above {C_OBSERVED}, {seed}"
    );
}

#[test]
fn quadratic_reproduced_in_3d_with_neighbours() {
    let dir = Dir::new("repro3");
    let (pts, _) = scene::layout(Layout::Jittered, 3, 343, 5);
    let q = |p: &[f64; 3]| {
        let (x, y, z) = (p[0], p[1], p[2]);
        1.0 + x - 2.0 * y + 0.5 * z + x * x - x * y + 2.0 * x * z + 0.5 * y * y - y * z - 1.5 * z * z
    };
    let exact = |s: &str, p: &[f64; 3]| {
        let (x, y, z) = (p[0], p[1], p[2]);
        match s {
            "" => q(p),
            "_x" => 1.0 + 2.0 * x - y + 2.0 * z,
            "_y" => -2.0 - x + y - z,
            "_z" => 0.5 + 2.0 * x - y - 3.0 * z,
            "_xx" => 2.0,
            "_xy" => -1.0,
            "_xz" => 2.0,
            "_yy" => 1.0,
            "_yz" => -1.0,
            "_zz" => -3.0,
            _ => unreachable!(),
        }
    };
    let f: Vec<f64> = pts.iter().map(q).collect();
    let rows: Vec<Vec<f64>> = pts.iter().zip(&f).map(|(p, &v)| vec![v, p[0], p[1], p[2]]).collect();
    let p = dir.write("p.csv", csv_text(&["q", "x", "y", "z"], &rows));
    let nn = 30;
    let (t, _) = approx_ok(&[
        "--particles",
        &p,
        "--order",
        "2",
        "--kernel",
        "gaussian",
        "--neighbors",
        &nn.to_string(),
    ]);
    let kernel = Kernel::new(KernelKind::Gaussian, 3, 2).unwrap();
    let ones = vec![1.0; pts.len()];
    let local = |x: &[f64; 3]| {
        let radius = adaptive_radius(&pts, x, nn);
        brute_neighbourhood(&pts, &ones, 3, x, radius, radius / kernel.support_radius())
    };
    let (worst, ok) = check_reproduction(
        &t,
        ("q", &f, 2),
        &["x", "y", "z"],
        &NAMES_3D[..10],
        &exact,
        (&kernel, &local),
    );
    assert!(ok >= pts.len() * 9 / 10, "only {ok} of {} targets ok", pts.len());
    eprintln!("3-D order 2 with --neighbors through the CLI: worst observed C = {worst:.2}");
    assert!(
        worst <= C_OBSERVED,
        "3-D order 2 with --neighbors through the CLI: observed C = {worst:.2} above {C_OBSERVED}"
    );
}

// ---------------------------------------------------------------------------------------------
// Numbers, failures, exit statuses, summary

/// Particles on a short 1-D line (sampling `f = 1 + x`) plus one target far away from all of
/// them: the files, and the particles' positions and values.
fn line_with_far_target(dir: &Dir) -> (String, String, Vec<[f64; 3]>, Vec<f64>) {
    let rows: Vec<Vec<f64>> = (0..21).map(|i| i as f64 * 0.05).map(|x| vec![x, 1.0 + x]).collect();
    let p = dir.write("p.csv", csv_text(&["x", "f"], &rows));
    let t = dir.write("t.csv", "x\n0.5\n100\n0.25\n");
    let pts = rows.iter().map(|r| [r[0], 0.0, 0.0]).collect();
    (p, t, pts, rows.iter().map(|r| r[1]).collect())
}

#[test]
fn failed_target_has_empty_cells_and_exit_0_but_1_with_strict() {
    let dir = Dir::new("fail");
    let (p, tgt, pts, f) = line_with_far_target(&dir);
    let args = [
        "approx",
        "--particles",
        &p,
        "--targets",
        &tgt,
        "--order",
        "1",
        "--kernel",
        "wendland-c2",
        "--h",
        "0.1",
    ];
    let run = ksph(&args);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    let t = Table::parse(&run.stdout);
    assert_eq!(t.rows.len(), 3);
    assert_eq!(t.status(1), "too_few_neighbors");
    assert_eq!((t.cell(1, "f"), t.cell(1, "f_x")), ("", ""));
    assert_eq!(t.num(1, "rcond"), 0.0, "rcond is 0 where no system was formed");
    assert_eq!(t.num(1, "x"), 100.0);
    // f = 1 + x is linear, so order 1 reproduces it to docs/method.md §3's bound
    // |c_α − D^α f| h^{|α|} ≤ C ε κ₁ max_j |f_j|, C = n + 4M, κ₁ from the reference assembly of
    // the target's neighbourhood (brute force: the particles within R h, volumes 1).
    let (h, kernel) = (0.1, Kernel::new(KernelKind::WendlandC2, 1, 1).unwrap());
    for r in [0, 2] {
        assert_eq!(t.status(r), "ok");
        let x = [t.num(r, "x"), 0.0, 0.0];
        let nb = brute_neighbourhood(&pts, &[1.0; 21], 1, &x, kernel.support_radius() * h, h);
        let tol = c_reproduction(nb.len(), 2) * EPS * condition(&nb, &kernel, 1) * max_abs(&nb, &f);
        let (value, slope) = ((t.num(r, "f") - (1.0 + x[0])).abs(), (t.num(r, "f_x") - 1.0).abs());
        assert!(value <= tol, "target {r}: f error {value:e} > {tol:e}");
        assert!(slope * h <= tol, "target {r}: f_x error {slope:e} > {:e}", tol / h);
    }
    assert_eq!(run.stderr.trim(), "ksph: 3 targets: 2 ok, 1 too_few_neighbors");

    let mut strict = args.to_vec();
    strict.push("--strict");
    let run = ksph(&strict);
    assert_eq!(run.code, Some(1), "--strict with a failed target");
    assert_eq!(
        Table::parse(&run.stdout).rows,
        t.rows,
        "--strict changes only the exit status"
    );

    // --strict with every target ok exits 0.
    let ok_targets = dir.write("ok.csv", "x\n0.5\n0.25\n");
    let run = ksph(&[
        "approx",
        "--particles",
        &p,
        "--targets",
        &ok_targets,
        "--order",
        "1",
        "--kernel",
        "wendland-c2",
        "--h",
        "0.1",
        "--strict",
    ]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    assert_eq!(run.stderr.trim(), "ksph: 2 targets: 2 ok");
}

#[test]
fn rcond_min_makes_targets_ill_conditioned_with_their_rcond() {
    let dir = Dir::new("rcond");
    let (p, _, dx) = particles_2d(&dir);
    let h = fmt(1.5 * dx);
    let base = [
        "approx",
        "--particles",
        &p,
        "--order",
        "2",
        "--kernel",
        "gaussian",
        "--h",
        &h,
    ];
    let (t, _) = approx_ok(&base[1..]);
    let n = t.rows.len();
    assert!((0..n).all(|r| t.status(r) == "ok"), "default threshold: all ok");
    let mut args = base.to_vec();
    args.extend(["--rcond-min", "0.999"]);
    let run = ksph(&args);
    assert_eq!(run.code, Some(0));
    let u = Table::parse(&run.stdout);
    for r in 0..n {
        assert_eq!(u.status(r), "ill_conditioned");
        assert_eq!(u.cell(r, "f"), "");
        assert_eq!(u.cell(r, "g_yy"), "");
        // The rcond is still reported, and is the same as in the ok run.
        assert_eq!(u.cell(r, "rcond"), t.cell(r, "rcond"));
        assert!(u.num(r, "rcond") < 0.999);
    }
    assert_eq!(
        run.stderr.trim(),
        format!("ksph: {n} targets: 0 ok, {n} ill_conditioned")
    );
    // --rcond-min 0 keeps everything that could be solved.
    let mut args = base.to_vec();
    args.extend(["--rcond-min", "0"]);
    let (z, _) = approx_ok(&args[1..]);
    assert_eq!(z.rows, t.rows);
}

#[test]
fn every_number_round_trips_and_nothing_is_nan_or_inf() {
    let dir = Dir::new("roundtrip");
    // Awkward coordinates and values: decimals without exact binary form, tiny and huge
    // magnitudes, negative zero; one far target fails.
    let rows: Vec<Vec<f64>> = (0..25)
        .map(|i| {
            let x = 0.1 * i as f64 + 1e-9 * (i % 3) as f64;
            vec![
                x,
                1e-300 * (1.0 + x),
                1.234567890123e250 * x.cos(),
                if i == 3 { -0.0 } else { 0.1 + x },
            ]
        })
        .collect();
    let p = dir.write("p.csv", csv_text(&["x", "tiny", "huge", "w"], &rows));
    let tgt = dir.write("t.csv", "x\n0.3\n1.05\n-7.7e3\n2.4\n");
    for extra in [
        &[][..],
        &["--plain"][..],
        &["--targets", &tgt][..],
        &["--targets", &tgt, "--plain"][..],
    ] {
        let mut args = vec![
            "approx",
            "--particles",
            &p,
            "--order",
            "3",
            "--kernel",
            "quintic-spline",
            "--h",
            "0.13",
        ];
        args.extend_from_slice(extra);
        let run = ksph(&args);
        assert_eq!(run.code, Some(0), "{extra:?}: {}", run.stderr);
        assert_no_nan_or_inf(&run.stdout);
        assert_no_nan_or_inf(&run.stderr);
        let t = Table::parse(&run.stdout);
        assert_numbers_round_trip(&t);
        assert!(t.rows.iter().enumerate().any(|(r, _)| t.status(r) == "ok"), "{extra:?}");
    }
    // The coordinates written are the ones read, bit for bit.
    let (t, _) = approx_ok(&["--particles", &p, "--order", "1", "--kernel", "gaussian", "--h", "0.2"]);
    for (r, row) in rows.iter().enumerate() {
        assert_eq!(t.num(r, "x").to_bits(), row[0].to_bits());
    }
}

#[test]
fn out_file_has_exactly_what_stdout_has() {
    let dir = Dir::new("out");
    let (p, _, dx) = particles_2d(&dir);
    let h = fmt(1.4 * dx);
    let args = [
        "approx",
        "--particles",
        &p,
        "--order",
        "2",
        "--kernel",
        "wendland-c4",
        "--h",
        &h,
    ];
    let to_stdout = ksph(&args);
    let o = dir.path("o.csv");
    let mut with_out = args.to_vec();
    with_out.extend(["--out", &o]);
    let to_file = ksph(&with_out);
    assert_eq!(to_file.code, Some(0), "{}", to_file.stderr);
    assert!(to_file.stdout.is_empty(), "nothing on stdout with --out");
    assert_eq!(std::fs::read_to_string(&o).unwrap(), to_stdout.stdout);
    assert_eq!(to_file.stderr, to_stdout.stderr, "the same summary");
    assert!(to_stdout.stdout.lines().count() == 145);
}

/// A pair that is not generated (order 5 never is) runs on the reference path and says so once,
/// on stderr, before the summary; a generated pair prints no note.
#[test]
fn reference_path_note_once() {
    let dir = Dir::new("note");
    let (p, _, dx) = particles_2d(&dir);
    let h = fmt(3.0 * dx);
    let run = |order: &str| {
        let run = Ksph::new(&[
            "approx",
            "--particles",
            &p,
            "--order",
            order,
            "--kernel",
            "gaussian",
            "--h",
            &h,
        ])
        .keep_reference_note()
        .run();
        assert_eq!(run.code, Some(0));
        run.stderr
    };
    let stderr = run("5");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 2, "{stderr}");
    assert_eq!(
        lines[0],
        "note: (d=2, k=5) is not generated in this build; using the reference path (slower)"
    );
    assert!(lines[1].starts_with("ksph: 144 targets: "), "{stderr}");
    assert_eq!(reference_note(&stderr).map(|n| n.0), Some((2, 5)));
    for k in 0..=4u32 {
        let stderr = run(&k.to_string());
        assert_eq!(
            stderr.contains("note: (d=2"),
            !ksph::is_generated(2, k),
            "k = {k}: a note exactly when not generated:\n{stderr}"
        );
    }
}

#[test]
fn summary_line_on_stderr() {
    let dir = Dir::new("summary");
    let (p, _, dx) = particles_2d(&dir);
    let (_, stderr) = approx_ok(&[
        "--particles",
        &p,
        "--order",
        "1",
        "--kernel",
        "gaussian",
        "--h",
        &fmt(1.5 * dx),
    ]);
    assert_eq!(stderr, "ksph: 144 targets: 144 ok\n");
}

// ---------------------------------------------------------------------------------------------
// Options

/// Plain SPH (docs/method.md §2) computed here from the library's kernel, `K(y; h) = h^{-d} K(y/h; 1)`
/// in 2-D, and how far the command's value may be from it.
///
/// Both are sums of the same `n` terms `t_j = f_j K(y_j; 1) ΔΩ_j / h²` (the others are 0), in
/// different orders: `γ_{n−1} Σ|t_j|` each (`γ_m = m u`, `u = ε/2`, any order of summation).
/// Each term is a product of the kernel's value and at most 5 more rounded factors and
/// quotients here (`σ`, `h²`, `/`, `ΔΩ_j`, `f_j`), at most 6 in the library (its weight
/// `σ ΔΩ_j h^{-d}`, then `F_0`, then `f_j`): `γ_6 |t_j|` each. So `2 γ_{n+6} Σ|t_j| =
/// (n + 6) ε Σ|t_j|`, an ε·κ bound with κ = 1 (no system is solved), plus what the two
/// computations of `q_j` do to `K`: its slope over their difference and its own rounding at
/// each (`common::ArgumentRounding::sums`).
fn plain_value(kind: KernelKind, pts: &[[f64; 3]], vol: &[f64], f: &[f64], x: &[f64; 3], h: f64) -> (f64, f64) {
    let k = Kernel::new(kind, 2, 0).unwrap();
    let terms: Vec<f64> = pts
        .iter()
        .zip(vol)
        .zip(f)
        .map(|((p, v), fj)| {
            let y = [(p[0] - x[0]) / h, (p[1] - x[1]) / h, 0.0];
            fj * k.value(&y) / (h * h) * v
        })
        .collect();
    let n = terms.iter().filter(|t| **t != 0.0).count();
    let size: f64 = terms.iter().map(|t| t.abs()).sum();
    let nb = brute_neighbourhood(pts, vol, 2, x, kind.support_radius() * h, h);
    let nf: Vec<f64> = nb.index.iter().map(|&j| f[j as usize]).collect();
    let argument = ArgumentRounding::new(&nb, &k, 0).sums(&nf)[0];
    (terms.iter().sum(), (n + 6) as f64 * EPS * size + argument)
}

#[test]
fn plain_is_plain_sph_with_empty_rcond_and_uses_the_vol_column() {
    let dir = Dir::new("plain");
    let (pts, dx) = scene_2d();
    let f: Vec<f64> = pts.iter().map(franke).collect();
    let mut rng = SplitMix64::new(3);
    let vol: Vec<f64> = pts.iter().map(|_| (0.5 + rng.uniform()) * dx * dx).collect();
    let rows: Vec<Vec<f64>> = (0..pts.len())
        .map(|i| vec![pts[i][0], pts[i][1], vol[i], f[i]])
        .collect();
    let p = dir.write("p.csv", csv_text(&["x", "y", "vol", "f"], &rows));
    let h = 1.5 * dx;
    let (t, _) = approx_ok(&[
        "--particles",
        &p,
        "--order",
        "2",
        "--kernel",
        "wendland-c2",
        "--h",
        &fmt(h),
        "--plain",
    ]);
    assert_eq!(t.header.last().unwrap(), "status");
    for r in 0..pts.len() {
        assert_eq!(t.cell(r, "rcond"), "", "plain SPH solves nothing: no rcond");
        assert_eq!(t.status(r), "ok");
        let (want, tol) = plain_value(KernelKind::WendlandC2, &pts, &vol, &f, &pts[r], h);
        let got = t.num(r, "f");
        assert!(
            (got - want).abs() <= tol,
            "target {r}: {got} vs {want} (tolerance {tol:e})"
        );
    }
    // Without a vol column every volume is 1.
    let rows1: Vec<Vec<f64>> = (0..pts.len()).map(|i| vec![pts[i][0], pts[i][1], f[i]]).collect();
    let p1 = dir.write("p1.csv", csv_text(&["x", "y", "f"], &rows1));
    let (t1, _) = approx_ok(&[
        "--particles",
        &p1,
        "--order",
        "0",
        "--kernel",
        "wendland-c2",
        "--h",
        &fmt(h),
        "--plain",
    ]);
    let ones = vec![1.0; pts.len()];
    for r in [0, 50, 143] {
        let (want, tol) = plain_value(KernelKind::WendlandC2, &pts, &ones, &f, &pts[r], h);
        assert!((t1.num(r, "f") - want).abs() <= tol, "target {r}: tolerance {tol:e}");
    }
    // The corrected method at the same settings reports an rcond and differs.
    let (c, _) = approx_ok(&[
        "--particles",
        &p,
        "--order",
        "2",
        "--kernel",
        "wendland-c2",
        "--h",
        &fmt(h),
    ]);
    assert!(c.num(0, "rcond") > 0.0);
    assert_ne!(c.cell(0, "f"), t.cell(0, "f"));
}

#[test]
fn targets_file_coordinates_in_any_order_other_columns_ignored() {
    let dir = Dir::new("targets");
    let (p, pts, dx) = particles_2d(&dir);
    let h = fmt(1.5 * dx);
    let picks = [0usize, 17, 80, 143];
    let mut text = String::from("label,y,f,x\n");
    for &i in &picks {
        // The ignored columns may hold anything, text included.
        text += &format!("p{i},{},not-a-number,{}\n", fmt(pts[i][1]), fmt(pts[i][0]));
    }
    let tgt = dir.write("t.csv", text);
    let (all, _) = approx_ok(&["--particles", &p, "--order", "2", "--kernel", "gaussian", "--h", &h]);
    let (some, stderr) = approx_ok(&[
        "--particles",
        &p,
        "--targets",
        &tgt,
        "--order",
        "2",
        "--kernel",
        "gaussian",
        "--h",
        &h,
    ]);
    assert_eq!(some.header, all.header);
    assert_eq!(some.rows.len(), picks.len());
    for (r, &i) in picks.iter().enumerate() {
        assert_eq!(some.rows[r], all.rows[i], "target {r} is particle {i}");
    }
    assert_eq!(stderr, "ksph: 4 targets: 4 ok\n");
    // A target file with a header and no rows: no targets, just the header.
    let none = dir.write("none.csv", "x,y\n");
    let run = ksph(&[
        "approx",
        "--particles",
        &p,
        "--targets",
        &none,
        "--order",
        "1",
        "--kernel",
        "gaussian",
        "--h",
        &h,
    ]);
    assert_eq!(run.code, Some(0));
    assert_eq!(run.stdout.lines().count(), 1);
}

#[test]
fn neighbours_sets_a_per_target_smoothing_length() {
    let dir = Dir::new("neighbors");
    let (p, pts, _) = particles_2d(&dir);
    let run = |n: &str, flag: &str| approx_ok(&["--particles", &p, "--order", "2", "--kernel", "gaussian", flag, n]).0;
    let a = run("12", "--neighbors");
    let b = run("25", "--neighbors");
    assert!((0..a.rows.len()).all(|r| a.status(r) == "ok" && b.status(r) == "ok"));
    // Franke is not a quadratic: another neighbour count gives other numbers ...
    assert_ne!(a.cell(40, "f_xx"), b.cell(40, "f_xx"));
    // ... but the product g = x y is reproduced whatever the count, to docs/method.md §3's bound
    // |c_α − D^α g| H^{|α|} ≤ C ε κ₁ max_j |g_j| (C = n + 4M, κ₁ of the target's reference
    // assembly), with the target's own H: R H = (d_N + d_{N+1})/2 (`Smoothing::Adaptive`).
    let g: Vec<f64> = pts.iter().map(|p| p[0] * p[1]).collect();
    let kernel = Kernel::new(KernelKind::Gaussian, 2, 2).unwrap();
    for (t, count) in [(&a, 12), (&b, 25)] {
        for (r, x) in pts.iter().enumerate() {
            let radius = adaptive_radius(&pts, x, count);
            let h = radius / kernel.support_radius();
            let nb = brute_neighbourhood(&pts, &vec![1.0; pts.len()], 2, x, radius, h);
            let tol = c_reproduction(nb.len(), 6) * EPS * condition(&nb, &kernel, 2) * max_abs(&nb, &g);
            let err = (t.num(r, "g_xy") - 1.0).abs();
            assert!(
                err * h * h <= tol,
                "target {r}: g_xy = {} (tolerance {:e})",
                t.num(r, "g_xy"),
                tol / (h * h)
            );
        }
    }
    // The British spelling is an alias.
    assert_eq!(run("12", "--neighbours").rows, a.rows);
}

#[test]
fn h_column_is_used_when_no_flag_is_given() {
    let dir = Dir::new("hcol");
    let (pts, dx) = scene_2d();
    let h = 1.5 * dx;
    let f: Vec<f64> = pts.iter().map(franke).collect();
    let with_h = |hs: &dyn Fn(usize) -> f64| {
        let rows: Vec<Vec<f64>> = (0..pts.len())
            .map(|i| vec![pts[i][0], hs(i), pts[i][1], f[i]])
            .collect();
        csv_text(&["x", "h", "y", "f"], &rows)
    };
    let constant = dir.write("const.csv", with_h(&|_| h));
    let rows: Vec<Vec<f64>> = (0..pts.len()).map(|i| vec![pts[i][0], pts[i][1], f[i]]).collect();
    let plain = dir.write("plain.csv", csv_text(&["x", "y", "f"], &rows));

    let (c, stderr) = approx_ok(&["--particles", &constant, "--order", "2", "--kernel", "wendland-c4"]);
    assert_eq!(
        c.header,
        expected_header(&["x", "y"], &["f"], &NAMES_2D[..6]),
        "h is not a field"
    );
    assert!(!stderr.contains("note"), "no flag, no note: {stderr}");
    let (fixed, _) = approx_ok(&[
        "--particles",
        &plain,
        "--order",
        "2",
        "--kernel",
        "wendland-c4",
        "--h",
        &fmt(h),
    ]);
    // Equal h_j are the fixed h, up to the rounding of their mean (the system's scale H) and
    // of the paths (per-particle h and the fused pipeline): the same exact solution ĉ,
    // computed twice. As in the library's path-agreement test (tests/agreement.rs), each is
    // within (n + 4M) ε κ₁ (max|f_j| + ‖ĉ‖∞) of it in scaled units (Franke is no polynomial:
    // ĉ enters the scale), and the paths' different kernel arguments add
    // `ArgumentRounding::solution`; H^{-|α|} back to the columns' units. That is looser than
    // the former fixed 1e-9 max(|v|, 1) on 3 of the 864 cells (by up to 1.7×, at boundary
    // targets where κ₁ is largest), so the stricter of the two is kept.
    let kernel = Kernel::new(KernelKind::WendlandC4, 2, 2).unwrap();
    let ones = vec![1.0; pts.len()];
    for (r, x) in pts.iter().enumerate() {
        assert_eq!(c.status(r), fixed.status(r));
        let nb = brute_neighbourhood(&pts, &ones, 2, x, kernel.support_radius() * h, h);
        let (a_hat, _, _) = reference::assemble(&nb, &kernel, 2);
        let kappa = 1.0 / reference::reciprocal_condition(&a_hat);
        let nf: Vec<f64> = nb.index.iter().map(|&j| f[j as usize]).collect();
        let scaled: Vec<f64> = NAMES_2D[..6]
            .iter()
            .map(|s| fixed.num(r, &format!("f{s}")) * h.powi(s.len().saturating_sub(1) as i32))
            .collect();
        let cmax = scaled.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let rounding = 2.0 * c_reproduction(nb.len(), 6) * EPS * kappa * (max_abs(&nb, &f) + cmax);
        let moved = ArgumentRounding::new(&nb, &kernel, 2).solution(&a_hat, &nf, &scaled);
        for (i, s) in NAMES_2D[..6].iter().enumerate() {
            let name = format!("f{s}");
            let (u, v) = (c.num(r, &name), fixed.num(r, &name));
            let derived = (rounding + moved[i]) / h.powi(s.len().saturating_sub(1) as i32);
            let tol = derived.min(1e-9 * v.abs().max(1.0));
            assert!(
                (u - v).abs() <= tol,
                "target {r} {name}: {u} vs {v} (tolerance {tol:e})"
            );
        }
    }
    // Varying h_j change the result.
    let varying = dir.write("vary.csv", with_h(&|i| h * (1.0 + 0.3 * (i % 3) as f64)));
    let (v, _) = approx_ok(&["--particles", &varying, "--order", "2", "--kernel", "wendland-c4"]);
    assert_ne!(v.cell(30, "f_x"), c.cell(30, "f_x"));
}

#[test]
fn a_flag_overrides_the_h_column_with_a_note() {
    let dir = Dir::new("hflag");
    let (pts, dx) = scene_2d();
    let f: Vec<f64> = pts.iter().map(franke).collect();
    let with_col: Vec<Vec<f64>> = (0..pts.len())
        .map(|i| vec![pts[i][0], pts[i][1], 1.1 * dx, f[i]])
        .collect();
    let col = dir.write("col.csv", csv_text(&["x", "y", "h", "f"], &with_col));
    let without: Vec<Vec<f64>> = (0..pts.len()).map(|i| vec![pts[i][0], pts[i][1], f[i]]).collect();
    let plain = dir.write("plain.csv", csv_text(&["x", "y", "f"], &without));
    // Both at or above the advised h/Δx (1 for the Gaussian at order 2: 29 neighbours), so that
    // the note is the only line before the summary.
    for flag in [["--h", &fmt(1.7 * dx)], ["--neighbors", "30"]] {
        let (a, stderr) = approx_ok(&[
            "--particles",
            &col,
            "--order",
            "2",
            "--kernel",
            "gaussian",
            flag[0],
            flag[1],
        ]);
        let (b, _) = approx_ok(&[
            "--particles",
            &plain,
            "--order",
            "2",
            "--kernel",
            "gaussian",
            flag[0],
            flag[1],
        ]);
        assert_eq!(a.rows, b.rows, "{} wins over the column", flag[0]);
        let lines: Vec<&str> = stderr.lines().collect();
        assert_eq!(lines.len(), 2, "{stderr}");
        assert_eq!(
            lines[0],
            format!("ksph: note: {} overrides the h column of {col}", flag[0])
        );
        assert!(lines[1].starts_with("ksph: 144 targets: "));
    }
}

#[test]
fn cells_are_trimmed_and_blank_lines_skipped() {
    let dir = Dir::new("trim");
    let p = dir.write("p.csv", " x , f \n0.0, 1\n\n 0.1 ,1.1\n0.2 , 1.2\n0.3,1.3 \n");
    let (t, _) = approx_ok(&["--particles", &p, "--order", "1", "--kernel", "gaussian", "--h", "0.1"]);
    assert_eq!(t.header, ["x", "f", "f_x", "rcond", "lambda", "status"]);
    assert_eq!(t.rows.len(), 4);
    assert_eq!(t.num(1, "x"), 0.1);
    // A bad cell is reported at its real line, whatever blank lines, line endings and quoted
    // line breaks come before it (the csv reader's own line count gets these wrong).
    for (i, (text, line)) in [
        ("x,f\n0.0,1\n\n0.1,oops\n", 4),
        ("x,f\n0.0,1\n\n\n\n0.1,oops\n", 6),
        ("x,f\r\n0.0,1\r\n\r\n0.1,oops\r\n", 4),
        ("\n\nx,f\n0.1,1\n0.2,oops\n", 5),
        // A quoted cell with a line break (trimmed to a number).
        ("x,f,s\n0.0,1,\"2\n\"\n0.1,oops,3\n", 4),
    ]
    .into_iter()
    .enumerate()
    {
        let bad = dir.write(&format!("bad{i}.csv"), text);
        let run = ksph(&[
            "approx",
            "--particles",
            &bad,
            "--order",
            "1",
            "--kernel",
            "gaussian",
            "--h",
            "0.1",
        ]);
        assert_rejected(&run, &[&bad, &format!("line {line},"), "column 2 (f)", "\"oops\""]);
    }
    let crlf = dir.write("crlf.csv", "x,f\r\n0,1\r\n0.1,1.1\r\n");
    let (t, _) = approx_ok(&[
        "--particles",
        &crlf,
        "--order",
        "0",
        "--kernel",
        "gaussian",
        "--h",
        "0.1",
    ]);
    assert_eq!(t.header, ["x", "f", "rcond", "lambda", "status"]);
    assert_eq!(t.rows.len(), 2);
}

// ---------------------------------------------------------------------------------------------
// Bad input: exit 2, one message, nothing on stdout

/// `ksph approx` on particle file contents `text` with `flags` (default order 1, gaussian, h).
fn reject_particles(name: &str, text: &[u8], needles: &[&str]) {
    let dir = Dir::new(name);
    let p = dir.write("p.csv", text);
    let run = ksph(&[
        "approx",
        "--particles",
        &p,
        "--order",
        "1",
        "--kernel",
        "gaussian",
        "--h",
        "0.5",
    ]);
    let mut all = vec![p.as_str()];
    all.extend_from_slice(needles);
    assert_rejected(&run, &all);
}

#[test]
fn rejects_an_unreadable_particle_file() {
    let dir = Dir::new("unreadable");
    let missing = dir.path("missing.csv");
    let run = ksph(&[
        "approx",
        "--particles",
        &missing,
        "--order",
        "1",
        "--kernel",
        "gaussian",
        "--h",
        "0.5",
    ]);
    assert_rejected(&run, &["cannot read", &missing]);
    // A folder is not a file either.
    let folder = dir.0.to_str().unwrap();
    let run = ksph(&[
        "approx",
        "--particles",
        folder,
        "--order",
        "1",
        "--kernel",
        "gaussian",
        "--h",
        "0.5",
    ]);
    assert_rejected(&run, &["cannot read", folder]);
}

#[test]
fn rejects_an_empty_file_and_an_empty_particle_set() {
    reject_particles("empty", b"", &["empty", "header"]);
    reject_particles("norows", b"x,y,f\n", &["empty", "no rows"]);
}

#[test]
fn rejects_missing_or_incomplete_coordinate_columns() {
    reject_particles("nox", b"a,b\n1,2\n", &["line 1", "\"x\""]);
    reject_particles("ywithoutx", b"y,f\n1,2\n", &["line 1", "\"x\""]);
    reject_particles("zwithouty", b"x,z,f\n1,2,3\n", &["line 1", "column 2 (z)", "\"y\""]);
}

#[test]
fn rejects_duplicate_and_empty_column_names() {
    reject_particles(
        "dup",
        b"x,y,f,x\n1,2,3,4\n",
        &["line 1", "column 4 (x)", "duplicate", "column 1"],
    );
    reject_particles("dupfield", b"x,f,f\n1,2,3\n", &["line 1", "column 3 (f)", "duplicate"]);
    reject_particles(
        "emptyname",
        b"x,,f\n1,2,3\n",
        &["line 1", "column 2", "empty column name"],
    );
    reject_particles(
        "trailing",
        b"x,f,\n1,2,3\n",
        &["line 1", "column 3", "empty column name"],
    );
}

#[test]
fn rejects_non_numeric_and_empty_cells() {
    reject_particles(
        "text",
        b"x,f\n0,1\n0.5,abc\n",
        &["line 3", "column 2 (f)", "\"abc\"", "not a number"],
    );
    reject_particles(
        "comma",
        b"x,vol,f\n0,1,1\n\"0,5\",1,1\n",
        &["line 3", "column 1 (x)", "not a number"],
    );
    reject_particles("emptycell", b"x,f\n,1\n", &["line 2", "column 1 (x)", "empty"]);
    reject_particles("blankcell", b"x,f\n0,1\n1,  \n", &["line 3", "column 2 (f)", "empty"]);
    reject_particles("utf8", b"x,f\n0,1\n1,\xff\n", &["line 3", "column 2", "UTF-8"]);
}

#[test]
fn rejects_nan_and_inf_cells_that_rust_would_parse() {
    for (i, cell) in ["nan", "NaN", "inf", "-inf", "infinity", "+Infinity", "1e999"]
        .iter()
        .enumerate()
    {
        let text = format!("x,y,vol,f\n0,0,1,1\n0,1,1,1\n1,0,{cell},1\n");
        reject_particles(
            &format!("nonfinite{i}"),
            text.as_bytes(),
            &["line 4", "column 3 (vol)", cell, "not a finite number"],
        );
        let text = format!("x,f\n0,1\n{cell},1\n");
        reject_particles(
            &format!("nonfinitex{i}"),
            text.as_bytes(),
            &["line 3", "column 1 (x)", cell],
        );
    }
}

#[test]
fn rejects_rows_with_the_wrong_number_of_cells() {
    reject_particles(
        "toomany",
        b"x,f\n0,1\n1,2\n2,3,4\n",
        &["line 4", "3 cells", "2 columns"],
    );
    reject_particles("toofew", b"x,y,f\n0,0,1\n1\n", &["line 3", "1 cell,", "3 columns"]);
}

#[test]
fn rejects_non_positive_volumes_and_smoothing_lengths() {
    reject_particles(
        "vol0",
        b"x,f,vol\n0,1,1\n1,1,0\n",
        &["line 3", "column 3 (vol)", "volume", "> 0"],
    );
    reject_particles(
        "volneg",
        b"vol,x,f\n-1,0,1\n1,1,1\n",
        &["line 2", "column 1 (vol)", "volume", "> 0"],
    );
    // The h column is checked even when --h overrides it.
    reject_particles(
        "h0",
        b"x,h,f\n0,0.5,1\n1,0.5,1\n2,0,1\n",
        &["line 4", "column 2 (h)", "smoothing length", "> 0"],
    );
    reject_particles(
        "hneg",
        b"x,h\n0,-0.5\n",
        &["line 2", "column 2 (h)", "smoothing length"],
    );
}

fn good_particles(dir: &Dir) -> String {
    let (p, _, _) = particles_2d(dir);
    p
}

#[test]
fn rejects_bad_h_flags() {
    let dir = Dir::new("hflagbad");
    let p = good_particles(&dir);
    for h in ["0", "-1", "-1e-3", "nan", "inf", "-0"] {
        let run = ksph(&[
            "approx",
            "--particles",
            &p,
            "--order",
            "1",
            "--kernel",
            "gaussian",
            "--h",
            h,
        ]);
        assert_rejected(&run, &["--h", "smoothing length", "finite and > 0"]);
    }
}

#[test]
fn rejects_a_missing_smoothing_length() {
    let dir = Dir::new("nosmoothing");
    let p = good_particles(&dir);
    let run = ksph(&["approx", "--particles", &p, "--order", "1", "--kernel", "gaussian"]);
    assert_rejected(&run, &[&p, "no h column", "--h", "--neighbors"]);
}

#[test]
fn rejects_unknown_kernels_listing_the_known_ones() {
    let dir = Dir::new("kernel");
    let p = good_particles(&dir);
    let run = ksph(&[
        "approx",
        "--particles",
        &p,
        "--order",
        "1",
        "--kernel",
        "gauss",
        "--h",
        "0.1",
    ]);
    let mut needles = vec!["--kernel", "\"gauss\""];
    needles.extend([
        "gaussian",
        "cubic-spline",
        "quintic-spline",
        "wendland-c2",
        "wendland-c4",
        "wendland-c6",
    ]);
    assert_rejected(&run, &needles);
    // Names are exact: no case folding.
    let run = ksph(&[
        "approx",
        "--particles",
        &p,
        "--order",
        "1",
        "--kernel",
        "Gaussian",
        "--h",
        "0.1",
    ]);
    assert_rejected(&run, &["\"Gaussian\""]);
}

#[test]
fn rejects_orders_above_the_kernels_smoothness_or_the_maximum() {
    let dir = Dir::new("order");
    let p = good_particles(&dir);
    for (kernel, order, smooth) in [
        ("cubic-spline", "3", "2"),
        ("wendland-c2", "3", "2"),
        ("quintic-spline", "5", "4"),
        ("wendland-c6", "7", "6"),
    ] {
        let run = ksph(&[
            "approx",
            "--particles",
            &p,
            "--order",
            order,
            "--kernel",
            kernel,
            "--h",
            "0.1",
        ]);
        assert_rejected(
            &run,
            &[kernel, &format!("order {order}"), &format!("smooth to order {smooth}")],
        );
    }
    let run = ksph(&[
        "approx",
        "--particles",
        &p,
        "--order",
        "11",
        "--kernel",
        "gaussian",
        "--h",
        "0.1",
    ]);
    assert_rejected(&run, &["--order 11", "up to 10"]);
    // The same with --plain: plain SPH needs the kernel's derivatives too.
    let run = ksph(&[
        "approx",
        "--particles",
        &p,
        "--order",
        "3",
        "--kernel",
        "cubic-spline",
        "--h",
        "0.1",
        "--plain",
    ]);
    assert_rejected(&run, &["cubic-spline", "order 3"]);
}

#[test]
fn rejects_too_few_neighbours_for_the_unknowns() {
    let dir = Dir::new("fewnb");
    let p = good_particles(&dir);
    let run = ksph(&[
        "approx",
        "--particles",
        &p,
        "--order",
        "2",
        "--kernel",
        "gaussian",
        "--neighbors",
        "5",
    ]);
    assert_rejected(&run, &["--neighbors 5", "6 needed", "order 2", "2-D"]);
    let run = ksph(&[
        "approx",
        "--particles",
        &p,
        "--order",
        "2",
        "--kernel",
        "gaussian",
        "--neighbors",
        "0",
        "--plain",
    ]);
    assert_rejected(&run, &["--neighbors 0"]);
    // Exactly M is accepted.
    let run = ksph(&[
        "approx",
        "--particles",
        &p,
        "--order",
        "2",
        "--kernel",
        "gaussian",
        "--neighbors",
        "6",
    ]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
}

#[test]
fn rejects_an_rcond_min_outside_0_1() {
    let dir = Dir::new("rcondbad");
    let p = good_particles(&dir);
    for x in ["1", "-0.5", "nan", "2"] {
        let run = ksph(&[
            "approx",
            "--particles",
            &p,
            "--order",
            "1",
            "--kernel",
            "gaussian",
            "--h",
            "0.1",
            "--rcond-min",
            x,
        ]);
        assert_rejected(&run, &["--rcond-min", "[0, 1)"]);
    }
}

#[test]
fn rejects_targets_of_another_dimension_and_bad_target_files() {
    let dir = Dir::new("badtargets");
    let p = good_particles(&dir);
    let run_with = |t: &str| {
        ksph(&[
            "approx",
            "--particles",
            &p,
            "--targets",
            t,
            "--order",
            "1",
            "--kernel",
            "gaussian",
            "--h",
            "0.1",
        ])
    };
    let t3 = dir.write("t3.csv", "x,y,z\n0,0,0\n1,1,1\n2,2,2\n");
    assert_rejected(&run_with(&t3), &[&t3, "line 1", "3-dimensional", "2-dimensional", &p]);
    let t1 = dir.write("t1.csv", "x,f\n0,1\n0.5,2\n");
    assert_rejected(&run_with(&t1), &[&t1, "line 1", "1-dimensional", "2-dimensional"]);
    let bad = dir.write("bad.csv", "x,y\n0,0\n0.5,inf\n");
    assert_rejected(&run_with(&bad), &[&bad, "line 3", "column 2 (y)", "\"inf\""]);
    let short = dir.write("short.csv", "x,y,label\n0,0,a\n0.5,0.5\n");
    assert_rejected(&run_with(&short), &[&short, "line 3", "2 cells", "3 columns"]);
    let nox = dir.write("nox.csv", "y\n0\n");
    assert_rejected(&run_with(&nox), &[&nox, "line 1", "\"x\""]);
    let missing = dir.path("missing.csv");
    assert_rejected(&run_with(&missing), &["cannot read", &missing]);
}

#[test]
fn rejects_output_columns_that_would_repeat() {
    let dir = Dir::new("collide");
    let rows: Vec<Vec<f64>> = (0..10).map(|i| i as f64 / 9.0).map(|x| vec![x, x, x * x]).collect();
    let p = dir.write("p.csv", csv_text(&["x", "rho", "rho_x"], &rows));
    let run = ksph(&[
        "approx",
        "--particles",
        &p,
        "--order",
        "1",
        "--kernel",
        "gaussian",
        "--h",
        "0.3",
    ]);
    assert_rejected(&run, &[&p, "\"rho_x\"", "rename"]);
    let p2 = dir.write("p2.csv", csv_text(&["x", "status", "f"], &rows));
    let run = ksph(&[
        "approx",
        "--particles",
        &p2,
        "--order",
        "1",
        "--kernel",
        "gaussian",
        "--h",
        "0.3",
    ]);
    assert_rejected(&run, &[&p2, "\"status\""]);
    // At order 0 a field rho_x next to rho is no clash.
    let run = ksph(&[
        "approx",
        "--particles",
        &p,
        "--order",
        "0",
        "--kernel",
        "gaussian",
        "--h",
        "0.3",
    ]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
}

#[test]
fn rejects_an_unwritable_output_and_writes_no_output_on_bad_input() {
    let dir = Dir::new("unwritable");
    let p = good_particles(&dir);
    let o = dir.path("no/such/folder/o.csv");
    let run = ksph(&[
        "approx",
        "--particles",
        &p,
        "--order",
        "1",
        "--kernel",
        "gaussian",
        "--h",
        "0.1",
        "--out",
        &o,
    ]);
    assert_rejected(&run, &["cannot write", &o]);
    // Bad input is rejected before the output file is created.
    let out = dir.path("o.csv");
    let run = ksph(&[
        "approx",
        "--particles",
        &p,
        "--order",
        "1",
        "--kernel",
        "nope",
        "--h",
        "0.1",
        "--out",
        &out,
    ]);
    assert_rejected(&run, &["nope"]);
    assert!(!Path::new(&out).exists());
}

#[test]
fn usage_errors_exit_2() {
    let dir = Dir::new("usage");
    let p = good_particles(&dir);
    let cases: [&[&str]; 5] = [
        &[
            "approx",
            "--particles",
            &p,
            "--order",
            "1",
            "--kernel",
            "gaussian",
            "--h",
            "0.1",
            "--neighbors",
            "20",
        ],
        &["approx", "--order", "1", "--kernel", "gaussian", "--h", "0.1"],
        &["approx", "--particles", &p, "--kernel", "gaussian", "--h", "0.1"],
        &[
            "approx",
            "--particles",
            &p,
            "--order",
            "-1",
            "--kernel",
            "gaussian",
            "--h",
            "0.1",
        ],
        &[
            "approx",
            "--particles",
            &p,
            "--order",
            "1",
            "--kernel",
            "gaussian",
            "--h",
            "abc",
        ],
    ];
    for args in cases {
        let run = ksph(args);
        assert_eq!(run.code, Some(2), "{args:?}: {}", run.stderr);
        assert!(run.stdout.is_empty(), "{args:?}");
        assert!(run.stderr.contains("error"), "{args:?}: {}", run.stderr);
    }
    let help = ksph(&["approx", "--help"]);
    assert_eq!(help.code, Some(0));
    assert!(help.stdout.contains("--neighbors") && help.stdout.contains("--rcond-min"));
}

// ---------------------------------------------------------------------------------------------
// --derivs: only the requested columns, the same numbers as a full run (issue 5)

/// `approx` on `p` with the Gaussian and `flags`, which must succeed.
fn approx_gaussian(p: &str, flags: &[&str]) -> Table {
    let mut args = vec!["--particles", p, "--kernel", "gaussian"];
    args.extend_from_slice(flags);
    approx_ok(&args).0
}

/// [`approx_gaussian`] with `h = 1.5 Δx`.
fn approx_derivs(p: &str, dx: f64, flags: &[&str]) -> Table {
    let h = fmt(1.5 * dx);
    let mut args = vec!["--h", &h];
    args.extend_from_slice(flags);
    approx_gaussian(p, &args)
}

/// Every column of `part` but `lambda` is the same text, cell for cell, as in `full`; `lambda`,
/// the largest amplification over the derivatives kept (docs/method.md §10), is the maximum over
/// some of the rows of the same weights, so at most `full`'s, and present where `full`'s is.
#[track_caller]
fn assert_same_cells(part: &Table, full: &Table) {
    assert_eq!(part.rows.len(), full.rows.len());
    for name in &part.header {
        for r in 0..part.rows.len() {
            if name == "lambda" {
                let (a, b) = (part.cell(r, name), full.cell(r, name));
                assert_eq!(a.is_empty(), b.is_empty(), "row {r} lambda: {a:?} vs {b:?}");
                if !a.is_empty() {
                    assert!(part.num(r, name) <= full.num(r, name), "row {r} lambda: {a} > {b}");
                }
                continue;
            }
            assert_eq!(part.cell(r, name), full.cell(r, name), "row {r} column {name}");
        }
    }
}

/// Rows `r` where `part` and `full` differ only in that one of them is unstable_stencil, each
/// explained by its own `lambda` and default threshold `10^(m+1)` (`m`: the highest order kept):
/// the threshold on Λ̂ is taken over the derivatives kept, so a run that keeps fewer can judge a
/// target otherwise (`--lambda-max inf` makes the runs agree). The other rows are
/// [`assert_same_cells`].
#[track_caller]
fn assert_same_cells_but_thresholds(part: &Table, full: &Table, (m_part, m_full): (u32, u32)) -> usize {
    let judged = |t: &Table, r: usize, m: u32| {
        let threshold = ksph::system::default_lambda_max(m);
        let unstable = t.num(r, "lambda") > threshold;
        assert_eq!(t.status(r) == "unstable_stencil", unstable, "row {r}: {:?}", t.rows[r]);
    };
    let mut differ = 0;
    let mut same = Table {
        header: part.header.clone(),
        rows: Vec::new(),
    };
    let mut same_full = Table {
        header: full.header.clone(),
        rows: Vec::new(),
    };
    for r in 0..part.rows.len() {
        if part.status(r) == full.status(r) {
            same.rows.push(part.rows[r].clone());
            same_full.rows.push(full.rows[r].clone());
            continue;
        }
        differ += 1;
        judged(part, r, m_part);
        judged(full, r, m_full);
    }
    assert_same_cells(&same, &same_full);
    differ
}

#[test]
fn derivs_writes_only_the_requested_columns_with_the_full_runs_numbers() {
    let dir = Dir::new("derivs");
    let (p, _, dx) = particles_2d(&dir);
    // The fused pipeline (--h, without Λ̂ and with it), the per-target path (--neighbors), plain
    // SPH, and the reference path (order 5 is not generated in 2-D), each against its own full
    // run: the same systems with fewer rows of the solution kept, so the same bits.
    // `--lambda-max inf`: Λ̂ is computed (so its column is compared too) and no target is judged
    // by the amplification threshold, which depends on the derivatives kept (checked below with
    // `--lambda` and the default threshold); plain SPH has none, and no Λ̂ without `--lambda`.
    let h = fmt(1.5 * dx);
    for flags in [
        vec!["--order", "2", "--h", &h],
        vec!["--order", "2", "--h", &h, "--lambda-max", "inf"],
        vec!["--order", "2", "--neighbors", "20", "--lambda-max", "inf"],
        vec!["--order", "2", "--h", &h, "--plain"],
        vec!["--order", "5", "--h", &h, "--lambda-max", "inf"],
    ] {
        let run = |extra: &[&str]| {
            let mut all = flags.clone();
            all.extend_from_slice(extra);
            approx_gaussian(&p, &all)
        };
        let full = run(&[]);
        let grad = run(&["--derivs", "gradient"]);
        assert_eq!(
            grad.header,
            ["x", "y", "f_x", "f_y", "g_x", "g_y", "rcond", "lambda", "status"],
            "{flags:?}"
        );
        assert_same_cells(&grad, &full);
        // Names in any order, repeated, with or without the f_ prefix: §6 order, each once.
        let some = run(&["--derivs", " yy,f,f_xy ,yx,value"]);
        assert_eq!(
            some.header,
            [
                "x", "y", "f", "f_xy", "f_yy", "g", "g_xy", "g_yy", "rcond", "lambda", "status"
            ],
            "{flags:?}"
        );
        assert_same_cells(&some, &full);
        // The Laplacian is one column, the sum of the pure second derivatives.
        let lap = run(&["--derivs", "laplacian,xx"]);
        assert_eq!(
            lap.header,
            [
                "x",
                "y",
                "f_xx",
                "f_laplacian",
                "g_xx",
                "g_laplacian",
                "rcond",
                "lambda",
                "status"
            ]
        );
        assert_same_cells(
            &Table {
                header: ["x", "y", "f_xx", "g_xx", "rcond", "lambda", "status"]
                    .map(String::from)
                    .to_vec(),
                rows: lap
                    .rows
                    .iter()
                    .map(|r| [0, 1, 2, 4, 6, 7, 8].map(|i| r[i].clone()).to_vec())
                    .collect(),
            },
            &full,
        );
        for r in 0..full.rows.len() {
            for field in ["f", "g"] {
                let want = if full.status(r) == "ok" {
                    fmt(full.num(r, &format!("{field}_xx")) + full.num(r, &format!("{field}_yy")))
                } else {
                    String::new()
                };
                assert_eq!(lap.cell(r, &format!("{field}_laplacian")), want, "row {r} {flags:?}");
            }
        }
    }
    // With `--lambda` and the default threshold, 10^(m+1) for the highest order m kept: the
    // gradient of an order-k run is judged against 100, the full run against 10^(k+1); where that
    // makes the statuses differ, each run's lambda explains its own. At order 5 some targets do
    // differ.
    let mut differ = 0;
    for (flags, k) in [
        (vec!["--order", "2", "--h", &h, "--lambda"], 2),
        (vec!["--order", "2", "--neighbors", "20", "--lambda"], 2),
        (vec!["--order", "5", "--h", &h, "--lambda"], 5),
    ] {
        let run = |extra: &[&str]| {
            let mut all = flags.clone();
            all.extend_from_slice(extra);
            approx_gaussian(&p, &all)
        };
        differ += assert_same_cells_but_thresholds(&run(&["--derivs", "gradient"]), &run(&[]), (1, k));
    }
    assert!(
        differ > 0,
        "no target is judged otherwise: the check above checked nothing"
    );
}

#[test]
fn derivs_without_order_runs_at_the_least_order_that_covers_them() {
    let dir = Dir::new("derivs-order");
    let (p, _, dx) = particles_2d(&dir);
    for (list, order, header) in [
        ("gradient", "1", vec!["f_x", "f_y", "g_x", "g_y"]),
        ("value", "0", vec!["f", "g"]),
        ("xxy,x", "3", vec!["f_x", "f_xxy", "g_x", "g_xxy"]),
        ("hessian", "2", vec!["f_xx", "f_xy", "f_yy", "g_xx", "g_xy", "g_yy"]),
    ] {
        let part = approx_derivs(&p, dx, &["--derivs", list]);
        let mut want = vec!["x", "y"];
        want.extend(header);
        want.extend(["rcond", "lambda", "status"]);
        assert_eq!(part.header, want, "{list}");
        assert_same_cells(&part, &approx_derivs(&p, dx, &["--order", order]));
    }
    // A higher --order is taken (and changes the numbers: order 2's gradient is not order 1's).
    let k2 = approx_derivs(&p, dx, &["--derivs", "gradient", "--order", "2"]);
    let k1 = approx_derivs(&p, dx, &["--derivs", "gradient"]);
    assert_ne!(k2.cell(40, "f_x"), k1.cell(40, "f_x"));
    // Neither --order nor --derivs: a usage error.
    let run = ksph(&["approx", "--particles", &p, "--kernel", "gaussian", "--h", "0.1"]);
    assert_eq!(run.code, Some(2));
    assert!(run.stderr.contains("--order"), "{}", run.stderr);
}

#[test]
fn rejects_unknown_derivative_names_listing_the_valid_ones() {
    let dir = Dir::new("derivs-bad");
    let (p, _, _) = particles_2d(&dir);
    for (list, name) in [
        ("x,grad", "\"grad\""),
        ("F_x", "\"F_x\""),
        ("x,,y", "\"\""),
        ("xw", "\"xw\""),
    ] {
        let run = ksph(&[
            "approx",
            "--particles",
            &p,
            "--kernel",
            "gaussian",
            "--h",
            "0.1",
            "--derivs",
            list,
        ]);
        assert_rejected(
            &run,
            &[
                &format!("--derivs {list}"),
                name,
                "value (or f), gradient, hessian, laplacian",
                "xy",
            ],
        );
    }
    // An axis the particles do not have.
    let run = ksph(&[
        "approx",
        "--particles",
        &p,
        "--kernel",
        "gaussian",
        "--h",
        "0.1",
        "--derivs",
        "x,yz",
    ]);
    assert_rejected(&run, &["--derivs x,yz", "\"yz\"", "2-D"]);
}

#[test]
fn rejects_an_order_below_the_requested_derivatives_naming_both() {
    let dir = Dir::new("derivs-low");
    let (p, _, _) = particles_2d(&dir);
    let base = ["approx", "--particles", &p, "--kernel", "gaussian", "--h", "0.1"];
    for (order, list, needed, name) in [
        ("1", "x,hessian", "order 2", "hessian"),
        ("0", "gradient", "order 1", "gradient"),
        ("2", "laplacian,xyy", "order 3", "xyy"),
    ] {
        let mut args = base.to_vec();
        args.extend(["--order", order, "--derivs", list]);
        assert_rejected(
            &ksph(&args),
            &[&format!("--order {order}"), &format!("--derivs {list}"), needed, name],
        );
    }
    // The derived order is checked against the kernel's smoothness like a given one.
    let mut args = base.to_vec();
    args[4] = "cubic-spline";
    args.extend(["--derivs", "xxx"]);
    assert_rejected(
        &ksph(&args),
        &["--derivs xxx", "cubic-spline", "order 3", "smooth to order 2"],
    );
}
