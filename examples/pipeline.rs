//! Times the whole `Approximator::evaluate` (index, search, assembly, solve) on Franke's function
//! at Halton points: `cargo run --release --example pipeline -- DIM N ORDER H_OVER_DX [KERNEL]`.
use ksph::scene::{Layout, TestFunction, layout};
use ksph::{Approximator, Config, KernelKind, MultiIndex, ParticleSet, Smoothing};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let dim: usize = a.get(1).map_or(2, |s| s.parse().unwrap());
    let n: usize = a.get(2).map_or(65536, |s| s.parse().unwrap());
    let k: u32 = a.get(3).map_or(2, |s| s.parse().unwrap());
    let hdx: f64 = a.get(4).map_or(1.3, |s| s.parse().unwrap());
    let kind: KernelKind = a.get(5).map_or("gaussian", |s| s.as_str()).parse().unwrap();
    let (pts, dx) = layout(Layout::Halton, dim, n, 0);
    let coords: Vec<f64> = pts.iter().flat_map(|p| p[..dim].to_vec()).collect();
    let f: Vec<f64> = pts.iter().map(|p| TestFunction::Franke.value(p, dim)).collect();
    let vol = 1.0 / pts.len() as f64;
    for rep in 0..3 {
        let t0 = std::time::Instant::now();
        let particles = ParticleSet::new(dim, &coords)
            .unwrap()
            .with_volumes(vec![vol; pts.len()])
            .unwrap();
        let t1 = std::time::Instant::now();
        let approx = Approximator::new(&particles, Config::new(kind, k, Smoothing::Fixed(hdx * dx))).unwrap();
        let eval = approx.evaluate(&coords, &[&f]).unwrap();
        let dt = t0.elapsed().as_secs_f64();
        let per = |s: f64| s / pts.len() as f64 * 1e6;
        eprintln!(
            "  particle set {:.3} µs/target, evaluate {:.3} µs/target",
            per((t1 - t0).as_secs_f64()),
            per(t1.elapsed().as_secs_f64())
        );
        let mut e = [0.0f64; 2];
        let mut ok = 0;
        for (i, p) in pts.iter().enumerate() {
            if let Some(v) = eval.value(i, 0) {
                ok += 1;
                e[0] += (v - TestFunction::Franke.value(p, dim)).powi(2);
                let gx = eval.derivative(i, 0, MultiIndex([1, 0, 0])).unwrap();
                e[1] += (gx - TestFunction::Franke.derivative(MultiIndex([1, 0, 0]), p, dim)).powi(2);
            }
        }
        println!(
            "rep {rep}: d={dim} N={} k={k} {kind}: {:.3} µs/target, rms f {:.2e}, rms f_x {:.2e}, ok {ok}",
            pts.len(),
            dt / pts.len() as f64 * 1e6,
            (e[0] / ok as f64).sqrt(),
            (e[1] / ok as f64).sqrt()
        );
    }
}
