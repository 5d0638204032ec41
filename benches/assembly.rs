//! Assembly + solve per target, per `(d, k)`: the generated path against the reference path, on
//! interior neighbourhoods of Halton points (about 45 neighbours in 2-D, 100 in 3-D, as in the
//! README's table). `python3 benches/summarize.py` prints the medians and ratios afterwards.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use ksph::scene::{Layout, TestFunction, layout};
use ksph::system::{self, Backend, SystemSpec, Workspace};
use ksph::{Approximator, Config, KernelKind, Neighbourhood, ParticleSet, Smoothing};
use std::hint::black_box;

/// An interior neighbourhood with about `target` neighbours for the Gaussian, and its field.
fn neighbourhood(dim: usize, target: f64) -> (Neighbourhood, Vec<f64>) {
    let (pts, dx) = layout(Layout::Halton, dim, [0, 4000, 10_000, 27_000][dim], 7);
    let coords: Vec<f64> = pts.iter().flat_map(|p| p[..dim].to_vec()).collect();
    let particles = ParticleSet::new(dim, &coords).unwrap();
    // Volume of the support ball (radius 3h) in units of Δx^d equals the neighbour count.
    let ball = [0.0, 2.0, std::f64::consts::PI, 4.0 / 3.0 * std::f64::consts::PI][dim];
    let h = (target / ball).powf(1.0 / dim as f64) * dx / 3.0;
    let approx = Approximator::new(&particles, Config::new(KernelKind::Gaussian, 0, Smoothing::Fixed(h))).unwrap();
    let mut nb = Neighbourhood::default();
    approx.neighbourhood(&[0.5, 0.5, 0.5], &mut nb);
    let f = pts.iter().map(|p| TestFunction::Franke.value(p, dim)).collect();
    (nb, f)
}

fn assembly_and_solve(c: &mut Criterion) {
    let mut group = c.benchmark_group("assemble+solve");
    for (d, k) in ksph::generated::GENERATED_PAIRS.iter().copied() {
        let (nb, f) = neighbourhood(d, if d == 3 { 100.0 } else { 45.0 });
        for backend in [Backend::Auto, Backend::Reference] {
            let mut spec = SystemSpec::new(ksph::Kernel::new(KernelKind::Gaussian, d, k).unwrap(), k);
            spec.backend = backend;
            let mut ws = Workspace::default();
            let mut out = vec![0.0; spec.rows.len()];
            let name = if backend == Backend::Auto {
                "generated"
            } else {
                "reference"
            };
            let id = BenchmarkId::new(name, format!("d{d}k{k}_n{}", nb.len()));
            group.bench_function(id, |b| {
                b.iter(|| {
                    let o = system::solve(black_box(&nb), &spec, &[&f], &mut ws, &mut out);
                    black_box((o, &out));
                })
            });
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).warm_up_time(std::time::Duration::from_millis(300)).measurement_time(std::time::Duration::from_millis(800));
    targets = assembly_and_solve
}
criterion_main!(benches);
