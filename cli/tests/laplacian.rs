//! `--derivs laplacian` (and a `Request` with the Laplacian) where `f_xx` and `f_yy` are finite
//! but their sum overflows `f64`: the target is `non_finite` with no numbers (docs/method.md §9), in
//! the library and so in the command's output, never an `ok` row with an empty cell.

use crate::util::{Dir, fmt, ksph};
use ksph::{Approximator, Column, KernelKind, ParticleSet, Request, Smoothing, Status};

/// `f = A (x² + y²)`: `f_xx = f_yy = 2A = 1.2e308`, each finite, their sum not.
const A: f64 = 6e307;

/// A 12 × 12 lattice on [0, 1]² with volumes Δx², the huge field `big` and a tame field `g`.
fn scene(dir: &Dir, a: f64) -> (String, ParticleSet, Vec<f64>, Vec<f64>, Vec<f64>, f64) {
    let n = 12;
    let dx = 1.0 / (n - 1) as f64;
    let coords: Vec<f64> = (0..n * n)
        .flat_map(|i| [(i % n) as f64 * dx, (i / n) as f64 * dx])
        .collect();
    let big: Vec<f64> = coords.chunks(2).map(|p| a * (p[0] * p[0] + p[1] * p[1])).collect();
    let g: Vec<f64> = coords.chunks(2).map(|p| 1.0 + p[0] * p[1]).collect();
    let mut text = String::from("x,y,vol,big,g\n");
    for (i, p) in coords.chunks(2).enumerate() {
        text += &[p[0], p[1], dx * dx, big[i], g[i]].map(fmt).join(",");
        text += "\n";
    }
    let set = ParticleSet::new(2, &coords)
        .unwrap()
        .with_volumes(vec![dx * dx; n * n])
        .unwrap();
    (dir.write("p.csv", text), set, coords, big, g, dx)
}

/// `ksph approx` with `--derivs list`; the CSV's header and rows.
fn approx(p: &str, h: f64, list: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let h = fmt(h);
    let run = ksph(&[
        "approx",
        "--particles",
        p,
        "--kernel",
        "wendland-c4",
        "--h",
        &h,
        "--derivs",
        list,
    ]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(run.stdout.as_bytes());
    let mut rows = reader
        .records()
        .map(|r| r.unwrap().iter().map(str::to_string).collect::<Vec<_>>());
    let header = rows.next().unwrap();
    (header, rows.collect())
}

fn column(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

#[test]
fn an_overflowing_laplacian_is_non_finite_with_no_numbers() {
    let dir = Dir::new("laplacian-overflow");
    let (p, set, coords, big, g, dx) = scene(&dir, A);
    let h = 1.6 * dx;
    // The parts: every target ok, f_xx and f_yy finite, their sum not.
    let (ph, parts) = approx(&p, h, "xx,yy");
    let (xx, yy, status) = (column(&ph, "big_xx"), column(&ph, "big_yy"), column(&ph, "status"));
    for (r, row) in parts.iter().enumerate() {
        assert_eq!(row[status], "ok", "row {r}");
        let (a, b): (f64, f64) = (row[xx].parse().unwrap(), row[yy].parse().unwrap());
        assert!(
            a.is_finite() && b.is_finite() && (a + b).is_infinite(),
            "row {r}: {a:e} + {b:e}"
        );
    }
    for list in ["laplacian", "laplacian,xx", "gradient,laplacian"] {
        let (header, rows) = approx(&p, h, list);
        assert_eq!(rows.len(), parts.len());
        let (status, rcond) = (column(&header, "status"), column(&header, "rcond"));
        let numbers: Vec<usize> = (0..header.len())
            .filter(|&i| header[i].starts_with("big") || header[i].starts_with("g_"))
            .collect();
        assert!(
            numbers.contains(&column(&header, "big_laplacian")) && numbers.contains(&column(&header, "g_laplacian"))
        );
        for (r, row) in rows.iter().enumerate() {
            assert_eq!(row[status], "non_finite", "--derivs {list} row {r}: {row:?}");
            for &i in &numbers {
                assert_eq!(
                    row[i], "",
                    "--derivs {list} row {r} {}: a non_finite target has no numbers",
                    header[i]
                );
            }
            // The overflow came after the solve: the target keeps its rcond (docs/method.md §9).
            assert_eq!(row[rcond], parts[r][column(&ph, "rcond")], "row {r}");
        }
    }

    // The library, through a Request, says the same.
    let request: Request = "laplacian".parse().unwrap();
    let config = request
        .config(KernelKind::WendlandC4, None, Smoothing::Fixed(h), 2)
        .unwrap();
    assert_eq!(config.columns, Some(vec![Column::Laplacian]));
    let eval = Approximator::new(&set, config)
        .unwrap()
        .evaluate(&coords, &[&big, &g])
        .unwrap();
    let parts_config = "xx,yy"
        .parse::<Request>()
        .unwrap()
        .config(KernelKind::WendlandC4, None, Smoothing::Fixed(h), 2)
        .unwrap();
    let parts_eval = Approximator::new(&set, parts_config)
        .unwrap()
        .evaluate(&coords, &[&big, &g])
        .unwrap();
    for t in 0..eval.len() {
        assert_eq!(eval.status(t), Status::NonFinite, "target {t}");
        assert_eq!(parts_eval.status(t), Status::Ok, "target {t}");
        assert_eq!(eval.rcond(t).map(f64::to_bits), parts_eval.rcond(t).map(f64::to_bits));
        for field in 0..2 {
            assert_eq!(
                Column::Laplacian.value(&eval, 2, t, field),
                None,
                "target {t} field {field}"
            );
            assert_eq!(eval.row(t, field), None);
        }
    }
    let non_finite = eval.status_counts().into_iter().find(|&(s, _)| s == Status::NonFinite);
    assert_eq!(non_finite, Some((Status::NonFinite, coords.len() / 2)));
}

#[test]
fn a_laplacian_that_fits_stays_ok() {
    // A sixth of the size: the sum 4e307 fits, and the column is the sum of the parts.
    let dir = Dir::new("laplacian-fits");
    let (p, _, _, _, _, dx) = scene(&dir, A / 6.0);
    let h = 1.6 * dx;
    let (ph, parts) = approx(&p, h, "xx,yy");
    let (header, rows) = approx(&p, h, "laplacian");
    let lap = column(&header, "big_laplacian");
    for (r, row) in rows.iter().enumerate() {
        assert_eq!(row[column(&header, "status")], "ok", "row {r}");
        let sum = parts[r][column(&ph, "big_xx")].parse::<f64>().unwrap()
            + parts[r][column(&ph, "big_yy")].parse::<f64>().unwrap();
        assert_eq!(row[lap], fmt(sum), "row {r}");
    }
}
