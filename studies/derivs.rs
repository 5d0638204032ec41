//! What asking for the gradient alone saves over asking for everything (issue 5): in-memory
//! `Approximator::evaluate` on Franke's function at Halton points, full order K against
//! `gradient` at order K (same systems, fewer kept rows) and `gradient` at its least order 1,
//! interleaved, medians of REPS runs, ratios from the same run, and the RMS error of the
//! gradient each one buys.
//!
//! `cargo run --release -p ksph-studies --example derivs -- [N] [K] [H_OVER_DX] [REPS] [--write P.csv]`
//! (default 65536 points, order 2, h = 1.3 Δx, Gaussian, 5 repetitions); `--write` also writes
//! the particles as a CSV for timing `ksph approx` itself.
use ksph::scene::{Layout, TestFunction, layout};
use ksph::{Approximator, Config, KernelKind, MultiIndex, ParticleSet, Request, Smoothing};
use std::io::Write;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let write = args.iter().position(|a| a == "--write").map(|i| args[i + 1].clone());
    let pos: Vec<&String> = args
        .iter()
        .enumerate()
        .filter(|(i, a)| !a.starts_with("--") && (*i == 0 || args[i - 1] != "--write"))
        .map(|(_, a)| a)
        .collect();
    let n: usize = pos.first().map_or(65536, |s| s.parse().unwrap());
    let k: u32 = pos.get(1).map_or(2, |s| s.parse().unwrap());
    let hdx: f64 = pos.get(2).map_or(1.3, |s| s.parse().unwrap());
    let reps: usize = pos.get(3).map_or(5, |s| s.parse().unwrap());
    let dim = 2;
    let (pts, dx) = layout(Layout::Halton, dim, n, 0);
    let coords: Vec<f64> = pts.iter().flat_map(|p| [p[0], p[1]]).collect();
    let f: Vec<f64> = pts.iter().map(|p| TestFunction::Franke.value(p, dim)).collect();
    let vol = 1.0 / n as f64;
    if let Some(path) = write {
        let mut out = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
        writeln!(out, "x,y,vol,f").unwrap();
        let mut b = ryu::Buffer::new();
        for (p, v) in pts.iter().zip(&f) {
            let (x, y) = (b.format(p[0]).to_string(), b.format(p[1]).to_string());
            writeln!(out, "{x},{y},{},{}", b.format(vol), ryu::Buffer::new().format(*v)).unwrap();
        }
        eprintln!("wrote {path}: {n} particles, Δx = {dx}, h = {hdx} Δx = {}", hdx * dx);
    }
    let particles = ParticleSet::new(dim, &coords)
        .unwrap()
        .with_volumes(vec![vol; n])
        .unwrap();
    let smoothing = Smoothing::Fixed(hdx * dx);
    let kind = KernelKind::Gaussian;
    let gradient: Request = "gradient".parse().unwrap();
    let cases = [
        ("everything, order K", Config::new(kind, k, smoothing)),
        (
            "gradient, order K",
            gradient.config(kind, Some(k), smoothing, dim).unwrap(),
        ),
        (
            "gradient, least order",
            gradient.config(kind, None, smoothing, dim).unwrap(),
        ),
    ];
    let mut times = vec![Vec::new(); cases.len()];
    let mut errors = vec![0.0; cases.len()];
    for rep in 0..reps {
        for (c, (_, config)) in cases.iter().enumerate() {
            let t0 = Instant::now();
            let approx = Approximator::new(&particles, config.clone()).unwrap();
            let eval = approx.evaluate(&coords, &[&f]).unwrap();
            times[c].push(t0.elapsed().as_secs_f64());
            if rep == 0 {
                errors[c] = gradient_rms(&eval, &pts, dim);
            }
        }
    }
    println!(
        "d=2 N={n} Gaussian h={hdx}Δx K={k}, {} rayon threads, median of {reps}:",
        rayon::current_num_threads()
    );
    let base = median(times[0].clone());
    for (((name, config), t), err) in cases.iter().zip(times).zip(errors) {
        let m = median(t);
        println!(
            "  {name:<22} (order {}, {} rows): {:8.2} ms  {:.3} µs/target  ratio {:.3}  rms |∇f error| {err:.2e}",
            config.order,
            config
                .derivatives
                .as_ref()
                .map_or(multi_index_count(dim, config.order), Vec::len),
            m * 1e3,
            m / n as f64 * 1e6,
            m / base
        );
    }
}

/// RMS over the ok targets of the Euclidean norm of the gradient's error.
fn gradient_rms(eval: &ksph::Evaluation, pts: &[[f64; 3]], dim: usize) -> f64 {
    let axes = [MultiIndex([1, 0, 0]), MultiIndex([0, 1, 0])];
    let (mut sum, mut ok) = (0.0, 0);
    for (t, p) in pts.iter().enumerate() {
        let got: Option<Vec<f64>> = axes.iter().map(|&a| eval.derivative(t, 0, a)).collect();
        if let Some(g) = got {
            ok += 1;
            for (v, &a) in g.iter().zip(&axes) {
                sum += (v - TestFunction::Franke.derivative(a, p, dim)).powi(2);
            }
        }
    }
    (sum / ok as f64).sqrt()
}

fn multi_index_count(dim: usize, order: u32) -> usize {
    ksph::multi_index::count(dim, order)
}
