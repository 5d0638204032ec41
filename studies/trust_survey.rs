//! Does `ok` mean right? The survey behind the amplification threshold
//! (`system::DEFAULT_LAMBDA_MAX`) and docs/stability.md, "The amplification threshold".
//!
//! For every case — 2-D and 3-D; lattice, jittered and Halton points; every kernel smooth enough;
//! orders 1–4; `h/Δx` at the advised value of docs/method.md §7 and 25 % above it; neighbours by
//! fixed `h` and by a neighbour count (`Smoothing::Adaptive`, as many as the fixed `h` sees in the
//! interior) — targets are placed at `δ Δx` inside a face, an edge (3-D) and a corner of the
//! particles' bounding box, `δ` from 0.01 to 0.5, three positions along the face each. At each
//! target ksph solves (default `rcond_min`, no amplification threshold, so that every candidate
//! threshold can be judged afterwards) and a weighted least-squares fit on the same neighbours
//! (tests/common/least_squares.rs: Compadre's weighting, column-pivoted QR) gives the yardstick.
//! The error is the largest scaled derivative error `max_α |ĉ_α − H^{|α|} D^α f| / max_j |f_j|` on
//! Franke's function.
//!
//! A target is *wrongly ok* under a threshold when ksph calls it ok (rcond and `Λ̂` pass) and its
//! error exceeds 10× the least-squares error (or that fit's rounding floor `(n + 4M) ε κ₁`). Ordinary targets —
//! the particles in the interior, at the edges and at the corners of lattice, jittered, Halton and
//! random layouts at the advised `h/Δx` — must all pass the threshold.
//!
//! Also the cure (`Config::support`, adaptive support): how many of the flagged targets it recovers.
//!
//! `cargo run --release -p ksph-studies --example trust_survey` (`-- --quick` for a smaller run).

#[path = "../tests/common/least_squares.rs"]
mod least_squares;
mod support;

use ksph::scene::{self, Layout, SplitMix64, TestFunction};
use ksph::system::{self, Workspace};
use ksph::{Approximator, Config, KernelKind, Neighbourhood, ParticleSet, Smoothing, Status, multi_index};
use support::*;

/// The candidate thresholds on `Λ̂`, in units of `10^k` (the default is 10: `10^{k+1}`).
const THRESHOLDS: [f64; 6] = [1.0, 3.0, 10.0, 30.0, 100.0, f64::INFINITY];

/// The advised `h/Δx` of docs/method.md §7 (3-D at k = 4 is not in that table: the 2-D value).
fn advised(kind: KernelKind, d: usize, k: u32) -> f64 {
    let wide = kind.support_radius() > 2.5;
    match (k, wide) {
        (1, _) => 1.0,
        (2, true) => 1.0,
        (2, false) => 1.3,
        (3, true) => 1.2,
        (3, false) if d == 1 => 1.6,
        (3, false) => 2.0,
        (_, true) if d == 1 => 1.8,
        (_, true) => 1.5,
        (_, false) => 2.5,
    }
}

/// One surveyed target.
#[derive(Clone, Copy)]
struct Seen {
    status: Status,
    rcond: f64,
    lambda: f64,
    /// `10^k`, the unit of the thresholds.
    unit: f64,
    err: f64,
    wls: f64,
    /// The fit's own rounding floor `(n + 4M) ε κ₁` (tests/common/least_squares.rs).
    floor: f64,
}

impl Seen {
    /// Ok under the threshold `t`.
    fn ok_under(&self, t: f64) -> bool {
        self.status.is_ok() && self.lambda <= t * self.unit
    }

    fn wrong(&self) -> bool {
        self.err > 10.0 * self.yardstick()
    }

    /// The least-squares error, or its rounding floor if that is larger.
    fn yardstick(&self) -> f64 {
        self.wls.max(self.floor)
    }
}

struct Scene {
    particles: ParticleSet,
    f: Vec<f64>,
    lo: [f64; 3],
    hi: [f64; 3],
    dx: f64,
}

fn scene(layout: Layout, d: usize, side: usize, seed: u64) -> Scene {
    let (pts, dx) = scene::layout(layout, d, side.pow(d as u32), seed);
    let coords: Vec<f64> = pts.iter().flat_map(|p| p[..d].to_vec()).collect();
    let particles = ParticleSet::new(d, &coords)
        .unwrap()
        .with_volumes(vec![dx.powi(d as i32); pts.len()])
        .unwrap();
    let f = pts.iter().map(|p| TestFunction::Franke.value(p, d)).collect();
    let mut lo = [0.0; 3];
    let mut hi = [0.0; 3];
    for i in 0..d {
        lo[i] = pts.iter().map(|p| p[i]).fold(f64::INFINITY, f64::min);
        hi[i] = pts.iter().map(|p| p[i]).fold(f64::NEG_INFINITY, f64::max);
    }
    Scene {
        particles,
        f,
        lo,
        hi,
        dx,
    }
}

/// Targets `δ Δx` inside a face, an edge (3-D) and a corner, three positions each, with their
/// place name.
fn near_boundary_targets(s: &Scene, d: usize, rng: &mut SplitMix64) -> Vec<([f64; 3], &'static str, f64)> {
    let mut out = Vec::new();
    let places: &[(&str, usize)] = if d == 3 {
        &[("face", 1), ("edge", 2), ("corner", 3)]
    } else {
        &[("face", 1), ("corner", 2)]
    };
    for delta in [0.01, 0.02, 0.05, 0.07, 0.1, 0.2, 0.3, 0.5] {
        for &(name, near) in places {
            for _ in 0..3 {
                let mut x = [0.0; 3];
                for (i, xi) in x.iter_mut().enumerate().take(d) {
                    *xi = if i < near {
                        s.lo[i] + delta * s.dx
                    } else {
                        let u = 0.35 + 0.3 * rng.uniform();
                        s.lo[i] + u * (s.hi[i] - s.lo[i])
                    };
                }
                out.push((x, name, delta));
            }
        }
    }
    out
}

/// How a target's neighbours are chosen.
#[derive(Clone, Copy, PartialEq)]
enum Choice {
    /// One `h` for every target.
    Fixed,
    /// `Smoothing::Adaptive`: the N nearest, N as many as a fixed `h` sees in the interior.
    Neighbours,
    /// Compadre's window: the `M` nearest, then every particle within `multiplier` times the
    /// distance of the `M`-th (here: the support radius `R h` set to that distance).
    Window(f64),
}

impl Choice {
    fn name(self) -> String {
        match self {
            Choice::Fixed => "fixed h".into(),
            Choice::Neighbours => "neighbours".into(),
            Choice::Window(m) => format!("window ×{m}"),
        }
    }
}

/// The smoothing length of Compadre's window at `x`: `R h = multiplier · d_M`.
fn window_h(s: &Scene, x: &[f64; 3], m: usize, multiplier: f64, support: f64) -> f64 {
    let d = s.particles.dim();
    let mut dist: Vec<f64> = s
        .particles
        .positions()
        .iter()
        .map(|p| (0..d).map(|i| (p[i] - x[i]).powi(2)).sum::<f64>().sqrt())
        .collect();
    dist.sort_by(f64::total_cmp);
    multiplier * dist[m - 1] / support
}

/// ksph (no amplification threshold) and the least-squares fit at one target.
fn judge(approx: &Approximator<'_>, s: &Scene, x: &[f64; 3], nb: &mut Neighbourhood, ws: &mut Workspace) -> Seen {
    let d = s.particles.dim();
    approx.neighbourhood(x, nb);
    let mut spec = approx.spec().clone();
    spec.amplification = true;
    spec.lambda_max = f64::INFINITY;
    let k = spec.order;
    let alphas = multi_index::up_to(d, k);
    let mut out = vec![0.0; alphas.len()];
    let o = system::solve(nb, &spec, &[&s.f], ws, &mut out);
    let fmax = nb
        .index
        .iter()
        .map(|&j| s.f[j as usize].abs())
        .fold(0.0, f64::max)
        .max(1e-300);
    let exact: Vec<f64> = alphas
        .iter()
        .map(|&a| TestFunction::Franke.derivative(a, x, d) * nb.scale.powi(a.degree() as i32))
        .collect();
    let scaled_err = |c: &[f64], unscaled: bool| {
        alphas
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let v = if unscaled {
                    c[i] * nb.scale.powi(a.degree() as i32)
                } else {
                    c[i]
                };
                (v - exact[i]).abs() / fmax
            })
            .fold(0.0, f64::max)
    };
    let err = if o.status.is_ok() {
        scaled_err(&out, true)
    } else {
        f64::NAN
    };
    let values: Vec<f64> = nb.index.iter().map(|&j| s.f[j as usize]).collect();
    let support = approx.spec().kernel.support_radius();
    let fit = least_squares::solve(nb, k, support, &values);
    let wls = fit.as_ref().map_or(f64::NAN, |c| scaled_err(&c.scaled, false));
    let floor = fit.as_ref().map_or(f64::NAN, least_squares::Fit::floor);
    Seen {
        status: o.status,
        rcond: o.rcond.unwrap_or(f64::NAN),
        lambda: o.lambda.unwrap_or(f64::NAN),
        unit: 10f64.powi(k as i32),
        err,
        wls,
        floor,
    }
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    println!("# Trust survey: does `ok` mean right?\n");
    println!(
        "`cargo run --release -p ksph-studies --example trust_survey{}`; {}.\n",
        if quick { " -- --quick" } else { "" },
        machine()
    );
    let part: String = arg("--part", "all".to_string());
    if part == "all" || part == "ordinary" {
        ordinary(quick);
    }
    if part == "all" || part == "near" {
        near_boundary(quick);
    }
}

/// The `Λ̂` of ordinary particle targets at the advised `h/Δx`: the floor of any threshold.
fn ordinary(quick: bool) {
    println!("## Ordinary targets: Λ̂ at the particles, advised h/Δx, fixed h\n");
    println!("| d | k | layout | targets | median Λ̂ | 99 % | max Λ̂ | where the max is |");
    println!("|---|---|---|---|---|---|---|---|");
    let mut overall = 0.0f64;
    for d in [2usize, 3] {
        for k in 1..=4u32 {
            for layout in [Layout::Lattice, Layout::Jittered, Layout::Halton, Layout::Random] {
                let side = if d == 2 {
                    if quick { 16 } else { 24 }
                } else if quick {
                    8
                } else {
                    11
                };
                let s = scene(layout, d, side, 7);
                let (mut all, mut worst, mut at) = (Vec::new(), 0.0f64, String::new());
                for kind in kernels_for(k) {
                    let h = advised(kind, d, k) * s.dx;
                    let config = Config::new(kind, k, Smoothing::Fixed(h)).lambda_max(f64::INFINITY);
                    let approx = Approximator::new(&s.particles, config).unwrap();
                    let eval = approx.evaluate_at_particles(&[&s.f]).unwrap();
                    for t in 0..eval.len() {
                        if let Some(l) = eval.lambda(t) {
                            all.push(l);
                            if l > worst {
                                worst = l;
                                at = format!("{kind}, particle {t}");
                            }
                        }
                    }
                }
                overall = overall.max(worst);
                println!(
                    "| {d} | {k} | {} | {} | {} | {} | {} | {at} |",
                    layout.name(),
                    all.len(),
                    cell(quantile(&mut all, 0.5)),
                    cell(quantile(&mut all, 0.99)),
                    cell(worst)
                );
            }
        }
    }
    println!("\nLargest Λ̂ of an ordinary target: {}.\n", cell(overall));
}

fn near_boundary(quick: bool) {
    println!("## Targets near the boundary: wrongly ok per threshold\n");
    println!(
        "Per case group: targets, not ok by rcond or neighbours, then for each threshold on Λ̂ the \
         targets that are ok but wrong (error > 10× least squares) and the targets flagged by Λ̂ alone \
         that were right.\n"
    );
    print!("| d | k | layout | smoothing | h/Δx | targets | rcond/too few |");
    for t in THRESHOLDS {
        print!(" wrong ok @{}·10^k | flagged right @{}·10^k |", cell(t), cell(t));
    }
    println!();
    println!("|---|---|---|---|---|---|---|{}", "---|---|".repeat(THRESHOLDS.len()));
    let mut totals = vec![(0usize, 0usize); THRESHOLDS.len()];
    let mut total_targets = 0usize;
    // Flagged by the defaults, recovered by the cure, recovered and right.
    let mut cure = (0usize, 0usize, 0usize);
    let mut examples: Vec<(f64, String)> = Vec::new();
    for d in [2usize, 3] {
        for k in 1..=4u32 {
            for layout in [Layout::Lattice, Layout::Jittered, Layout::Halton] {
                let side = if d == 2 {
                    if quick { 20 } else { 30 }
                } else if quick {
                    12
                } else {
                    16
                };
                let s = scene(layout, d, side, 11);
                let mut rng = SplitMix64::new(5 + k as u64);
                let targets = near_boundary_targets(&s, d, &mut rng);
                let choices = [
                    (1.0, Choice::Fixed),
                    (1.0, Choice::Neighbours),
                    (1.25, Choice::Fixed),
                    (1.25, Choice::Neighbours),
                    (1.0, Choice::Window(1.5)),
                    (1.0, Choice::Window(2.0)),
                ];
                for (factor, choice) in choices {
                    {
                        let mut seen = Vec::new();
                        for kind in kernels_for(k) {
                            let hdx = advised(kind, d, k) * factor;
                            let m = multi_index::count(d, k);
                            let smoothing = match choice {
                                Choice::Neighbours => {
                                    let r = kind.support_radius() * hdx;
                                    let ball = if d == 2 {
                                        std::f64::consts::PI * r * r
                                    } else {
                                        4.0 / 3.0 * std::f64::consts::PI * r.powi(3)
                                    };
                                    Smoothing::Adaptive {
                                        neighbours: (ball.round() as usize).max(m),
                                    }
                                }
                                _ => Smoothing::Fixed(hdx * s.dx),
                            };
                            let approx = Approximator::new(&s.particles, Config::new(kind, k, smoothing)).unwrap();
                            let (mut nb, mut ws) = (Neighbourhood::default(), Workspace::default());
                            for (x, place, delta) in &targets {
                                let windowed;
                                let approx = if let Choice::Window(mult) = choice {
                                    let h = window_h(&s, x, m, mult, kind.support_radius());
                                    windowed =
                                        Approximator::new(&s.particles, Config::new(kind, k, Smoothing::Fixed(h)))
                                            .unwrap();
                                    &windowed
                                } else {
                                    &approx
                                };
                                let v = judge(approx, &s, x, &mut nb, &mut ws);
                                // The cure (Support::adaptive(): h × 1.25, 1.5625, 1.95) where the
                                // default flags the target.
                                if !v.ok_under(10.0) {
                                    cure.0 += 1;
                                    let h0 = nb.scale;
                                    for f in [1.25, 1.5625, 1.953125] {
                                        let wider = Approximator::new(
                                            &s.particles,
                                            Config::new(kind, k, Smoothing::Fixed(h0 * f)),
                                        )
                                        .unwrap();
                                        let c = judge(&wider, &s, x, &mut nb, &mut ws);
                                        if c.ok_under(10.0) {
                                            cure.1 += 1;
                                            cure.2 += usize::from(!c.wrong());
                                            break;
                                        }
                                    }
                                }
                                if v.ok_under(10.0) && v.wrong() {
                                    examples.push((
                                        v.err / v.yardstick(),
                                        format!(
                                            "d={d} k={k} {} {kind} {} h/Δx={hdx:.2} {place} δ={delta}: err {} vs least squares {}, Λ̂ {}, rcond {}",
                                            layout.name(),
                                            choice.name(),
                                            cell(v.err),
                                            cell(v.wls),
                                            cell(v.lambda),
                                            cell(v.rcond)
                                        ),
                                    ));
                                }
                                seen.push(v);
                            }
                        }
                        let failed = seen.iter().filter(|v| !v.status.is_ok()).count();
                        print!(
                            "| {d} | {k} | {} | {} | {factor}× | {} | {failed} |",
                            layout.name(),
                            choice.name(),
                            seen.len()
                        );
                        total_targets += seen.len();
                        for (i, &t) in THRESHOLDS.iter().enumerate() {
                            let wrong = seen.iter().filter(|v| v.ok_under(t) && v.wrong()).count();
                            let flagged_right = seen
                                .iter()
                                .filter(|v| v.status.is_ok() && !v.ok_under(t) && !v.wrong())
                                .count();
                            totals[i].0 += wrong;
                            totals[i].1 += flagged_right;
                            print!(" {wrong} | {flagged_right} |");
                        }
                        println!();
                    }
                }
            }
        }
    }
    println!("\n{total_targets} targets in all.\n");
    println!("| threshold (× 10^k) | wrongly ok | flagged though right |");
    println!("|---|---|---|");
    for (i, &t) in THRESHOLDS.iter().enumerate() {
        println!("| {} | {} | {} |", cell(t), totals[i].0, totals[i].1);
    }
    println!(
        "\nThe cure (adaptive support, h × 1.25 per step up to 2×): of the {} targets the defaults flag, it \
         recovers {} ({} of them within 10× the least-squares error at the h used).\n",
        cure.0, cure.1, cure.2
    );
    examples.sort_by(|a, b| b.0.total_cmp(&a.0));
    println!("\nWorst wrongly-ok targets under the default threshold (error ÷ least-squares error):\n");
    for (r, e) in examples.iter().take(25) {
        println!("- {}×: {e}", cell(*r));
    }
    println!();
}
