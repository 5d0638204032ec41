//! The fast Gauss transform's trade (docs/fast-gauss.md, issue 15): cost and error of the value,
//! gradient and Hessian on the fast-Gauss backend against the direct path, for `h/Δx` from 1.3 to
//! 16, several particle counts, 2-D and 3-D, tolerances 1e-4 … 1e-12.
//!
//! ```sh
//! cargo run --release -p ksph-studies --example fast_gauss -- --out docs/data/fast_gauss.csv --plot docs/img/fast-gauss.svg
//! ```
//!
//! Options (comma-separated lists): `--dims 2,3`, `--n 10000,100000,1000000`,
//! `--ratios 1.3,2,4,8,16`, `--tols 1e-4,1e-6,1e-8,1e-10,1e-12`, `--order 2`, `--targets 128`
//! (sampled particles the costs and errors are measured on; 3-D takes a quarter), `--threads 1`.
//!
//! Per configuration: the direct path with `gaussian` (cut at 3h, the default Gaussian) and with
//! `gaussian-uncut` (cut at 6.5h: the transform's own kernel), and the fast-Gauss backend at
//! each tolerance. Every evaluation has a set-up that does not depend on the targets (the direct
//! path sorts the particles into cells; the transform clusters them and forms the clusters'
//! moments). Each is timed on the 2048 (3-D: 256) particles nearest to a random one, and the
//! progress the evaluation reports after each batch of targets splits the time into set-up and
//! cost per target; the cost per target of a whole evaluation at all N particles is
//! `setup / N + per target`. Errors are RMS over the sampled targets that are ok, against the exact
//! derivatives of the sine product; `vs_direct` is the largest scaled difference
//! `H^{|α|} |D^α f_fast − D^α f_direct|` from the uncut direct path, the transform's own error.

mod support;

use ksph::multi_index::{self, MultiIndex};
use ksph::scene::{self, Layout, SplitMix64, TestFunction};
use ksph::{Approximator, Backend, Config, Evaluation, KernelKind, ParticleSet, Smoothing};
use plotters::prelude::*;
use std::fmt::Write as _;
use std::time::Instant;

fn list<T: std::str::FromStr>(name: &str, default: &str) -> Vec<T> {
    let raw: String = support::arg(name, default.to_string());
    raw.split(',')
        .map(|v| v.trim().parse().unwrap_or_else(|_| panic!("{name}: cannot read {v}")))
        .collect()
}

/// One measured row.
#[derive(Clone, Debug)]
struct Row {
    dim: usize,
    n: usize,
    ratio: f64,
    method: String,
    tol: Option<f64>,
    setup_s: f64,
    per_target_us: f64,
    whole_us: f64,
    neighbours: f64,
    errors: [f64; 3],
    vs_direct: Option<f64>,
    ok: f64,
}

/// RMS errors of the value, the gradient (norm) and the Hessian (Frobenius over distinct entries)
/// over the ok targets, and the fraction that were ok.
fn errors(eval: &Evaluation, points: &[[f64; 3]], dim: usize, k: u32) -> ([f64; 3], f64) {
    let alphas = multi_index::up_to(dim, k);
    let mut sums = [0.0; 3];
    let mut ok = 0;
    for (t, x) in points.iter().enumerate() {
        let Some(row) = eval.row(t, 0) else { continue };
        ok += 1;
        for (i, a) in alphas.iter().enumerate() {
            let e = row[i] - TestFunction::SineProduct.derivative(*a, x, dim);
            let g = a.degree() as usize;
            if g < 3 {
                sums[g] += e * e;
            }
        }
    }
    let n = ok.max(1) as f64;
    (sums.map(|s| (s / n).sqrt()), ok as f64 / points.len() as f64)
}

/// Largest scaled difference of two evaluations at the targets both solved.
fn difference(a: &Evaluation, b: &Evaluation, h: f64, dim: usize, k: u32) -> f64 {
    let alphas: Vec<MultiIndex> = multi_index::up_to(dim, k);
    let mut worst = 0.0f64;
    for t in 0..a.len() {
        if let (Some(x), Some(y)) = (a.row(t, 0), b.row(t, 0)) {
            for (i, al) in alphas.iter().enumerate() {
                worst = worst.max((x[i] - y[i]).abs() * h.powi(al.degree() as i32));
            }
        }
    }
    worst
}

fn median(mut v: Vec<f64>) -> f64 {
    support::quantile(&mut v, 0.5)
}

/// Times `run` (seconds): the median of three runs, or one run when it takes over two seconds.
fn timed<T>(mut run: impl FnMut() -> T) -> (f64, T) {
    let t0 = Instant::now();
    let first = run();
    let once = t0.elapsed().as_secs_f64();
    if once > 2.0 {
        return (once, first);
    }
    let mut times = vec![once];
    let mut last = first;
    for _ in 0..2 {
        let t0 = Instant::now();
        last = run();
        times.push(t0.elapsed().as_secs_f64());
    }
    (median(times), last)
}

fn main() {
    let dims: Vec<usize> = list("--dims", "2,3");
    let ns: Vec<usize> = list("--n", "10000,100000,1000000");
    let ratios: Vec<f64> = list("--ratios", "1.3,2,4,8,16");
    let tols: Vec<f64> = list("--tols", "1e-4,1e-6,1e-8,1e-10,1e-12");
    let k: u32 = support::arg("--order", 2);
    let targets_2d: usize = support::arg("--targets", 128);
    let threads: usize = support::arg("--threads", 1);
    let out: String = support::arg("--out", String::new());
    let plot: String = support::arg("--plot", String::new());
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()
        .expect("one pool");
    let date = std::process::Command::new("date")
        .arg("-u")
        .arg("+%Y-%m-%d")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    println!("# fast Gauss transform against the direct path, order {k}, {threads} thread(s)");
    println!("# {}, {date}", support::machine());
    println!("{HEADER}");
    let mut rows: Vec<Row> = Vec::new();
    for &dim in &dims {
        for &n in &ns {
            let (points, dx) = scene::layout(Layout::Halton, dim, n, 1);
            let coords: Vec<f64> = points.iter().flat_map(|p| p[..dim].to_vec()).collect();
            let volume = dx.powi(dim as i32);
            let particles = ParticleSet::new(dim, &coords)
                .unwrap()
                .with_volumes(vec![volume; points.len()])
                .unwrap();
            let f: Vec<f64> = points.iter().map(|x| TestFunction::SineProduct.value(x, dim)).collect();
            let count = if dim == 3 { (targets_2d / 4).max(8) } else { targets_2d };
            let mut rng = SplitMix64::new(7);
            // Errors: `count` particles sampled at random. Costs: the 2048 (3-D: 256) particles
            // nearest to a random one, as a whole evaluation hands the transform batches of neighbours
            // (the backend sorts targets by cell; scattered samples would each pay for arranging
            // the moments of every cluster near them).
            let picked: Vec<[f64; 3]> = (0..count)
                .map(|_| points[(rng.next_u64() % n as u64) as usize])
                .collect();
            let sample: Vec<f64> = picked.iter().flat_map(|p| p[..dim].to_vec()).collect();
            let pool = if dim == 3 { 256 } else { 2048 }.min(n);
            let centre = points[(rng.next_u64() % n as u64) as usize];
            let mut by_distance: Vec<(f64, usize)> = points
                .iter()
                .enumerate()
                .map(|(j, p)| ((0..dim).map(|i| (p[i] - centre[i]).powi(2)).sum::<f64>(), j))
                .collect();
            by_distance.select_nth_unstable_by(pool - 1, |a, b| a.0.total_cmp(&b.0));
            let tcoords: Vec<f64> = by_distance[..pool]
                .iter()
                .flat_map(|&(_, j)| points[j][..dim].to_vec())
                .collect();
            // (set-up seconds, seconds per target, evaluation at the sampled targets). The
            // evaluation reports progress after each batch of targets: the time to the first
            // report is the set-up and that batch, the rest is targets only. Where one batch holds
            // every target (the direct path's cells at large h/Δx), the set-up is a one-target
            // evaluation's. Median of three runs, or one run when it takes over two seconds.
            let cost = |approx: &Approximator<'_>| {
                let (one, _) = timed(|| approx.evaluate(&tcoords[..dim], &[&f]).unwrap());
                let (mut setups, mut pers) = (Vec::new(), Vec::new());
                for _ in 0..3 {
                    let first: std::sync::Mutex<Option<(Instant, usize)>> = std::sync::Mutex::new(None);
                    let t0 = Instant::now();
                    approx
                        .evaluate_with_progress(&tcoords, &[&f], &|done| {
                            let mut slot = first.lock().unwrap();
                            if slot.is_none() {
                                *slot = Some((Instant::now(), done));
                            }
                        })
                        .unwrap();
                    let total = t0.elapsed().as_secs_f64();
                    let per = match first.into_inner().unwrap() {
                        Some((at, done)) if done < pool => (total - (at - t0).as_secs_f64()) / (pool - done) as f64,
                        _ => ((total - one) / (pool - 1) as f64).max(0.0),
                    };
                    pers.push(per);
                    setups.push((total - per * pool as f64).max(0.0));
                    if total > 2.0 {
                        break;
                    }
                }
                let eval = approx.evaluate(&sample, &[&f]).unwrap();
                (median(setups), median(pers), eval)
            };
            let row = |ratio: f64, method: String, tol: Option<f64>, (setup, per): (f64, f64), eval: &Evaluation| {
                let (errors, ok) = errors(eval, &picked, dim, k);
                Row {
                    dim,
                    n,
                    ratio,
                    method,
                    tol,
                    setup_s: setup,
                    per_target_us: per * 1e6,
                    whole_us: (per + setup / n as f64) * 1e6,
                    neighbours: (0..eval.len()).map(|t| eval.neighbour_count(t) as f64).sum::<f64>()
                        / eval.len() as f64,
                    errors,
                    vs_direct: None,
                    ok,
                }
            };
            for &ratio in &ratios {
                let h = ratio * dx;
                let mut uncut: Option<Evaluation> = None;
                for kind in [KernelKind::Gaussian, KernelKind::GaussianUncut] {
                    let approx = Approximator::new(&particles, Config::new(kind, k, Smoothing::Fixed(h))).unwrap();
                    let (setup, per, eval) = cost(&approx);
                    rows.push(row(ratio, format!("direct {kind}"), None, (setup, per), &eval));
                    print_row(rows.last().unwrap());
                    if kind == KernelKind::GaussianUncut {
                        uncut = Some(eval);
                    }
                }
                for &tol in &tols {
                    let config = Config::new(KernelKind::GaussianUncut, k, Smoothing::Fixed(h))
                        .backend(Backend::FastGauss { tolerance: tol });
                    let approx = match Approximator::new(&particles, config) {
                        Ok(a) => a,
                        Err(e) => {
                            println!("# {dim}-D N={n} h/dx={ratio} tol {tol:e}: {e}");
                            continue;
                        }
                    };
                    let (setup, per, eval) = cost(&approx);
                    rows.push(Row {
                        vs_direct: uncut.as_ref().map(|u| difference(&eval, u, h, dim, k)),
                        ..row(ratio, "fast-gauss".into(), Some(tol), (setup, per), &eval)
                    });
                    print_row(rows.last().unwrap());
                    println!(
                        "#   plan (cluster radius, reach, largest order) {:?}",
                        approx_plan(tol, dim, k)
                    );
                }
            }
        }
    }
    if !out.is_empty() {
        let mut csv = format!("{HEADER}\n");
        for r in &rows {
            let _ = writeln!(csv, "{}", csv_line(r));
        }
        std::fs::write(&out, csv).unwrap_or_else(|e| panic!("{out}: {e}"));
        println!("# wrote {out}");
    }
    if !plot.is_empty() {
        draw(
            &rows,
            &plot,
            &format!("{}, {date}, {threads} thread(s)", support::machine()),
        );
        println!("# wrote {plot}");
    }
}

fn approx_plan(tol: f64, dim: usize, k: u32) -> (f64, f64, u32) {
    let p = ksph::fast_gauss::Plan::new(tol, dim, 2 * k).unwrap();
    (p.cluster_radius, (p.reach * 100.0).round() / 100.0, p.max_order())
}

/// The CSV header and one row: what the study prints and writes.
const HEADER: &str = "dim,n,h_over_dx,method,tolerance,setup_s,per_target_us,whole_per_target_us,neighbours,rms_value,rms_gradient,rms_hessian,vs_direct,ok_fraction";

fn csv_line(r: &Row) -> String {
    format!(
        "{},{},{},{},{},{:.4},{:.3},{:.3},{:.1},{:.3e},{:.3e},{:.3e},{},{:.3}",
        r.dim,
        r.n,
        r.ratio,
        r.method,
        r.tol.map_or(String::new(), |t| format!("{t:e}")),
        r.setup_s,
        r.per_target_us,
        r.whole_us,
        r.neighbours,
        r.errors[0],
        r.errors[1],
        r.errors[2],
        r.vs_direct.map_or(String::new(), |v| format!("{v:.2e}")),
        r.ok
    )
}

fn print_row(r: &Row) {
    println!("{}", csv_line(r));
}

/// Cost per target of a whole evaluation against h/Δx, one panel per dimension at the largest N,
/// log-log: the two direct paths and the transform at each tolerance.
fn draw(rows: &[Row], path: &str, caption: &str) {
    let dims: Vec<usize> = {
        let mut d: Vec<usize> = rows.iter().map(|r| r.dim).collect();
        d.dedup();
        d
    };
    // Text is measured with an embedded font (no system fonts on a fresh machine).
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
    let root = SVGBackend::new(path, (520 * dims.len() as u32, 440)).into_drawing_area();
    root.fill(&WHITE).unwrap();
    let root = root.titled(caption, ("sans-serif", 14)).unwrap();
    let panels = root.split_evenly((1, dims.len()));
    for (panel, &dim) in panels.iter().zip(&dims) {
        let n = rows.iter().filter(|r| r.dim == dim).map(|r| r.n).max().unwrap();
        let mine: Vec<&Row> = rows.iter().filter(|r| r.dim == dim && r.n == n).collect();
        let (xlo, xhi) = mine
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), r| (a.min(r.ratio), b.max(r.ratio)));
        let (ylo, yhi) = mine.iter().fold((f64::INFINITY, 0.0f64), |(a, b), r| {
            (a.min(r.whole_us), b.max(r.whole_us))
        });
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("{dim}-D, N = {n}, order 2"), ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(60)
            .build_cartesian_2d((xlo * 0.9..xhi * 1.1).log_scale(), (ylo * 0.7..yhi * 1.4).log_scale())
            .unwrap();
        chart
            .configure_mesh()
            .x_desc("h / Δx")
            .y_desc("µs per target (whole evaluation)")
            .draw()
            .unwrap();
        let mut methods: Vec<(String, Option<f64>)> = Vec::new();
        for r in &mine {
            let key = (r.method.clone(), r.tol);
            if !methods.contains(&key) {
                methods.push(key);
            }
        }
        for (i, (method, tol)) in methods.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            let pts: Vec<(f64, f64)> = mine
                .iter()
                .filter(|r| &r.method == method && &r.tol == tol)
                .map(|r| (r.ratio, r.whole_us))
                .collect();
            let label = match tol {
                Some(t) => format!("{method} {t:e}"),
                None => method.clone(),
            };
            let dashed = tol.is_none();
            chart
                .draw_series(LineSeries::new(
                    pts.clone(),
                    colour.stroke_width(if dashed { 3 } else { 2 }),
                ))
                .unwrap()
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2)));
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                .unwrap();
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 11))
            .draw()
            .unwrap();
    }
    root.present().unwrap();
}
