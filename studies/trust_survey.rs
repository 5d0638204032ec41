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

/// The advised `h/Δx` (`ksph::advice`, docs/stability.md "Recommended h/Δx"); 3-D at k = 4 is
/// not in that table: the 2-D value.
fn advised(kind: KernelKind, d: usize, k: u32) -> f64 {
    ksph::advice::advised_h_over_dx(kind, d, k)
        .or_else(|| ksph::advice::advised_h_over_dx(kind, 2, k))
        .unwrap()
}

/// `x ≤ tau`, or no signal at all (NaN: the signal does not judge the target).
fn at_most(x: f64, tau: f64) -> bool {
    x.is_nan() || x <= tau
}

/// One surveyed target.
#[derive(Clone)]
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
    /// The fit at the data: the weighted RMS residual of the order-k fit at the neighbours over
    /// that of the order-(k − 1) fit on the same neighbours (NaN where order k − 1 failed).
    fit: f64,
    /// The error with `Refinement::Data`, NaN where that solve is not ok.
    err_refined: f64,
    /// Per kept derivative: (degree, scaled error, scaled estimate `|ĉ_k − ĉ_{k−1}|`); for the
    /// top degree, which has no lower-order twin, the largest estimate of degree k − 1.
    calibration: Vec<(u32, u32, f64, f64)>,
}

impl Seen {
    /// Ok under the threshold `t`.
    fn ok_under(&self, t: f64) -> bool {
        self.status.is_ok() && self.lambda <= t * self.unit
    }

    /// Ok under the threshold `t` on `Λ̂` and `tau` on the fit signal.
    fn ok_with_fit(&self, t: f64, tau: f64) -> bool {
        self.ok_under(t) && at_most(self.fit, tau)
    }

    fn wrong(&self) -> bool {
        self.err > 10.0 * self.yardstick()
    }

    /// The least-squares error, or its rounding floor if that is larger.
    fn yardstick(&self) -> f64 {
        self.wls.max(self.floor)
    }

    /// The value's error estimate (NaN at order 0).
    fn value_estimate(&self) -> f64 {
        self.calibration
            .iter()
            .find(|c| c.0 == 0 && c.1 > 0)
            .map_or(f64::NAN, |c| c.3)
    }

    /// The largest error estimate of the derivatives with a lower-order twin (scaled, over
    /// max|f_j|); NaN where there is none.
    fn estimate(&self) -> f64 {
        self.calibration
            .iter()
            .filter(|c| c.0 < c.1)
            .map(|c| c.3)
            .fold(f64::NAN, f64::max)
    }

    fn wrong_refined(&self) -> bool {
        self.err_refined > 10.0 * self.yardstick()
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

/// The RMS residual at the neighbours of the scaled Taylor coefficients `c` (the order of
/// `alphas`), weighted by the kernel times the volume, `|W_0j| ΔΩ_j` (the weights of
/// `Evaluation::fit_ratio`).
fn residual(
    nb: &Neighbourhood,
    kernel: &ksph::kernel::Kernel,
    alphas: &[ksph::MultiIndex],
    c: &[f64],
    values: &[f64],
) -> f64 {
    let d = nb.dim;
    let (mut num, mut den) = (0.0, 0.0);
    for (j, fj) in values.iter().enumerate().take(nb.len()) {
        let y = nb.offset[j].map(|v| v / nb.scale);
        let p: f64 = alphas
            .iter()
            .zip(c)
            .map(|(a, c)| c * a.monomial(&y) / a.factorial())
            .sum();
        let hj = nb.h.get(j).copied().unwrap_or(nb.scale);
        let w = (kernel.value(&nb.offset[j].map(|v| v / hj)) / hj.powi(d as i32) * nb.volume[j]).abs();
        num += w * (fj - p).powi(2);
        den += w;
    }
    (num / den.max(1e-300)).sqrt()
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
    let scale = |c: &[f64]| -> Vec<f64> {
        c.iter()
            .zip(&alphas)
            .map(|(v, a)| v * nb.scale.powi(a.degree() as i32))
            .collect()
    };
    let scaled_err = |c: &[f64]| {
        c.iter()
            .zip(&exact)
            .map(|(v, e)| (v - e).abs() / fmax)
            .fold(0.0, f64::max)
    };
    let values: Vec<f64> = nb.index.iter().map(|&j| s.f[j as usize]).collect();
    let (mut err, mut fit, mut calibration) = (f64::NAN, f64::NAN, Vec::new());
    if o.status.is_ok() {
        let c = scale(&out);
        err = scaled_err(&c);
        // The order-(k − 1) solve on the same neighbours: the error estimate and the fit signal.
        if k >= 1 {
            let mut low = spec.clone();
            low.order = k - 1;
            low.rows = (0..multi_index::count(d, k - 1)).collect();
            low.amplification = false;
            let mut out_low = vec![0.0; low.rows.len()];
            let ol = system::solve(nb, &low, &[&s.f], ws, &mut out_low);
            if ol.status.is_ok() {
                let cl = scale(&out_low);
                fit = residual(nb, &spec.kernel, &alphas, &c, &values)
                    / residual(nb, &spec.kernel, &alphas[..cl.len()], &cl, &values).max(1e-300);
                let est: Vec<f64> = (0..cl.len()).map(|i| (c[i] - cl[i]).abs() / fmax).collect();
                let top_est = est
                    .iter()
                    .zip(&alphas)
                    .filter(|(_, a)| a.degree() + 1 == k)
                    .map(|(e, _)| *e)
                    .fold(0.0, f64::max);
                for (i, a) in alphas.iter().enumerate() {
                    let e = (c[i] - exact[i]).abs() / fmax;
                    let estimate = if i < est.len() { est[i] } else { top_est };
                    calibration.push((a.degree(), k, e, estimate));
                }
            }
        }
    }
    // Refinement against the data.
    let mut refined = spec.clone();
    refined.refine = ksph::Refinement::Data;
    let mut out_ref = vec![0.0; alphas.len()];
    let or = system::solve(nb, &refined, &[&s.f], ws, &mut out_ref);
    let err_refined = if or.status.is_ok() {
        scaled_err(&scale(&out_ref))
    } else {
        f64::NAN
    };
    let support = approx.spec().kernel.support_radius();
    let fit_ls = least_squares::solve(nb, k, support, &values);
    let wls = fit_ls.as_ref().map_or(f64::NAN, |c| scaled_err(&c.scaled));
    let floor = fit_ls.as_ref().map_or(f64::NAN, least_squares::Fit::floor);
    Seen {
        status: o.status,
        rcond: o.rcond.unwrap_or(f64::NAN),
        lambda: o.lambda.unwrap_or(f64::NAN),
        unit: 10f64.powi(k as i32),
        err,
        wls,
        floor,
        fit,
        err_refined,
        calibration,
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
    let mut cal = Vec::new();
    if part == "all" || part == "near" {
        cal.extend(near_boundary(quick));
    }
    if part == "all" || part == "calibration" {
        cal.extend(convergence(quick));
    }
    if part == "all" || part == "two" {
        two_neighbours();
    }
    if part == "taylor-green" {
        taylor_green();
    }
    let figure: String = arg("--figure", String::new());
    if !figure.is_empty() && !cal.is_empty() {
        draw_calibration(&figure, &cal);
        println!("Figure written to {figure}.\n");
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

/// The fit-signal thresholds surveyed (order-k residual over order-(k − 1) residual).
const FIT_TAUS: [f64; 4] = [0.5, 1.0, 2.0, 4.0];

/// The error-estimate thresholds surveyed (relative to max|f_j|, scaled derivatives).
const EST_TAUS: [f64; 3] = [0.03, 0.05, 0.1];

/// The candidate status rules, by name; each judges a target (and, with the cure, its retries).
#[derive(Clone, Copy)]
enum Rule {
    /// rcond and neighbours only (the default before issue 22).
    Rcond,
    /// `Λ̂ ≤ t · 10^k`.
    Lambda(f64),
    /// `Λ̂ ≤ 10^{k+1}` and the fit signal `≤ τ`.
    LambdaFit(f64),
    /// `Λ̂ ≤ 10^{k+1}` and the largest error estimate `≤ τ max|f_j|` (scaled derivatives).
    LambdaEst(f64),
    /// `Λ̂ ≤ 10^{k+1}` and the value's error estimate `≤ τ max|f_j|`.
    LambdaEstValue(f64),
    /// `Λ̂ ≤ 10^{k+1}`, estimate `≤ τ`, adaptive support where either flags.
    LambdaEstAdaptive(f64),
    /// `Λ̂ ≤ 10^{k+1}`, the numbers from `Refinement::Data`.
    LambdaRefine,
    /// `Λ̂ ≤ 10^{k+1}`, then adaptive support (h × 1.25, 1.5625, 1.95) where it flags.
    LambdaAdaptive,
    /// `Λ̂ ≤ 10^{k+1}` and the fit `≤ τ`, adaptive support where either flags.
    LambdaFitAdaptive(f64),
}

impl Rule {
    fn name(self) -> String {
        match self {
            Rule::Rcond => "rcond only (default before issue 22)".into(),
            Rule::Lambda(t) => format!("Λ̂ ≤ {}·10^k", cell(t)),
            Rule::LambdaFit(tau) => format!("Λ̂ ≤ 10^(k+1), fit ≤ {}", cell(tau)),
            Rule::LambdaRefine => "Λ̂ ≤ 10^(k+1), refine data".into(),
            Rule::LambdaEst(tau) => format!("Λ̂ ≤ 10^(k+1), estimate ≤ {} max|f|", cell(tau)),
            Rule::LambdaEstValue(tau) => format!("Λ̂ ≤ 10^(k+1), value's estimate ≤ {} max|f|", cell(tau)),
            Rule::LambdaEstAdaptive(tau) => format!("Λ̂ ≤ 10^(k+1), estimate ≤ {} max|f|, adaptive support", cell(tau)),
            Rule::LambdaAdaptive => "Λ̂ ≤ 10^(k+1), adaptive support".into(),
            Rule::LambdaFitAdaptive(tau) => format!("Λ̂ ≤ 10^(k+1), fit ≤ {}, adaptive support", cell(tau)),
        }
    }

    fn all() -> Vec<Rule> {
        let mut v = vec![Rule::Rcond];
        v.extend([1.0, 3.0, 10.0, 30.0, 100.0].map(Rule::Lambda));
        v.extend(FIT_TAUS.map(Rule::LambdaFit));
        v.push(Rule::LambdaRefine);
        v.extend(EST_TAUS.map(Rule::LambdaEst));
        v.extend(EST_TAUS.map(Rule::LambdaEstValue));
        v.extend(EST_TAUS.map(Rule::LambdaEstAdaptive));
        v.push(Rule::LambdaAdaptive);
        v.extend(FIT_TAUS.map(Rule::LambdaFitAdaptive));
        v
    }

    /// The first judgement: (ok, wrong when ok).
    fn first(self, v: &Seen) -> (bool, bool) {
        match self {
            Rule::Rcond => (v.status.is_ok(), v.wrong()),
            Rule::Lambda(t) => (v.ok_under(t), v.wrong()),
            Rule::LambdaFit(tau) | Rule::LambdaFitAdaptive(tau) => (v.ok_with_fit(10.0, tau), v.wrong()),
            Rule::LambdaRefine => (v.ok_under(10.0) && !v.err_refined.is_nan(), v.wrong_refined()),
            Rule::LambdaAdaptive => (v.ok_under(10.0), v.wrong()),
            Rule::LambdaEst(tau) | Rule::LambdaEstAdaptive(tau) => {
                (v.ok_under(10.0) && at_most(v.estimate(), tau), v.wrong())
            }
            Rule::LambdaEstValue(tau) => (v.ok_under(10.0) && at_most(v.value_estimate(), tau), v.wrong()),
        }
    }

    fn adaptive(self) -> bool {
        matches!(
            self,
            Rule::LambdaAdaptive | Rule::LambdaFitAdaptive(_) | Rule::LambdaEstAdaptive(_)
        )
    }
}

/// Per rule: wrongly ok, flagged though right (at the first h), not ok in the end.
#[derive(Clone, Copy, Default)]
struct Count {
    wrong: usize,
    flagged_right: usize,
    not_ok: usize,
}

fn near_boundary(quick: bool) -> Vec<(u32, u32, f64, f64)> {
    println!("## Targets near the boundary: wrongly ok per candidate rule\n");
    let rules = Rule::all();
    // [own rules, Compadre's windows]
    let mut totals = vec![[Count::default(); 2]; rules.len()];
    let mut targets_in = [0usize; 2];
    let mut calibration: Vec<(u32, u32, f64, f64)> = Vec::new();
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
                let mut group = vec![[Count::default(); 2]; rules.len()];
                for (factor, choice) in choices {
                    let which = usize::from(matches!(choice, Choice::Window(_)));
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
                                    Approximator::new(&s.particles, Config::new(kind, k, Smoothing::Fixed(h))).unwrap();
                                &windowed
                            } else {
                                &approx
                            };
                            let v = judge(approx, &s, x, &mut nb, &mut ws);
                            let h0 = nb.scale;
                            targets_in[which] += 1;
                            if v.status.is_ok() {
                                calibration.extend(v.calibration.iter().copied());
                            }
                            // The retries of the cure, computed once for every rule that uses them.
                            let mut retries: Option<Vec<Seen>> = None;
                            for (r, rule) in rules.iter().enumerate() {
                                let c = &mut group[r][which];
                                let (ok, wrong) = rule.first(&v);
                                if ok {
                                    c.wrong += usize::from(wrong);
                                    continue;
                                }
                                c.flagged_right += usize::from(v.status.is_ok() && !v.wrong());
                                if !rule.adaptive() {
                                    c.not_ok += 1;
                                    continue;
                                }
                                let tries = retries.get_or_insert_with(|| {
                                    [1.25, 1.5625, 1.953125]
                                        .iter()
                                        .map(|f| {
                                            let wider = Approximator::new(
                                                &s.particles,
                                                Config::new(kind, k, Smoothing::Fixed(h0 * f)),
                                            )
                                            .unwrap();
                                            judge(&wider, &s, x, &mut nb, &mut ws)
                                        })
                                        .collect()
                                });
                                match tries.iter().find(|t| rule.first(t).0) {
                                    Some(t) => c.wrong += usize::from(t.wrong()),
                                    None => c.not_ok += 1,
                                }
                            }
                            if v.ok_under(10.0) && v.wrong() {
                                examples.push((
                                    v.err / v.yardstick(),
                                    format!(
                                        "d={d} k={k} {} {kind} {} h/Δx={hdx:.2} {place} δ={delta}: err {} vs least squares {}, Λ̂ {}, fit {}, rcond {}",
                                        layout.name(),
                                        choice.name(),
                                        cell(v.err),
                                        cell(v.wls),
                                        cell(v.lambda),
                                        cell(v.fit),
                                        cell(v.rcond)
                                    ),
                                ));
                            }
                        }
                    }
                }
                for (r, g) in group.iter().enumerate() {
                    for w in 0..2 {
                        totals[r][w].wrong += g[w].wrong;
                        totals[r][w].flagged_right += g[w].flagged_right;
                        totals[r][w].not_ok += g[w].not_ok;
                    }
                }
                eprintln!(
                    "d={d} k={k} {}: wrongly ok (own / windows) rcond {} / {}, Λ̂ {} / {}",
                    layout.name(),
                    group[0][0].wrong,
                    group[0][1].wrong,
                    group[3][0].wrong,
                    group[3][1].wrong
                );
            }
        }
    }
    println!(
        "{} targets with ksph's own neighbour rules (fixed h and neighbour counts, advised h/Δx and 25 % \
         above), {} with Compadre's windows (×1.5, ×2). Wrongly ok: ok and error > 10× the least-squares \
         fit on the same neighbours; flagged right: flagged at the first h though within 10×; not ok: \
         no numbers in the end.\n",
        targets_in[0], targets_in[1]
    );
    println!("| rule | own: wrongly ok | flagged right | not ok | windows: wrongly ok | flagged right | not ok |");
    println!("|---|---|---|---|---|---|---|");
    for (r, rule) in rules.iter().enumerate() {
        let [a, b] = totals[r];
        println!(
            "| {} | {} | {} | {} | {} | {} | {} |",
            rule.name(),
            a.wrong,
            a.flagged_right,
            a.not_ok,
            b.wrong,
            b.flagged_right,
            b.not_ok
        );
    }
    examples.sort_by(|a, b| b.0.total_cmp(&a.0));
    println!("\nWorst wrongly-ok targets under Λ̂ ≤ 10^(k+1) (error ÷ least-squares error):\n");
    for (r, e) in examples.iter().take(15) {
        println!("- {}×: {e}", cell(*r));
    }
    println!();
    print_calibration(
        "the near-boundary targets (every ok target, every rule's first h)",
        &mut calibration,
    );
    calibration
}

/// The error estimate on convergence series: Franke's function on jittered and Halton points of
/// growing resolution, every particle a target (interior, edges, corners), fixed `h` at the
/// advised `h/Δx`, the Gaussian and Wendland C4.
fn convergence(quick: bool) -> Vec<(u32, u32, f64, f64)> {
    println!("## The error estimate on convergence series\n");
    println!(
        "Franke's function, targets at every particle, fixed h at the advised h/Δx; per row the median \
         largest scaled error of the ok targets, the median largest estimate (degrees below k) and the \
         share of derivatives whose error lies within 10× of the estimate.\n"
    );
    println!("| d | k | kernel | layout | N | ok | median err | median est | within 10× |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut all = Vec::new();
    for d in [2usize, 3] {
        for k in 1..=(if d == 2 { 4u32 } else { 3 }) {
            for kind in [KernelKind::Gaussian, KernelKind::WendlandC4] {
                for layout in [Layout::Jittered, Layout::Halton] {
                    let sides: &[usize] = match (d, quick) {
                        (2, true) => &[10, 20, 40],
                        (2, false) => &[10, 20, 40, 80],
                        (_, true) => &[6, 10, 16],
                        (_, false) => &[6, 10, 16, 24],
                    };
                    for &side in sides {
                        let s = scene(layout, d, side, 3);
                        let h = advised(kind, d, k) * s.dx;
                        let approx =
                            Approximator::new(&s.particles, Config::new(kind, k, Smoothing::Fixed(h))).unwrap();
                        let (mut nb, mut ws) = (Neighbourhood::default(), Workspace::default());
                        let n = s.particles.len();
                        let stride = n.div_ceil(1500).max(1);
                        let (mut errs, mut ests, mut cal) = (Vec::new(), Vec::new(), Vec::new());
                        for j in (0..n).step_by(stride) {
                            let x = s.particles.position(j);
                            let v = judge(&approx, &s, &x, &mut nb, &mut ws);
                            if !v.ok_under(10.0) || v.calibration.is_empty() {
                                continue;
                            }
                            errs.push(v.err);
                            ests.push(
                                v.calibration
                                    .iter()
                                    .filter(|c| c.0 < k)
                                    .map(|c| c.3)
                                    .fold(0.0, f64::max),
                            );
                            cal.extend(v.calibration.iter().copied());
                        }
                        let lower: Vec<&(u32, u32, f64, f64)> =
                            cal.iter().filter(|c| c.0 < k && c.2 > 1e-13 && c.3 > 1e-13).collect();
                        let within = lower.iter().filter(|c| (0.1..=10.0).contains(&(c.2 / c.3))).count();
                        println!(
                            "| {d} | {k} | {kind} | {} | {} | {} | {} | {} | {:.1} % |",
                            layout.name(),
                            n,
                            errs.len(),
                            cell(quantile(&mut errs, 0.5)),
                            cell(quantile(&mut ests, 0.5)),
                            100.0 * within as f64 / lower.len().max(1) as f64
                        );
                        all.extend(cal);
                    }
                }
            }
        }
    }
    println!();
    print_calibration("the convergence series", &mut all);
    all
}

/// The distribution of true error ÷ estimate per derivative degree (lower degrees, and the top
/// degree with its stand-in estimate), as cumulative shares over log10 of the ratio.
fn draw_calibration(path: &str, cal: &[(u32, u32, f64, f64)]) {
    use plotters::prelude::*;
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
    let root = SVGBackend::new(path, (760, 460)).into_drawing_area();
    root.fill(&WHITE).unwrap();
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "true error ÷ error estimate |c_k − c_(k−1)|, cumulative share (survey and convergence series)",
            ("sans-serif", 14),
        )
        .margin(14)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(-4.0f64..4.0, 0.0f64..1.0)
        .unwrap();
    chart
        .configure_mesh()
        .x_desc("log10(true error / estimate)")
        .y_desc("share of derivatives at or below")
        .draw()
        .unwrap();
    for x in [-1.0, 1.0] {
        chart
            .draw_series(LineSeries::new(
                vec![(x, 0.0), (x, 1.0)],
                BLACK.mix(0.4).stroke_width(1),
            ))
            .unwrap();
    }
    type Keep = Box<dyn Fn(&(u32, u32, f64, f64)) -> bool>;
    let groups: Vec<(String, Keep)> = vec![
        ("value (degree 0)".into(), Box::new(|c| c.0 == 0 && c.1 > 0)),
        ("degree 1 (below k)".into(), Box::new(|c| c.0 == 1 && c.1 > 1)),
        ("degree 2 (below k)".into(), Box::new(|c| c.0 == 2 && c.1 > 2)),
        ("degree 3 (below k)".into(), Box::new(|c| c.0 == 3 && c.1 > 3)),
        (
            "top degree k (stand-in: largest degree k−1 estimate)".into(),
            Box::new(|c| c.0 == c.1),
        ),
    ];
    for (i, (label, keep)) in groups.iter().enumerate() {
        let mut r: Vec<f64> = cal
            .iter()
            .filter(|c| keep(c) && c.2 > 1e-13 && c.3 > 1e-13)
            .map(|c| (c.2 / c.3).log10().clamp(-4.0, 4.0))
            .collect();
        if r.is_empty() {
            continue;
        }
        r.sort_by(f64::total_cmp);
        let n = r.len() as f64;
        let step = (r.len() / 400).max(1);
        let pts: Vec<(f64, f64)> = r
            .iter()
            .enumerate()
            .step_by(step)
            .map(|(j, &x)| (x, (j + 1) as f64 / n))
            .chain(std::iter::once((r[r.len() - 1], 1.0)))
            .collect();
        let colour = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(pts, colour.stroke_width(2)))
            .unwrap()
            .label(format!("{label}, {}", r.len()))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 11))
        .draw()
        .unwrap();
    root.present().unwrap();
}

/// How often the true error lies within 10× of the estimate, per derivative degree.
fn print_calibration(what: &str, cal: &mut [(u32, u32, f64, f64)]) {
    println!("### Calibration of the error estimate on {what}\n");
    println!(
        "Per derivative degree |α|: the derivatives with both numbers above the rounding floor 1e-13; \
         true error ÷ estimate: share within [0.1, 10], share above 10 (underestimated more than \
         10×), share below 0.1, median ratio. The top degree k has no lower-order twin: its estimate \
         here is the largest degree-(k − 1) estimate of the same target.\n"
    );
    println!("| degree | top degree? | derivatives | within 10× | under by > 10× | over by > 10× | median err/est |");
    println!("|---|---|---|---|---|---|---|");
    for top in [false, true] {
        for deg in 0..=4u32 {
            let mut ratios: Vec<f64> = cal
                .iter()
                .filter(|(g, k, e, s)| *g == deg && *e > 1e-13 && *s > 1e-13 && (top == (g == k)))
                .map(|(_, _, e, s)| e / s)
                .collect();
            if ratios.is_empty() {
                continue;
            }
            let n = ratios.len() as f64;
            let within = ratios.iter().filter(|r| (0.1..=10.0).contains(*r)).count() as f64 / n;
            let under = ratios.iter().filter(|r| **r > 10.0).count() as f64 / n;
            let over = ratios.iter().filter(|r| **r < 0.1).count() as f64 / n;
            println!(
                "| {deg} | {} | {} | {:.1} % | {:.1} % | {:.1} % | {} |",
                if top { "yes" } else { "no" },
                ratios.len(),
                100.0 * within,
                100.0 * under,
                100.0 * over,
                cell(quantile(&mut ratios, 0.5))
            );
        }
    }
    println!();
}

/// PySPH's Taylor–Green snapshot on a 128² grid (`--part taylor-green --particles CSV --t T`, the
/// CSV `x,y,u,v,vol,h` of the file's arrays, `vol = m/ρ`): order 3, Wendland C4, the file's own
/// h, the kept derivatives those of `--derivs value,curl` (value and gradient: Λ̂'s threshold
/// 10²); per target Λ̂, the fit signal, the error estimate of u and its true error.
fn taylor_green() {
    use std::f64::consts::PI;
    let path: String = arg("--particles", String::new());
    let t: f64 = arg("--t", f64::NAN);
    let text = std::fs::read_to_string(&path).expect("--particles CSV");
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let coords: Vec<f64> = rows.iter().flat_map(|r| [r[0], r[1]]).collect();
    let u: Vec<f64> = rows.iter().map(|r| r[2]).collect();
    let particles = ParticleSet::new(2, &coords)
        .unwrap()
        .with_volumes(rows.iter().map(|r| r[4]).collect())
        .unwrap()
        .with_smoothing_lengths(rows.iter().map(|r| r[5]).collect())
        .unwrap()
        .with_periodic_box(ksph::PeriodicBox::new(&[0.0, 0.0], &[1.0, 1.0]).unwrap())
        .unwrap();
    let amp = (-8.0 * PI * PI / 100.0 * t).exp();
    let kind = KernelKind::WendlandC4;
    let smoothing: String = arg("--h", "file".to_string());
    let smoothing = match smoothing.as_str() {
        "file" => Smoothing::PerParticle,
        h => Smoothing::Fixed(h.parse().unwrap()),
    };
    let approx = Approximator::new(&particles, Config::new(kind, 3, smoothing)).unwrap();
    let (mut nb, mut ws) = (Neighbourhood::default(), Workspace::default());
    let alphas = multi_index::up_to(2, 3);
    // (Λ̂ of value and gradient, fit ratio, estimate of u / max|u|, error of u / max|u|)
    let mut seen = Vec::new();
    for i in 0..128 {
        for j in 0..128 {
            let x = [(j as f64 + 0.5) / 128.0, (i as f64 + 0.5) / 128.0, 0.0];
            approx.neighbourhood(&x, &mut nb);
            let mut spec = approx.spec().clone();
            spec.amplification = true;
            spec.lambda_max = f64::INFINITY;
            spec.rows = vec![0, 1, 2];
            let mut out = vec![0.0; 3];
            let o = system::solve(&nb, &spec, &[&u], &mut ws, &mut out);
            if !o.status.is_ok() {
                continue;
            }
            let mut full = approx.spec().clone();
            full.amplification = false;
            let mut c3 = vec![0.0; alphas.len()];
            system::solve(&nb, &full, &[&u], &mut ws, &mut c3);
            let mut low = full.clone();
            low.order = 2;
            low.rows = (0..6).collect();
            let mut c2 = vec![0.0; 6];
            if !system::solve(&nb, &low, &[&u], &mut ws, &mut c2).status.is_ok() {
                continue;
            }
            let sc = |c: &[f64]| -> Vec<f64> {
                c.iter()
                    .zip(&alphas)
                    .map(|(v, a)| v * nb.scale.powi(a.degree() as i32))
                    .collect()
            };
            let values: Vec<f64> = nb.index.iter().map(|&k| u[k as usize]).collect();
            let fit = residual(&nb, &full.kernel, &alphas, &sc(&c3), &values)
                / residual(&nb, &full.kernel, &alphas[..6], &sc(&c2), &values).max(1e-300);
            let exact = -amp * (2.0 * PI * x[0]).cos() * (2.0 * PI * x[1]).sin();
            // The estimate over the neighbourhood's max|u_j| (what a status rule can use).
            let fmax = values.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
            let _ = amp;
            // The kept rows (value and gradient), scaled by H^{|α|}.
            let (s3, s2) = (sc(&c3), sc(&c2));
            let est = (0..3).map(|i| (s3[i] - s2[i]).abs()).fold(0.0, f64::max) / fmax;
            seen.push((o.lambda.unwrap(), fit, est, (out[0] - exact).abs() / amp));
        }
    }
    println!(
        "## Taylor–Green nx30, 128² grid, order 3, Wendland C4, h {:?}\n",
        approx.config().smoothing
    );
    println!("{} targets solved.\n", seen.len());
    println!("| rule | ok | ok with u error > 10 % | largest u error at ok |");
    println!("|---|---|---|---|");
    type Pick<'a> = &'a dyn Fn(&(f64, f64, f64, f64)) -> bool;
    let report = |name: String, keep: Pick<'_>| {
        let ok: Vec<_> = seen.iter().filter(|v| keep(v)).collect();
        let bad = ok.iter().filter(|v| v.3 > 0.1).count();
        let worst = ok.iter().map(|v| v.3).fold(0.0, f64::max);
        println!("| {name} | {} | {bad} | {:.1} % |", ok.len(), 100.0 * worst);
    };
    report("rcond only".into(), &|_| true);
    report("Λ̂ ≤ 10^(m+1)".into(), &|v| v.0 <= 100.0);
    for tau in [0.5, 0.7, 1.0, 2.0] {
        report(format!("Λ̂, fit ≤ {tau}"), &|v| v.0 <= 100.0 && v.1 <= tau);
    }
    for e in [0.01, 0.02, 0.03, 0.05, 0.1] {
        report(
            format!("Λ̂, estimate (value, gradient · H) ≤ {e} max_j|u_j|"),
            &|v| v.0 <= 100.0 && v.2 <= e,
        );
    }
    let mut fits: Vec<f64> = seen.iter().map(|v| v.1).collect();
    let mut bad_fits: Vec<f64> = seen.iter().filter(|v| v.3 > 0.1).map(|v| v.1).collect();
    println!(
        "\nfit ratio: median {}, 99 % {}; at the targets with u error > 10 %: min {}, median {}\n",
        cell(quantile(&mut fits, 0.5)),
        cell(quantile(&mut fits, 0.99)),
        cell(bad_fits.iter().copied().fold(f64::INFINITY, f64::min)),
        cell(quantile(&mut bad_fits, 0.5))
    );
}

/// A 1-D order-1 target with exactly two neighbours (Compadre's `test_square_qr`: errors must be
/// below 1e-13): random pairs inside the support of a target, linear data of size one, the value
/// and derivative errors (derivative times h) at the defaults and with `Refinement::Data`.
fn two_neighbours() {
    println!("## Exactly two neighbours, 1-D, order 1 (Compadre's test_square_qr)\n");
    println!("| kernel | cases | ok | largest error, defaults | refine data |");
    println!("|---|---|---|---|---|");
    let mut rng = SplitMix64::new(17);
    for kind in kernels_for(1) {
        let (mut worst, mut worst_ref, mut ok, cases) = (0.0f64, 0.0f64, 0usize, 2000usize);
        for _ in 0..cases {
            let r = kind.support_radius().min(3.0);
            let a = uniform(&mut rng, -r, r) * 0.999;
            let b = uniform(&mut rng, -r, r) * 0.999;
            if (a - b).abs() < 0.05 {
                continue;
            }
            let (c0, c1) = (uniform(&mut rng, -1.0, 1.0), uniform(&mut rng, -1.0, 1.0));
            let f = [c0 + c1 * a, c0 + c1 * b];
            let particles = ParticleSet::new(1, &[a, b]).unwrap();
            for (refine, w) in [(false, &mut worst), (true, &mut worst_ref)] {
                let mut config = Config::new(kind, 1, Smoothing::Fixed(1.0));
                if refine {
                    config = config.refine(ksph::Refinement::Data);
                }
                let e = Approximator::new(&particles, config)
                    .unwrap()
                    .evaluate(&[0.0], &[&f])
                    .unwrap();
                if !e.status(0).is_ok() {
                    continue;
                }
                ok += usize::from(!refine);
                let v = e.row(0, 0).unwrap();
                *w = w.max((v[0] - c0).abs().max((v[1] - c1).abs()));
            }
        }
        println!("| {kind} | {cases} | {ok} | {} | {} |", cell(worst), cell(worst_ref));
    }
    println!();
}
