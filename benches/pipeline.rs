//! The other phases, per target, on the built-in kind of scene (2-D Halton points, Franke's
//! function, Gaussian at h = 1.3 Δx, order 2, targets = particles):
//! - `solve`: the generated unrolled LU + solve against the const-generic `ksph::solve::lu` and
//!   nalgebra's static-size and dynamic LU (2-D k = 2..4 and 3-D k = 3),
//!   on the same interior system `Â` (the generated path also computes rcond, not timed here);
//! - `search`: the neighbour search of every target through the public API (k-d tree);
//! - `stencils`: building the stencils, applying them to 1 and to 10 fields;
//! - `evaluate`: the whole fused pipeline (cell list, assembly, solve, apply) for 1 and 10 fields.
//!
//! `cargo bench -p ksph --bench pipeline`; `python3 benches/summarize.py` prints every group as µs per
//! target.

use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, BenchmarkId, Criterion, criterion_group, criterion_main};
use ksph::generated::{Lu, LuVisitor, visit_lu};
use ksph::scene::{Layout, TestFunction, layout};
use ksph::{Approximator, Config, Kernel, KernelKind, Neighbourhood, ParticleSet, Smoothing};
use nalgebra::{DMatrix, DVector, SMatrix, SVector};
use std::hint::black_box;

const N: usize = 16_384;

struct Scene {
    particles: ParticleSet,
    fields: Vec<Vec<f64>>,
    h: f64,
}

fn scene() -> Scene {
    // One thread, as the per-target benches and the README's tables: the phases then read as
    // single-core cost per target (`build_global` fails harmlessly when called again).
    let _ = rayon::ThreadPoolBuilder::new().num_threads(1).build_global();
    let (pts, dx) = layout(Layout::Halton, 2, N, 0);
    let coords: Vec<f64> = pts.iter().flat_map(|p| p[..2].to_vec()).collect();
    let particles = ParticleSet::new(2, &coords)
        .unwrap()
        .with_volumes(vec![1.0 / N as f64; N])
        .unwrap();
    // Ten different fields: Franke's function shifted and scaled.
    let fields = (0..10)
        .map(|i| {
            pts.iter()
                .map(|p| (1.0 + i as f64) * TestFunction::Franke.value(p, 2) + i as f64)
                .collect()
        })
        .collect();
    Scene {
        particles,
        fields,
        h: 1.3 * dx,
    }
}

/// Times the generated LU + solve of one system given row-major.
struct GeneratedSolve<'a, 'g, 'c> {
    a: &'a [f64],
    b: &'a [f64],
    group: &'g mut BenchmarkGroup<'c, WallTime>,
    name: String,
}

impl LuVisitor for GeneratedSolve<'_, '_, '_> {
    type Output = ();
    fn visit<const M: usize, L: Lu<M>>(self) {
        let a: [[f64; M]; M] = std::array::from_fn(|i| std::array::from_fn(|j| self.a[i * M + j]));
        let b: [f64; M] = std::array::from_fn(|i| self.b[i]);
        self.group
            .bench_function(BenchmarkId::new("generated", &self.name), |bench| {
                bench.iter(|| {
                    let (mut lu, mut x, mut piv) = (black_box(a), black_box(b), [0usize; M]);
                    let ok = L::factor(&mut lu, &mut piv);
                    L::solve(&lu, &piv, &mut x);
                    black_box((ok, x))
                })
            });
        // The same factorisation written once as const-generic loops (`ksph::solve::lu`), which
        // gives the same bits: is the unrolled code worth generating?
        self.group
            .bench_function(BenchmarkId::new("const-generic", &self.name), |bench| {
                bench.iter(|| {
                    let (mut lu, mut x, mut piv) = (black_box(a), black_box(b), [0usize; M]);
                    let ok = ksph::solve::lu::factor(&mut lu, &mut piv);
                    ksph::solve::lu::solve(&lu, &piv, &mut x);
                    black_box((ok, x))
                })
            });
    }
}

macro_rules! static_lu {
    ($c:expr, $name:expr, $m:literal, $a:expr, $b:expr) => {{
        let a = SMatrix::<f64, $m, $m>::from_row_slice($a);
        let b = SVector::<f64, $m>::from_column_slice($b);
        $c.bench_function(BenchmarkId::new("nalgebra-static", $name), |bench| {
            bench.iter(|| black_box(black_box(a).lu().solve(&black_box(b))))
        });
    }};
}

fn solve(c: &mut Criterion) {
    let s = scene();
    let mut group = c.benchmark_group("solve");
    // A 3-D scene for the largest default system, (3, 3) with 20 unknowns.
    let (pts3, dx3) = layout(Layout::Halton, 3, 4096, 0);
    let coords3: Vec<f64> = pts3.iter().flat_map(|p| p.to_vec()).collect();
    let particles3 = ParticleSet::new(3, &coords3)
        .unwrap()
        .with_volumes(vec![1.0 / 4096.0; 4096])
        .unwrap();
    let field3: Vec<f64> = pts3.iter().map(|p| TestFunction::Franke.value(p, 3)).collect();
    for (d, k) in [(2usize, 2u32), (2, 3), (2, 4), (3, 3)] {
        let (particles, h, field) = if d == 2 {
            (&s.particles, s.h, &s.fields[0])
        } else {
            (&particles3, 1.3 * dx3, &field3)
        };
        let kernel = Kernel::new(KernelKind::Gaussian, d, k).unwrap();
        let approx = Approximator::new(particles, Config::new(KernelKind::Gaussian, k, Smoothing::Fixed(h))).unwrap();
        let mut nb = Neighbourhood::default();
        approx.neighbourhood(&[0.5, 0.5, if d == 3 { 0.5 } else { 0.0 }], &mut nb);
        let (a, w, _) = ksph::reference::assemble(&nb, &kernel, k);
        let m = a.nrows();
        let f: Vec<f64> = nb.index.iter().map(|&j| field[j as usize]).collect();
        let b = &w * DVector::from_column_slice(&f);
        let row_major: Vec<f64> = (0..m * m).map(|i| a[(i / m, i % m)]).collect();
        let name = format!("d{d}k{k}_m{m}");
        let visitor = GeneratedSolve {
            a: &row_major,
            b: b.as_slice(),
            group: &mut group,
            name: name.clone(),
        };
        if visit_lu(d, k, visitor).is_none() {
            eprintln!("({d}, {k}) is not generated in this build: no generated solve to time");
        }
        match m {
            6 => static_lu!(group, &name, 6, &row_major, b.as_slice()),
            10 => static_lu!(group, &name, 10, &row_major, b.as_slice()),
            15 => static_lu!(group, &name, 15, &row_major, b.as_slice()),
            20 => static_lu!(group, &name, 20, &row_major, b.as_slice()),
            _ => unreachable!("the cases above have 6, 10, 15 or 20 unknowns"),
        }
        let dynamic = DMatrix::from_row_slice(m, m, &row_major);
        group.bench_function(BenchmarkId::new("nalgebra-dynamic", &name), |bench| {
            bench.iter(|| black_box(black_box(dynamic.clone()).lu().solve(&black_box(b.clone()))))
        });
    }
    group.finish();
}

/// The phases over the whole scene; criterion's time per iteration divided by `N` is the time
/// per target.
fn phases(c: &mut Criterion) {
    let s = scene();
    let approx = Approximator::new(
        &s.particles,
        Config::new(KernelKind::Gaussian, 2, Smoothing::Fixed(s.h)),
    )
    .unwrap();
    let positions = s.particles.positions();
    let one: Vec<&[f64]> = vec![&s.fields[0]];
    let ten: Vec<&[f64]> = s.fields.iter().map(|f| f.as_slice()).collect();
    let mut group = c.benchmark_group(format!("scene_n{N}"));
    group.sample_size(10);
    group.bench_function("search", |bench| {
        let mut nb = Neighbourhood::default();
        bench.iter(|| {
            let mut total = 0;
            for p in positions {
                approx.neighbourhood(p, &mut nb);
                total += nb.len();
            }
            black_box(total)
        })
    });
    group.bench_function("stencils/build", |bench| {
        bench.iter(|| black_box(approx.stencils_at_particles().unwrap()))
    });
    let stencils = approx.stencils_at_particles().unwrap();
    group.bench_function("stencils/apply_1", |bench| {
        bench.iter(|| black_box(stencils.apply(&one).unwrap()))
    });
    group.bench_function("stencils/apply_10", |bench| {
        bench.iter(|| black_box(stencils.apply(&ten).unwrap()))
    });
    group.bench_function("evaluate/fields_1", |bench| {
        bench.iter(|| black_box(approx.evaluate_at_particles(&one).unwrap()))
    });
    group.bench_function("evaluate/fields_10", |bench| {
        bench.iter(|| black_box(approx.evaluate_at_particles(&ten).unwrap()))
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).warm_up_time(std::time::Duration::from_millis(300)).measurement_time(std::time::Duration::from_millis(1500));
    targets = solve, phases
}
criterion_main!(benches);
