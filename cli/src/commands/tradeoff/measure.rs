//! Timing and errors of one configuration on one scene, through the public API only.

use crate::commands::tradeoff::synthetic::Scene;
use crate::failure::Failure;
use crate::flags::checks::{Given, config_failure};
use crate::tradeoff_model::HChoice;
use crate::tradeoff_model::Measurement;
use crate::tradeoff_model::Region;
use crate::tradeoff_model::Request;
use crate::tradeoff_model::Variant;
use crate::tradeoff_model::sizing_radius;
use ksph::multi_index;
use ksph::request::Quantity;
use ksph::{Approximator, Backend, Config, Error, Evaluation, KernelKind, MultiIndex, Neighbourhood};
use ksph::{Smoothing, Stencils};
use rayon::prelude::*;
use std::time::Instant;

/// Targets per block: stencils are built, applied and dropped block by block, so that memory
/// stays bounded in 3-D at high order.
pub const BLOCK: usize = 4096;
/// Targets of the untimed warm-up run of each configuration.
pub const WARM_UP: usize = 512;
pub fn smoothing_for(req: &Request, kernel: KernelKind, dx: f64) -> Smoothing {
    match req.h {
        HChoice::HOverDx(x) => Smoothing::Fixed(x * dx),
        HChoice::SupportOverDx(s) => Smoothing::Fixed(s * dx / sizing_radius(kernel)),
        HChoice::Adaptive(n) => Smoothing::Adaptive { neighbours: n },
    }
}

/// An `Approximator::new` error with the flag it is about (the one table of `flags::checks`).
pub fn library_failure(req: &Request, variant: &Variant, e: Error) -> Failure {
    let given = Given {
        order: format!("--max-order {}", req.max_order),
        kernel: format!("--kernels {}", variant.kernel),
        neighbours: match req.h {
            HChoice::Adaptive(n) => Some(n),
            _ => None,
        },
        fast_gauss: variant.fast_gauss,
        one_width: "give --support-over-dx S or --h-over-dx X",
        ..Given::default()
    };
    config_failure(&given, e)
}

/// Gathers every target's neighbourhood, in parallel chunks as the library does; returns the
/// total neighbour count (so that the work cannot be optimised away).
pub fn search(approx: &Approximator<'_>, points: &[[f64; 3]]) -> usize {
    points
        .par_chunks(256)
        .map_init(Neighbourhood::default, |nb, chunk| {
            chunk
                .iter()
                .map(|x| {
                    approx.neighbourhood(x, nb);
                    nb.len()
                })
                .sum::<usize>()
        })
        .sum()
}

pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Adds the errors of targets `offset..offset + eval.len()` of the scene.
pub fn accumulate(m: &mut Measurement, scene: &Scene, eval: &Evaluation, offset: usize, support: f64) {
    let dim = scene.dim;
    let kept = eval.derivatives();
    let index_of = |a: MultiIndex| {
        scene
            .derivatives
            .iter()
            .position(|&b| b == a)
            .expect("exact up to every order")
    };
    let exact_rows: Vec<usize> = kept.iter().map(|&a| index_of(a)).collect();
    let firsts = multi_index::of_degree(dim, 1);
    let seconds = multi_index::of_degree(dim, 2);
    let pos = |a: MultiIndex| kept.iter().position(|&b| b == a);
    let first_pos: Option<Vec<usize>> = firsts.iter().map(|&a| pos(a)).collect();
    let second_pos: Option<Vec<usize>> = seconds.iter().map(|&a| pos(a)).collect();
    let mut e = vec![0.0; kept.len()];
    for t in 0..eval.len() {
        let g = offset + t;
        let region = if scene.to_boundary[g] < support * eval.scale(t) {
            Region::Boundary
        } else {
            Region::Interior
        };
        for r in [region, Region::All] {
            *m.targets.entry(r).or_default() += 1;
        }
        let Some(row) = eval.row(t, 0) else {
            for r in [region, Region::All] {
                *m.failed.entry(r).or_default() += 1;
            }
            continue;
        };
        for (i, (&v, &x)) in row.iter().zip(&exact_rows).enumerate() {
            e[i] = v - scene.exact[x][g];
        }
        let mut add = |q: Quantity, v: f64| {
            for r in [region, Region::All] {
                m.errors.entry((r, q)).or_default().add(v);
            }
        };
        for (i, &a) in kept.iter().enumerate() {
            add(Quantity::Derivative(a), e[i].abs());
        }
        if let Some(p) = &first_pos {
            add(Quantity::Gradient, p.iter().map(|&i| e[i] * e[i]).sum::<f64>().sqrt());
        }
        if let Some(p) = &second_pos {
            // Frobenius norm of the symmetric Hessian: off-diagonal entries count twice.
            let frob: f64 = p
                .iter()
                .zip(&seconds)
                .map(|(&i, a)| {
                    if a.0.contains(&2) {
                        e[i] * e[i]
                    } else {
                        2.0 * e[i] * e[i]
                    }
                })
                .sum();
            add(Quantity::Hessian, frob.sqrt());
            let lap: f64 = p
                .iter()
                .zip(&seconds)
                .filter(|(_, a)| a.0.contains(&2))
                .map(|(&i, _)| e[i])
                .sum();
            add(Quantity::Laplacian, lap.abs());
        }
    }
}

pub fn measure(
    req: &Request,
    scene: &Scene,
    variant: Variant,
    repeat: usize,
    progress: &dyn Fn(usize),
) -> Result<Measurement, Failure> {
    if let Some(tolerance) = variant.fast_gauss {
        return measure_fast_gauss(req, scene, variant, tolerance, repeat, progress);
    }
    let smoothing = smoothing_for(req, variant.kernel, scene.dx);
    // Λ̂ is one of the figures the trade-off reports; it is not judged here (no threshold), so the
    // accuracy figures cover the same targets as without it. The stencils have their weights
    // anyway, so Λ̂ costs them one sum.
    let config = Config::new(variant.kernel, variant.order, smoothing)
        .method(variant.method)
        .lambda_max(f64::INFINITY);
    let approx = Approximator::new(&scene.particles, config).map_err(|e| library_failure(req, &variant, e))?;
    let n = scene.len();
    let dim = scene.dim;
    let lib = |e: Error| Failure(e.to_string());
    let fields: [&[f64]; 1] = [&scene.f];
    // Untimed: starts the thread pool and faults the buffers in.
    let warm = WARM_UP.min(n);
    approx
        .stencils(&scene.coords[..warm * dim])
        .and_then(|s| s.apply(&fields))
        .map_err(lib)?;
    let mut m = Measurement::new(variant, scene.len(), scene.dx);
    let mut lambdas = Vec::new();
    let mut passes: Vec<[f64; 3]> = Vec::with_capacity(repeat);
    let mut sum_h = 0.0;
    let mut sum_nb = 0usize;
    let mut checksum = 0usize;
    for pass in 0..repeat {
        let mut t = [0.0; 3];
        for start in (0..n).step_by(BLOCK) {
            let end = (start + BLOCK).min(n);
            let t0 = Instant::now();
            checksum = checksum.wrapping_add(search(&approx, &scene.points[start..end]));
            let t1 = Instant::now();
            let stencils: Stencils = approx.stencils(&scene.coords[start * dim..end * dim]).map_err(lib)?;
            let t2 = Instant::now();
            let eval = stencils.apply(&fields).map_err(lib)?;
            let t3 = Instant::now();
            if pass + 1 == repeat {
                lambdas.extend(
                    (0..stencils.len())
                        .filter_map(|i| stencils.lambda(i))
                        .filter(|l| l.is_finite()),
                );
                for i in 0..stencils.len() {
                    *m.statuses.entry(stencils.outcome(i).status).or_default() += 1;
                }
            }
            drop(stencils);
            let search_s = (t1 - t0).as_secs_f64();
            t[0] += search_s;
            t[1] += ((t2 - t1).as_secs_f64() - search_s).max(0.0);
            t[2] += (t3 - t2).as_secs_f64();
            if pass + 1 == repeat {
                for i in 0..eval.len() {
                    sum_h += eval.scale(i);
                    sum_nb += eval.neighbour_count(i);
                }
                accumulate(&mut m, scene, &eval, start, sizing_radius(variant.kernel));
            }
            progress(end - start);
        }
        passes.push(t.map(|s| s * 1e6 / n as f64));
    }
    std::hint::black_box(checksum);
    for (phase, time) in m.times.iter_mut().enumerate() {
        *time = median(passes.iter().map(|p| p[phase]).collect());
    }
    m.h = sum_h / n as f64;
    m.neighbours = sum_nb as f64 / n as f64;
    if !lambdas.is_empty() {
        let max = lambdas.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        m.lambda = Some((median(lambdas), max));
    }
    Ok(m)
}

/// A fast-Gauss row: no stencils on that backend, so one [`Approximator::evaluate`] of every
/// target (the transform of the particles' weights, then each target's moments and solve) is
/// timed whole, into the assembly + solve phase, and its derivatives give the errors. All targets
/// in one call, not in blocks as the stencils are: the transform is built once per evaluation,
/// and an evaluation holds only its values.
pub fn measure_fast_gauss(
    req: &Request,
    scene: &Scene,
    variant: Variant,
    tolerance: f64,
    repeat: usize,
    progress: &dyn Fn(usize),
) -> Result<Measurement, Failure> {
    let smoothing = smoothing_for(req, variant.kernel, scene.dx);
    let config = Config::new(variant.kernel, variant.order, smoothing).backend(Backend::FastGauss { tolerance });
    let approx = Approximator::new(&scene.particles, config).map_err(|e| library_failure(req, &variant, e))?;
    let n = scene.len();
    let dim = scene.dim;
    let lib = |e: Error| Failure(e.to_string());
    let fields: [&[f64]; 1] = [&scene.f];
    // Untimed: starts the thread pool and faults the buffers in.
    let warm = WARM_UP.min(n);
    approx.evaluate(&scene.coords[..warm * dim], &fields).map_err(lib)?;
    let mut m = Measurement::new(variant, scene.len(), scene.dx);
    let mut passes = Vec::with_capacity(repeat);
    let mut last = None;
    for _ in 0..repeat {
        let t0 = Instant::now();
        let eval = approx.evaluate(&scene.coords, &fields).map_err(lib)?;
        passes.push(t0.elapsed().as_secs_f64() * 1e6 / n as f64);
        progress(n);
        last = Some(eval);
    }
    let eval = last.expect("--repeat is at least 1");
    for t in 0..eval.len() {
        *m.statuses.entry(eval.status(t)).or_default() += 1;
    }
    accumulate(&mut m, scene, &eval, 0, sizing_radius(variant.kernel));
    m.times = [0.0, median(passes), 0.0];
    m.h = (0..n).map(|t| eval.scale(t)).sum::<f64>() / n as f64;
    m.neighbours = (0..n).map(|t| eval.neighbour_count(t) as f64).sum::<f64>() / n as f64;
    Ok(m)
}
