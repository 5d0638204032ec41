//! Times `system::solve` on one interior neighbourhood, for profiling:
//! `cargo run --release -p ksph-studies --example profile_solve -- DIM ORDER KERNEL ITERATIONS`.
use ksph::scene::{Layout, TestFunction, layout};
use ksph::system::{self, SystemSpec, Workspace};
use ksph::{Approximator, Config, KernelKind, Neighbourhood, ParticleSet, Smoothing};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dim: usize = args.get(1).map_or(2, |s| s.parse().unwrap());
    let k: u32 = args.get(2).map_or(2, |s| s.parse().unwrap());
    let kind: KernelKind = args.get(3).map_or("gaussian", |s| s.as_str()).parse().unwrap();
    let iters: usize = args.get(4).map_or(200000, |s| s.parse().unwrap());
    let (pts, dx) = layout(Layout::Halton, dim, [0, 4000, 10_000, 27_000][dim], 7);
    let coords: Vec<f64> = pts.iter().flat_map(|p| p[..dim].to_vec()).collect();
    let particles = ParticleSet::new(dim, &coords).unwrap();
    let target = if dim == 3 { 100.0 } else { 45.0 };
    let ball = [0.0, 2.0, std::f64::consts::PI, 4.0 / 3.0 * std::f64::consts::PI][dim];
    let r = kind.support_radius();
    let h = (target / ball).powf(1.0 / dim as f64) * dx / r;
    let approx = Approximator::new(&particles, Config::new(kind, 0, Smoothing::Fixed(h))).unwrap();
    let mut nb = Neighbourhood::default();
    approx.neighbourhood(&[0.5, 0.5, 0.5], &mut nb);
    let f: Vec<f64> = pts.iter().map(|p| TestFunction::Franke.value(p, dim)).collect();
    let spec = SystemSpec::new(ksph::Kernel::new(kind, dim, k).unwrap(), k);
    let mut ws = Workspace::default();
    let mut out = vec![0.0; spec.rows.len()];
    let t = std::time::Instant::now();
    let mut acc = 0.0;
    for _ in 0..iters {
        let o = system::solve(std::hint::black_box(&nb), &spec, &[&f], &mut ws, &mut out);
        acc += out[0] + o.rcond.unwrap_or(0.0);
    }
    let dt = t.elapsed().as_secs_f64() / iters as f64;
    println!(
        "d={dim} k={k} {kind} n={} : {:.3} µs/solve ({acc:.3})",
        nb.len(),
        dt * 1e6
    );
}
