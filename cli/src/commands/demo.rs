//! `ksph demo` (and `ksph` alone): the method at a glance on a built-in scene, with nothing to
//! prepare. Franke's function on 10⁴ Halton points in the unit square, through plain SPH and
//! corrected orders 1–3: errors of f, ∇f and the Hessian against the exact derivatives, the
//! failures, and the time per target.

use crate::failure::Failure;
use crate::output::safe_file;
use ksph::scene::{self, Layout, TestFunction};
use ksph::{Approximator, Config, Evaluation, KernelKind, Method, MultiIndex, ParticleSet, Smoothing};
use std::io::Write;
use std::process::ExitCode;
use std::time::Instant;

const N: usize = 10_000;
const H_OVER_DX: f64 = 1.3;
const KERNEL: KernelKind = KernelKind::Gaussian;
/// Targets of the untimed warm-up run before each timed one, which starts the thread pool and
/// faults the buffers in: a small fraction of a run, so that debug builds (the tests) stay quick.
const WARM_UP: usize = 1024;

const X: MultiIndex = MultiIndex([1, 0, 0]);
const Y: MultiIndex = MultiIndex([0, 1, 0]);
const XX: MultiIndex = MultiIndex([2, 0, 0]);
const XY: MultiIndex = MultiIndex([1, 1, 0]);
const YY: MultiIndex = MultiIndex([0, 2, 0]);

/// RMS and maximum of a set of non-negative numbers.
#[derive(Default)]
struct Stat {
    sum_sq: f64,
    max: f64,
    count: usize,
}

impl Stat {
    fn add(&mut self, v: f64) {
        self.sum_sq += v * v;
        self.max = self.max.max(v);
        self.count += 1;
    }

    fn cells(&self) -> [String; 2] {
        if self.count == 0 {
            return ["—".into(), "—".into()];
        }
        [
            format!("{:.2e}", (self.sum_sq / self.count as f64).sqrt()),
            format!("{:.2e}", self.max),
        ]
    }
}

/// One row of the table: value, gradient and Hessian statistics.
#[derive(Default)]
struct Row {
    f: Stat,
    gradient: Stat,
    hessian: Stat,
}

/// The derivatives of `f` as `[f, f_x, f_y, f_xx, f_xy, f_yy]` (`None` for the ones missing).
type Derivatives = [Option<f64>; 6];

impl Row {
    /// Adds the norms of `d` (the errors, or the exact values): the gradient's Euclidean norm,
    /// the Hessian's Frobenius norm (`f_xy` counts twice in the symmetric matrix).
    fn add(&mut self, d: &Derivatives) {
        if let Some(v) = d[0] {
            self.f.add(v.abs());
        }
        if let (Some(x), Some(y)) = (d[1], d[2]) {
            self.gradient.add(x.hypot(y));
        }
        if let (Some(xx), Some(xy), Some(yy)) = (d[3], d[4], d[5]) {
            self.hessian.add((xx * xx + 2.0 * xy * xy + yy * yy).sqrt());
        }
    }
}

fn exact(p: &[f64; 3]) -> Derivatives {
    [MultiIndex::ZERO, X, Y, XX, XY, YY].map(|a| Some(TestFunction::Franke.derivative(a, p, 2)))
}

/// The errors of every ok target, and how many were not ok.
fn errors(evaluation: &Evaluation, points: &[[f64; 3]]) -> (Row, usize) {
    let mut row = Row::default();
    let mut failed = 0;
    for (t, p) in points.iter().enumerate() {
        if !evaluation.status(t).is_ok() {
            failed += 1;
            continue;
        }
        let want = exact(p);
        let got = [MultiIndex::ZERO, X, Y, XX, XY, YY].map(|a| evaluation.derivative(t, 0, a));
        let mut e: Derivatives = [None; 6];
        for i in 0..6 {
            e[i] = got[i].zip(want[i]).map(|(g, w)| g - w);
        }
        row.add(&e);
    }
    (row, failed)
}

fn line(cells: &[String]) -> String {
    // The first column is left-aligned, the numbers right-aligned.
    let widths = [15, 9, 9, 9, 9, 9, 9, 7, 10];
    let mut s = String::new();
    for (i, (cell, w)) in cells.iter().zip(widths).enumerate() {
        let pad = w - cell.chars().count().min(w);
        if i == 0 {
            s.push_str(cell);
            s.push_str(&" ".repeat(pad));
        } else {
            s.push_str(&" ".repeat(pad + 1));
            s.push_str(cell);
        }
    }
    s.trim_end().to_string()
}

pub fn run() -> Result<ExitCode, Failure> {
    let lib = |e: ksph::Error| Failure(e.to_string());
    let (points, dx) = scene::layout(Layout::Halton, 2, N, 0);
    let n = points.len();
    let coords: Vec<f64> = points.iter().flat_map(|p| [p[0], p[1]]).collect();
    let particles = ParticleSet::new(2, &coords)
        .and_then(|p| p.with_volumes(vec![1.0 / n as f64; n]))
        .map_err(lib)?;
    let f: Vec<f64> = points.iter().map(|p| TestFunction::Franke.value(p, 2)).collect();
    let h = H_OVER_DX * dx;

    // Not `println!`, which panics when the reader went away (`ksph demo | head -1`).
    let mut so = safe_file::stdout();
    let io = |e: std::io::Error| Failure(format!("cannot write to stdout: {e}"));
    writeln!(
        so,
        "ksph demo: Franke's function on N = {n} Halton points in [0, 1]², volumes 1/N, targets = particles;\n\
         {KERNEL} kernel (support {}h), h/Δx = {H_OVER_DX} with Δx = 1/√N; {} rayon threads.\n\
         Absolute errors over the ok targets; per target ∇f: Euclidean norm, H (Hessian): Frobenius norm.\n",
        KERNEL.support_radius(),
        rayon::current_num_threads(),
    )
    .map_err(io)?;
    let head = [
        "method",
        "f rms",
        "f max",
        "∇f rms",
        "∇f max",
        "H rms",
        "H max",
        "failed",
        "µs/target",
    ];
    writeln!(so, "{}", line(&head.map(String::from))).map_err(io)?;
    let mut scale = Row::default();
    for p in &points {
        scale.add(&exact(p));
    }
    let [a, b] = scale.f.cells();
    let [c, d] = scale.gradient.cells();
    let [e, g] = scale.hessian.cells();
    writeln!(
        so,
        "{}",
        line(&["|exact|".into(), a, b, c, d, e, g, String::new(), String::new()])
    )
    .map_err(io)?;

    let methods = [
        ("plain SPH", Method::PlainSph, 2),
        ("corrected k=1", Method::Corrected, 1),
        ("corrected k=2", Method::Corrected, 2),
        ("corrected k=3", Method::Corrected, 3),
    ];
    for (name, method, order) in methods {
        let config = Config::new(KERNEL, order, Smoothing::Fixed(h)).method(method);
        let approximator = Approximator::new(&particles, config).map_err(lib)?;
        approximator
            .evaluate(&coords[..2 * WARM_UP.min(n)], &[&f])
            .map_err(lib)?;
        let start = Instant::now();
        let evaluation = approximator.evaluate(&coords, &[&f]).map_err(lib)?;
        let elapsed = start.elapsed();
        let (row, failed) = errors(&evaluation, &points);
        let [a, b] = row.f.cells();
        let [c, d] = row.gradient.cells();
        let [e, g] = row.hessian.cells();
        let micros = elapsed.as_secs_f64() * 1e6 / n as f64;
        writeln!(
            so,
            "{}",
            line(&[
                name.into(),
                a,
                b,
                c,
                d,
                e,
                g,
                failed.to_string(),
                format!("{micros:.2}")
            ])
        )
        .map_err(io)?;
    }
    so.flush().map_err(io)?;
    Ok(ExitCode::SUCCESS)
}
