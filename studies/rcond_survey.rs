//! Is the condition estimate honest, and what does it read on ordinary layouts?
//!
//! 1. On random and on degenerate systems, the `rcond` ksph reports per target
//!    (`Outcome::rcond`, generated path) against the exact `1/κ₁(Â)` of the same scaled system,
//!    computed in high precision from `reference::assemble` (tests/common/highprec.rs).
//! 2. The reported `rcond` on lattices, Halton points and random points in the unit box, for
//!    interior, edge and corner targets, per order, kernel and `h/Δx`; the smallest healthy `h/Δx`;
//!    the share of targets each candidate default threshold would reject; and the accuracy on a
//!    smooth function by decade of rcond.
//!
//! The figures feed docs/stability.md and the choice of `system::DEFAULT_RCOND_MIN`.
//! Run with `cargo run --release -p ksph-studies --example rcond_survey` (`-- --samples N` for more random
//! systems per row, `-- --part honesty|layouts` for one half).

#[path = "../tests/common/highprec.rs"]
mod highprec;
mod support;

use ksph::kernel::Kernel;
use ksph::scene::{self, Layout, SplitMix64, TestFunction};
use ksph::system::{self, SystemSpec, Workspace};
use ksph::{Approximator, Config, KernelKind, Neighbourhood, ParticleSet, Smoothing, Status, reference};
use support::*;

/// A (dimension, order) pair.
type Pair = (usize, u32);

fn main() {
    let samples: usize = arg("--samples", 60);
    let part: String = arg("--part", "all".to_string());
    println!("# rcond survey\n");
    println!(
        "`cargo run --release -p ksph-studies --example rcond_survey -- --samples {samples}`; {}; generated pairs {:?}.\n",
        machine(),
        ksph::generated::GENERATED_PAIRS
    );
    if part == "all" || part == "honesty" {
        honesty_random(samples);
        honesty_degenerate();
    }
    if part == "all" || part == "layouts" {
        layouts();
    }
}

/// The rcond ksph reports for `nb` (generated path where generated), and the exact one.
fn reported_and_exact(nb: &Neighbourhood, kernel: &Kernel, k: u32) -> (f64, f64) {
    let mut spec = SystemSpec::new(kernel.clone(), k);
    spec.rcond_min = 0.0;
    let mut out = vec![0.0; spec.unknowns()];
    let f = vec![1.0; nb.len()];
    let o = system::solve(nb, &spec, &[&f], &mut Workspace::default(), &mut out);
    let (a, _, _) = reference::assemble(nb, kernel, k);
    (o.rcond.unwrap_or(0.0), 1.0 / highprec::condition(&a))
}

/// Part 1a: random irregular neighbourhoods (interior, edge, corner; `h = 2^e`, |e| ≤ 20).
fn honesty_random(samples: usize) {
    println!("## Reported rcond ÷ exact 1/κ₁(Â), random neighbourhoods\n");
    println!(
        "{samples} random neighbourhoods per row (n from M + 2 to 4M + 12 neighbours, interior/edge/corner, \
         fixed or per-particle h). A ratio above 1 means ksph reports the system better conditioned than it is.\n"
    );
    println!("| d | k | kernel | systems | exact κ₁ median | κ₁ max | ratio min | ratio median | ratio max |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut all = Vec::new();
    let mut kappa_max = 0.0f64;
    for &(d, k) in ksph::generated::GENERATED_PAIRS {
        let m = ksph::multi_index::count(d, k);
        for kind in kernels_for(k) {
            let kernel = Kernel::new(kind, d, k).unwrap();
            let mut rng = SplitMix64::new(1000 * d as u64 + 10 * k as u64 + kind as u64);
            let (mut kappas, mut ratios) = (Vec::new(), Vec::new());
            for _ in 0..samples {
                let n = m + 2 + (rng.next_u64() % (3 * m as u64 + 10)) as usize;
                let region = random_region(&mut rng);
                let h = 2f64.powi((rng.next_u64() % 41) as i32 - 20);
                let variable = rng.next_u64().is_multiple_of(2);
                let nb = random_spec(&mut rng, d, n, region, h, variable).build(kind.support_radius());
                let (rep, exact) = reported_and_exact(&nb, &kernel, k);
                if exact > 0.0 && rep > 0.0 {
                    kappas.push(1.0 / exact);
                    ratios.push(rep / exact);
                }
            }
            all.extend_from_slice(&ratios);
            kappa_max = kappas.iter().copied().fold(kappa_max, f64::max);
            let count = ratios.len();
            println!(
                "| {d} | {k} | {kind} | {count} | {} | {} | {} | {} | {} |",
                cell(quantile(&mut kappas, 0.5)),
                cell(quantile(&mut kappas, 1.0)),
                cell(quantile(&mut ratios, 0.0)),
                cell(quantile(&mut ratios, 0.5)),
                cell(quantile(&mut ratios, 1.0))
            );
        }
    }
    let dev = all.iter().map(|r| (r - 1.0).abs()).fold(0.0, f64::max);
    println!(
        "\nAll {} random systems (κ₁ up to {}): ratio from {} to {} (median {}; max |ratio − 1| = {dev:.1e}).\n",
        all.len(),
        cell(kappa_max),
        cell(quantile(&mut all, 0.0)),
        cell(quantile(&mut all, 1.0)),
        cell(quantile(&mut all, 0.5))
    );
}

/// `n` neighbours within `0.75 R h` of the target along the first `dim − 1` axes, and within
/// `δ h` of that line (2-D) or plane (3-D) along the last axis.
fn flat(rng: &mut SplitMix64, dim: usize, n: usize, delta: f64, support: f64) -> Neighbourhood {
    let h = 1.0;
    let mut nb = Neighbourhood {
        dim,
        scale: h,
        ..Default::default()
    };
    let ball = if dim == 2 {
        std::f64::consts::PI
    } else {
        4.0 / 3.0 * std::f64::consts::PI
    } * support.powi(dim as i32);
    for j in 0..n {
        let mut y = [0.0; 3];
        loop {
            for c in y.iter_mut().take(dim - 1) {
                *c = uniform(rng, -0.75, 0.75) * support;
            }
            if ksph::kernel::norm(&y, dim - 1) < 0.75 * support {
                break;
            }
        }
        y[dim - 1] = delta * uniform(rng, -1.0, 1.0);
        nb.index.push(j as u32);
        nb.offset.push(y.map(|v| v * h));
        nb.h.push(h);
        nb.volume.push(ball / n as f64);
    }
    nb
}

/// `n` neighbours in a cluster of radius `c h` centred `0.5 h` from the target.
fn cluster(rng: &mut SplitMix64, dim: usize, n: usize, c: f64) -> Neighbourhood {
    let mut nb = Neighbourhood {
        dim,
        scale: 1.0,
        ..Default::default()
    };
    for j in 0..n {
        let mut y = [0.0; 3];
        y[0] = 0.5;
        for v in y.iter_mut().take(dim) {
            *v += c * uniform(rng, -1.0, 1.0);
        }
        nb.index.push(j as u32);
        nb.offset.push(y);
        nb.h.push(1.0);
        nb.volume.push(1.0 / n as f64);
    }
    nb
}

/// Part 1b: layouts that degenerate onto a line, a plane or a point.
fn honesty_degenerate() {
    let pairs = [(2usize, 1u32), (2, 2), (2, 3), (2, 4), (3, 1), (3, 2), (3, 3)];
    let mut ratios_ok = Vec::new();
    let mut worst_beyond = 0.0f64;
    let mut record = |r: f64, e: f64| {
        if e > 1e-15 {
            ratios_ok.push(r / e);
        } else {
            worst_beyond = worst_beyond.max(r);
        }
    };
    for kind in [KernelKind::Gaussian, KernelKind::WendlandC4] {
        println!("## Degenerate layouts, {kind}: exact and reported rcond\n");
        println!(
            "n = 3M neighbours within 0.75 R h of the target along a line (2-D) or plane (3-D) and within δh of it; \
             the same 8 layouts for every δ (only δ changes). Each cell: median of the exact 1/κ₁ and of the \
             reported rcond, `exact / reported` (`0`: singular). The last row is the least-squares slope of \
             log10(reported rcond) against log10 δ over δ = 1e-3 … 1e-7 (1e-1 … 1e-3 for the Gaussian, whose \
             systems turn exactly singular in f64 sooner).\n"
        );
        let deltas: Vec<f64> = (1..=15).map(|e| 10f64.powi(-e)).collect();
        print!("| δ |");
        for (d, k) in pairs {
            print!(" d={d} k={k} |");
        }
        println!();
        println!("|---|{}", "---|".repeat(pairs.len()));
        let mut table = vec![vec![(0.0, 0.0); pairs.len()]; deltas.len()];
        for (p, &(d, k)) in pairs.iter().enumerate() {
            let kernel = Kernel::new(kind, d, k).unwrap();
            let m = ksph::multi_index::count(d, k);
            for (i, &delta) in deltas.iter().enumerate() {
                let (mut ex, mut rep) = (Vec::new(), Vec::new());
                for sample in 0..8 {
                    let mut rng = SplitMix64::new(7 + 100 * p as u64 + sample);
                    let nb = flat(&mut rng, d, 3 * m, delta, kind.support_radius());
                    let (r, e) = reported_and_exact(&nb, &kernel, k);
                    record(r, e);
                    ex.push(e);
                    rep.push(r);
                }
                table[i][p] = (quantile(&mut ex, 0.5), quantile(&mut rep, 0.5));
            }
        }
        for (row, &delta) in table.iter().zip(&deltas) {
            print!("| {delta:.0e} |");
            for (exact, reported) in row {
                print!(" {} / {} |", cell(*exact), cell(*reported));
            }
            println!();
        }
        print!("| slope |");
        let range = if kind == KernelKind::Gaussian { 0..3 } else { 2..7 };
        for p in 0..pairs.len() {
            let pts: Vec<(f64, f64)> = table[range.clone()]
                .iter()
                .zip(range.clone())
                .map(|(row, i)| (-(i as f64) - 1.0, row[p].1.log10()))
                .collect();
            let n = pts.len() as f64;
            let (mx, my) = (
                pts.iter().map(|q| q.0).sum::<f64>() / n,
                pts.iter().map(|q| q.1).sum::<f64>() / n,
            );
            let slope = pts.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum::<f64>()
                / pts.iter().map(|q| (q.0 - mx).powi(2)).sum::<f64>();
            print!(" {slope:.2} |");
        }
        println!("\n");
    }
    let kind = KernelKind::Gaussian;
    println!("## Clusters: all n = 3M neighbours within c·h of one point 0.5h from the target ({kind})\n");
    println!(
        "| c |{}",
        pairs.iter().map(|(d, k)| format!(" d={d} k={k} |")).collect::<String>()
    );
    println!("|---|{}", "---|".repeat(pairs.len()));
    for e in [1, 2, 3, 4, 6, 9] {
        let c = 10f64.powi(-e);
        print!("| {c:.0e} |");
        for (p, &(d, k)) in pairs.iter().enumerate() {
            let kernel = Kernel::new(kind, d, k).unwrap();
            let m = ksph::multi_index::count(d, k);
            let mut rng = SplitMix64::new(99 + e as u64 + 100 * p as u64);
            let (mut ex, mut rep) = (Vec::new(), Vec::new());
            for _ in 0..4 {
                let nb = cluster(&mut rng, d, 3 * m, c);
                let (r, x) = reported_and_exact(&nb, &kernel, k);
                record(r, x);
                ex.push(x);
                rep.push(r);
            }
            print!(
                " {} / {} |",
                cell(quantile(&mut ex, 0.5)),
                cell(quantile(&mut rep, 0.5))
            );
        }
        println!();
    }
    let dev = ratios_ok.iter().map(|r| (r - 1.0).abs()).fold(0.0, f64::max);
    println!(
        "\n{} degenerate systems with exact rcond > 1e-15: reported ÷ exact from {} to {} (median {}; max |ratio − 1| \
         = {dev:.1e}). Where the exact rcond is below 1e-15 the largest rcond reported was {}.\n",
        ratios_ok.len(),
        cell(quantile(&mut ratios_ok, 0.0)),
        cell(quantile(&mut ratios_ok, 1.0)),
        cell(quantile(&mut ratios_ok, 0.5)),
        cell(worst_beyond)
    );
}

/// Where a target sits in the unit box.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Place {
    /// Every axis at least `R h` from the boundary: the kernel does not see it.
    Interior,
    /// One axis within `Δx` of the boundary (the outermost particles of a face), the others at
    /// least `R h` away.
    Edge,
    /// Every axis within `Δx` of the boundary: the particles nearest a corner.
    Corner,
    /// The box's vertices themselves (not particles).
    Vertex,
}

const PLACES: [Place; 4] = [Place::Interior, Place::Edge, Place::Corner, Place::Vertex];

fn place(p: &[f64; 3], dim: usize, dx: f64, reach: f64) -> Option<Place> {
    let dist: Vec<f64> = (0..dim).map(|i| p[i].min(1.0 - p[i])).collect();
    let near = dist.iter().filter(|&&v| v < dx).count();
    let far = dist.iter().filter(|&&v| v >= reach).count();
    if far == dim {
        Some(Place::Interior)
    } else if near == 1 && far == dim - 1 {
        Some(Place::Edge)
    } else if near == dim {
        Some(Place::Corner)
    } else {
        None
    }
}

/// `h/Δx` values surveyed for a kernel: 1.0–2.0 for support 2, 1.0–1.5 for support 3.
fn h_factors(kind: KernelKind) -> Vec<f64> {
    if kind.support_radius() > 2.5 {
        vec![1.0, 1.2, 1.5, 1.8]
    } else {
        vec![1.0, 1.3, 1.6, 2.0, 2.5]
    }
}

/// Realisations of a layout in the unit box: the lattice once, Halton points under 4
/// Cranley–Patterson rotations, 4 seeds of random points.
fn realisations(layout: Layout, dim: usize, n: usize) -> Vec<(Vec<[f64; 3]>, f64)> {
    match layout {
        Layout::Lattice => vec![scene::layout(layout, dim, n, 0)],
        Layout::Halton => (0..4)
            .map(|s| {
                let (pts, dx) = scene::layout(layout, dim, n, 0);
                let mut rng = SplitMix64::new(s);
                let shift = [rng.uniform(), rng.uniform(), rng.uniform()];
                let pts = pts
                    .iter()
                    .map(|p| {
                        let mut q = [0.0; 3];
                        for i in 0..dim {
                            q[i] = if s == 0 { p[i] } else { (p[i] + shift[i]).fract() };
                        }
                        q
                    })
                    .collect();
                (pts, dx)
            })
            .collect(),
        _ => (0..4).map(|s| scene::layout(layout, dim, n, 17 + s)).collect(),
    }
}

/// Per place: `(reported rcond, scaled error)` of each target with enough neighbours, and the
/// count of those without. The scaled error is `max_α |c_α − D^α f| h^{|α|} / max|f|` for
/// Franke's function (sine product in 1-D), all targets solved (`rcond_min = 0`).
type Place4 = [(Vec<(f64, f64)>, usize); 4];

fn survey_case(dim: usize, k: u32, kind: KernelKind, hdx: f64, layout: Layout) -> Place4 {
    let n = [0, 400, 1600, 2744][dim];
    let func = if dim == 1 {
        TestFunction::SineProduct
    } else {
        TestFunction::Franke
    };
    let mut out: Place4 = Default::default();
    for (pts, dx) in realisations(layout, dim, n) {
        let coords: Vec<f64> = pts.iter().flat_map(|p| p[..dim].to_vec()).collect();
        let particles = ParticleSet::new(dim, &coords)
            .unwrap()
            .with_volumes(vec![dx.powi(dim as i32); pts.len()])
            .unwrap();
        let f: Vec<f64> = pts.iter().map(|p| func.value(p, dim)).collect();
        let fmax = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let h = hdx * dx;
        let reach = kind.support_radius() * h;
        let config = Config::new(kind, k, Smoothing::Fixed(h)).rcond_min(0.0);
        let approx = Approximator::new(&particles, config).unwrap();
        let alphas = approx.derivatives();
        let mut targets: [Vec<[f64; 3]>; 4] = Default::default();
        for p in &pts {
            if let Some(pl) = place(p, dim, dx, reach) {
                let i = PLACES.iter().position(|&q| q == pl).unwrap();
                // A few hundred interior and edge targets per realisation are plenty.
                if targets[i].len() < 300 {
                    targets[i].push(*p);
                }
            }
        }
        for v in 0..1usize << dim {
            let mut x = [0.0; 3];
            for (i, c) in x.iter_mut().enumerate().take(dim) {
                *c = ((v >> i) & 1) as f64;
            }
            targets[3].push(x);
        }
        for (i, t) in targets.iter().enumerate() {
            let flat: Vec<f64> = t.iter().flat_map(|p| p[..dim].to_vec()).collect();
            let eval = approx.evaluate(&flat, &[&f]).unwrap();
            for (j, x) in t.iter().enumerate() {
                if eval.status(j) == Status::TooFewNeighbours {
                    out[i].1 += 1;
                    continue;
                }
                let err = eval.row(j, 0).map_or(f64::NAN, |row| {
                    alphas
                        .iter()
                        .zip(row)
                        .map(|(a, &v)| (v - func.derivative(*a, x, dim)).abs() * h.powi(a.degree() as i32) / fmax)
                        .fold(0.0, f64::max)
                });
                out[i].0.push((eval.rcond(j).unwrap_or(0.0), err));
            }
        }
    }
    out
}

/// Part 2: ordinary layouts.
fn layouts() {
    println!("## rcond on ordinary layouts\n");
    println!(
        "Particles in the unit box (400 in 1-D, 40² in 2-D, 14³ in 3-D), volumes Δx^d, targets at the particles: \
         interior (kernel clear of the boundary), edge (outermost particles of one face, the other axes clear), \
         corner (outermost along every axis), and the box's vertices (not particles). Lattice: cell-centred; \
         Halton: 4 Cranley–Patterson rotations; random: 4 seeds. Each cell: `min / 5th percentile / median` of \
         the reported rcond; `(n few)` counts targets with fewer neighbours than unknowns (not in the statistics).\n"
    );
    let thresholds = [1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13, 1e-14];
    // Healthy: lattice and Halton interior/edge/corner particle targets, none too few, min ≥ 1e-10.
    const HEALTHY: f64 = 1e-10;
    let mut recommended: Vec<String> = Vec::new();
    // (d, k) → per threshold [rejected, total] over the recommended settings.
    let mut reject: Vec<(Pair, Vec<[usize; 2]>, f64)> = Vec::new();
    // (d, k) → per rcond decade: scaled errors (all layouts and places).
    let mut accuracy: Vec<(Pair, Vec<Vec<f64>>)> = Vec::new();
    for dim in 1..=3 {
        let kmax = if dim == 3 { 3 } else { 4 };
        println!("### {dim}-D\n");
        println!("| k | kernel | h/Δx | layout | interior | edge | corner | vertex |");
        println!("|---|---|---|---|---|---|---|---|");
        for k in 1..=kmax {
            let mut counts = vec![[0usize; 2]; thresholds.len()];
            let mut min_recommended = f64::INFINITY;
            let mut decades: Vec<Vec<f64>> = vec![Vec::new(); 17];
            for kind in kernels_for(k) {
                let mut found: Option<f64> = None;
                for hdx in h_factors(kind) {
                    let mut ordinary: Vec<f64> = Vec::new();
                    let mut ordinary_few = 0;
                    for layout in [Layout::Lattice, Layout::Halton, Layout::Random] {
                        let res = survey_case(dim, k, kind, hdx, layout);
                        let mut cells = Vec::new();
                        for (i, (v, few)) in res.iter().enumerate() {
                            let mut rc: Vec<f64> = v.iter().map(|p| p.0).collect();
                            for &(r, e) in v {
                                let dec = if r > 0.0 {
                                    ((-r.log10()).floor() as usize).min(16)
                                } else {
                                    16
                                };
                                if e.is_finite() {
                                    decades[dec].push(e);
                                }
                            }
                            if layout != Layout::Random && PLACES[i] != Place::Vertex {
                                ordinary.extend_from_slice(&rc);
                                ordinary_few += few;
                            }
                            let mut c = if rc.is_empty() {
                                "—".to_string()
                            } else {
                                format!(
                                    "{} / {} / {}",
                                    cell(quantile(&mut rc, 0.0)),
                                    cell(quantile(&mut rc, 0.05)),
                                    cell(quantile(&mut rc, 0.5))
                                )
                            };
                            if *few > 0 {
                                c += &format!(" ({few} few)");
                            }
                            cells.push(c);
                        }
                        println!("| {k} | {kind} | {hdx} | {} | {} |", layout.name(), cells.join(" | "));
                    }
                    let lo = ordinary.iter().copied().fold(f64::INFINITY, f64::min);
                    if found.is_none() && ordinary_few == 0 && lo >= HEALTHY {
                        found = Some(hdx);
                    }
                    if found.is_some() {
                        min_recommended = min_recommended.min(lo);
                        for (t, &th) in thresholds.iter().enumerate() {
                            counts[t][0] += ordinary.iter().filter(|&&r| r < th).count();
                            counts[t][1] += ordinary.len();
                        }
                    }
                }
                recommended.push(match found {
                    Some(hdx) => format!("| {dim} | {k} | {kind} | {hdx} |"),
                    None => format!("| {dim} | {k} | {kind} | above {} |", h_factors(kind).last().unwrap()),
                });
            }
            reject.push(((dim, k), counts, min_recommended));
            accuracy.push(((dim, k), decades));
        }
        println!();
    }
    println!("## Smallest healthy h/Δx\n");
    println!(
        "The smallest surveyed h/Δx at which every interior, edge and corner particle target of the lattice and of \
         the Halton layouts has enough neighbours and rcond ≥ {HEALTHY:.0e}.\n"
    );
    println!("| d | k | kernel | h/Δx |");
    println!("|---|---|---|---|");
    for r in recommended {
        println!("{r}");
    }
    println!("\n## Share of ordinary targets a threshold would reject\n");
    println!(
        "Lattice and Halton, interior/edge/corner particle targets, every kernel at its healthy h/Δx and above. \
         `min` is the smallest rcond among them.\n"
    );
    print!("| d | k | min |");
    for th in thresholds {
        print!(" < {th:.0e} |");
    }
    println!();
    println!("|---|---|---|{}", "---|".repeat(thresholds.len()));
    for ((d, k), counts, min) in &reject {
        print!("| {d} | {k} | {} |", cell(*min));
        for [r, t] in counts {
            print!(" {r}/{t} |");
        }
        println!();
    }
    println!("\n## Accuracy against rcond\n");
    println!(
        "Every surveyed target with enough neighbours (all kernels, h/Δx, layouts and places), solved whatever its \
         rcond: the scaled error max_α |c_α − D^α f| h^|α| / max|f| for Franke's function (2-D, 3-D) or the sine \
         product (1-D), by decade of the reported rcond: `median / 95th percentile (targets)`.\n"
    );
    print!("| rcond |");
    for ((d, k), _) in &accuracy {
        print!(" d={d} k={k} |");
    }
    println!();
    println!("|---|{}", "---|".repeat(accuracy.len()));
    for dec in 0..17 {
        let label = if dec == 16 {
            "< 1e-16".to_string()
        } else {
            format!("[1e-{}, 1e-{})", dec + 1, dec)
        };
        let mut row = format!("| {label} |");
        let mut any = false;
        for (_, decades) in accuracy.iter_mut() {
            let v = &mut decades[dec];
            if v.is_empty() {
                row += " |";
            } else {
                any = true;
                let n = v.len();
                row += &format!(" {} / {} ({n}) |", cell(quantile(v, 0.5)), cell(quantile(v, 0.95)));
            }
        }
        if any {
            println!("{row}");
        }
    }
}
