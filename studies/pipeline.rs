//! Times the whole `Approximator::evaluate` (index, search, assembly, solve) on Franke's function
//! at Halton points:
//! `cargo run --release -p ksph-studies --example pipeline -- DIM N ORDER H_OVER_DX [KERNEL] [--reps R] [--points P.csv] [--plain] [--lambda|--no-lambda] [--periodic]`.
//! `--lambda` / `--no-lambda` ask for the amplification indicator or turn it off (default: the
//! library's, on for the corrected method), to measure its cost; `--periodic` puts the particles in the periodic unit box (docs/method.md §11), to time the
//! wrapped search; Franke's function is not periodic, so its errors near the faces are then large.
//!
//! Each repetition prints a human-readable line on stderr and one machine-readable line on
//! stdout, `RESULT {json}`, with the phase times in seconds (`particle_set`: the particle set,
//! validated (its k-d tree is built on first use, which one fixed `h` never needs); `evaluate`:
//! `Approximator::new` and `evaluate`, i.e. cell list, search, assembly and solve), the RMS errors of f, f_x and the Laplacian (null where the order is too low), the
//! number of ok targets and the mean and largest neighbour counts. `--points P.csv` writes the
//! particles (`x,y[,z],vol,f`, shortest round-trip numbers) for peers to read the same scene.
use ksph::scene::{Layout, TestFunction, layout};
use ksph::{Approximator, Config, KernelKind, Method, MultiIndex, ParticleSet, PeriodicBox, Smoothing};
use std::io::Write;

/// The unit multi-index along `axis`, times `times` (`e_x`, `2 e_y`, ...).
fn along(axis: usize, times: u8) -> MultiIndex {
    let mut e = [0u8; 3];
    e[axis] = times;
    MultiIndex(e)
}

fn json_or_null(v: Option<f64>) -> String {
    v.map_or("null".into(), |v| format!("{v:e}"))
}

fn short_or_dash(v: Option<f64>) -> String {
    v.map_or("—".into(), |v| format!("{v:.2e}"))
}

fn write_points(path: &str, dim: usize, pts: &[[f64; 3]], vol: f64, f: &[f64]) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(out, "{},vol,f", ["x", "y", "z"][..dim].join(","))?;
    for (p, v) in pts.iter().zip(f) {
        for c in &p[..dim] {
            // `{:?}` is the shortest representation that parses back to the same f64.
            write!(out, "{c:?},")?;
        }
        writeln!(out, "{vol:?},{v:?}")?;
    }
    out.flush()
}

fn main() {
    let mut positional = Vec::new();
    let mut reps = 3usize;
    let mut points_path: Option<String> = None;
    let mut method = Method::Corrected;
    let mut lambda: Option<bool> = None;
    let mut periodic = false;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--reps" => reps = args.next().expect("--reps R").parse().expect("--reps R"),
            "--points" => points_path = Some(args.next().expect("--points P.csv")),
            // Plain SPH (the uncorrected sums) on the same scene, for comparison.
            "--plain" => method = Method::PlainSph,
            "--lambda" => lambda = Some(true),
            "--no-lambda" => lambda = Some(false),
            "--periodic" => periodic = true,
            _ => positional.push(arg),
        }
    }
    let a = positional;
    let dim: usize = a.first().map_or(2, |s| s.parse().unwrap());
    let n: usize = a.get(1).map_or(65536, |s| s.parse().unwrap());
    let k: u32 = a.get(2).map_or(2, |s| s.parse().unwrap());
    let hdx: f64 = a.get(3).map_or(1.3, |s| s.parse().unwrap());
    let kind: KernelKind = a.get(4).map_or("gaussian", |s| s.as_str()).parse().unwrap();
    let (pts, dx) = layout(Layout::Halton, dim, n, 0);
    let coords: Vec<f64> = pts.iter().flat_map(|p| p[..dim].to_vec()).collect();
    let f: Vec<f64> = pts.iter().map(|p| TestFunction::Franke.value(p, dim)).collect();
    let vol = 1.0 / pts.len() as f64;
    if let Some(path) = &points_path {
        write_points(path, dim, &pts, vol, &f).unwrap_or_else(|e| panic!("cannot write {path}: {e}"));
    }
    let exact = |alpha: MultiIndex, p: &[f64; 3]| TestFunction::Franke.derivative(alpha, p, dim);
    for rep in 0..reps {
        let t0 = std::time::Instant::now();
        let mut particles = ParticleSet::new(dim, &coords)
            .unwrap()
            .with_volumes(vec![vol; pts.len()])
            .unwrap();
        if periodic {
            let unit = PeriodicBox::new(&vec![0.0; dim], &vec![1.0; dim]).unwrap();
            particles = particles.with_periodic_box(unit).unwrap();
        }
        let t1 = std::time::Instant::now();
        let mut config = Config::new(kind, k, Smoothing::Fixed(hdx * dx)).method(method);
        if let Some(on) = lambda {
            config = config.amplification(on);
        }
        let approx = Approximator::new(&particles, config).unwrap();
        let eval = approx.evaluate(&coords, &[&f]).unwrap();
        let t2 = std::time::Instant::now();
        let (set_s, eval_s, total_s) = (
            (t1 - t0).as_secs_f64(),
            (t2 - t1).as_secs_f64(),
            (t2 - t0).as_secs_f64(),
        );
        let per = |s: f64| s / pts.len() as f64 * 1e6;

        // Squared errors of f, f_x and the Laplacian over the ok targets; a derivative above the
        // order is not computed (`derivative` gives None), so its error is left out.
        let mut e = [0.0f64; 3];
        let mut has = [true; 3];
        let (mut ok, mut nb_sum, mut nb_max) = (0usize, 0usize, 0usize);
        for (i, p) in pts.iter().enumerate() {
            let count = eval.neighbour_count(i);
            nb_sum += count;
            nb_max = nb_max.max(count);
            let Some(v) = eval.value(i, 0) else { continue };
            ok += 1;
            e[0] += (v - exact(MultiIndex::ZERO, p)).powi(2);
            match eval.derivative(i, 0, along(0, 1)) {
                Some(gx) => e[1] += (gx - exact(along(0, 1), p)).powi(2),
                None => has[1] = false,
            }
            let lap: Option<f64> = (0..dim).map(|axis| eval.derivative(i, 0, along(axis, 2))).sum();
            match lap {
                Some(l) => {
                    let exact_lap: f64 = (0..dim).map(|axis| exact(along(axis, 2), p)).sum();
                    e[2] += (l - exact_lap).powi(2);
                }
                None => has[2] = false,
            }
        }
        let rms = |j: usize| (has[j] && ok > 0).then(|| (e[j] / ok as f64).sqrt());
        eprintln!(
            "rep {rep}: d={dim} N={} k={k} {kind} {method:?}: particle set {:.3} + evaluate {:.3} = {:.3} µs/target, \
             rms f {}, f_x {}, lap {}, ok {ok}, neighbours mean {:.1} max {nb_max}",
            pts.len(),
            per(set_s),
            per(eval_s),
            per(total_s),
            short_or_dash(rms(0)),
            short_or_dash(rms(1)),
            short_or_dash(rms(2)),
            nb_sum as f64 / pts.len() as f64
        );
        println!(
            "RESULT {{\"rep\":{rep},\"dim\":{dim},\"n\":{},\"order\":{k},\"kernel\":\"{kind}\",\"h\":{:e},\
             \"particle_set_s\":{set_s:e},\"evaluate_s\":{eval_s:e},\"total_s\":{total_s:e},\
             \"rms_f\":{},\"rms_fx\":{},\"rms_lap\":{},\"ok\":{ok},\"neighbours_mean\":{:e},\"neighbours_max\":{nb_max}}}",
            pts.len(),
            hdx * dx,
            json_or_null(rms(0)),
            json_or_null(rms(1)),
            json_or_null(rms(2)),
            nb_sum as f64 / pts.len() as f64
        );
    }
}
