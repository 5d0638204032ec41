//! Periodic boxes (issue 12, docs/method.md §11): the wrapped neighbour search against a
//! brute-force oracle, every target of a periodic lattice interior (a face target's results equal
//! those of the interior target half a period away, to rounding), invariance under moving the
//! box's origin, and the refusal of a support above half a period.
//!
//! The tolerances:
//!
//! - **Search**: exact. The oracle takes, for each particle, the image `fl(x_j − x) − s L`
//!   (`s ∈ {−1, 0, 1}` per periodic axis) of least norm, by brute force over all particles; the
//!   library's nearest-image rule (`d ∓ L` when `|d| > L/2`) is a Sterbenz subtraction, so the
//!   two give the same bits, and the same support test (`|o| < R h`) the same neighbours.
//! - **Faces against the interior**: on a lattice with power-of-two spacing every coordinate and
//!   offset is exact, and the data are periodic by construction (computed from the lattice index
//!   modulo half the side), so a face target and the target half a period away have the same
//!   neighbourhood up to the order of the neighbours. Their results differ by the rounding of two
//!   evaluations of the same system, `2 (n + 4M) ε κ₁ (max|f| + ‖ĉ‖∞)` in scaled units (the bound
//!   `tests/agreement.rs` derives for two computations of one system).
//! - **Moving the origin**: the particles' coordinates in the moved box are `x_j + s` wrapped
//!   into it, each rounded, so each offset moves by a measured `δ_j` (a few `ε (|s| + L)`,
//!   checked). To first order that moves `Â` and `b̂` by `Σ_j ∂(W_j V_j)/∂o_j · δ_j` and
//!   `Σ_j ∂W_j/∂o_j · δ_j f_j`, with the kernel's derivatives one order up (exact, from the
//!   kernel): [`OffsetPerturbation`]. Added to it: the two evaluations' rounding (as above) and
//!   the effect of rounding the kernel's argument at slightly different points
//!   (`common::ArgumentRounding`).

use crate::common::*;
use ksph::kernel::{Kernel, KernelKind};
use ksph::multi_index;
use ksph::neighbourhood::Neighbourhood;
use ksph::reference;
use ksph::scene::{Layout, SplitMix64, layout};
use ksph::{Approximator, Backend, Config, Error, Method, ParticleSet, PeriodicBox, Smoothing, Status};
use nalgebra::{DMatrix, DVector};

/// The axis names.
const AXES: [char; 3] = ['x', 'y', 'z'];

fn flat(pts: &[[f64; 3]], dim: usize) -> Vec<f64> {
    pts.iter().flat_map(|p| p[..dim].to_vec()).collect()
}

fn norm2(d: &[f64; 3]) -> f64 {
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

/// The oracle's offset: of the images `fl(x_j − x) − s L`, the one of least norm (first on a
/// tie, which no support ever contains: its components are then `±L/2`).
fn brute_offset(b: &PeriodicBox, p: &[f64; 3], x: &[f64; 3]) -> [f64; 3] {
    let dim = b.dim();
    let mut d = [0.0; 3];
    for (i, di) in d.iter_mut().enumerate().take(dim) {
        *di = p[i] - x[i];
    }
    for (i, di) in d.iter_mut().enumerate().take(dim) {
        if let Some(l) = b.length(i) {
            let best = [*di, *di - l, *di + l]
                .into_iter()
                .min_by(|a, c| a.abs().total_cmp(&c.abs()))
                .unwrap();
            *di = best;
        }
    }
    d
}

/// The oracle's neighbourhood of `x` (in the box): `(index, offset, h)` for every particle
/// strictly inside its support, sorted by index.
fn brute_neighbours(
    b: &PeriodicBox,
    pts: &[[f64; 3]],
    x: &[f64; 3],
    support: f64,
    smoothing: Smoothing,
    hs: &[f64],
) -> (Vec<(u32, [f64; 3], f64)>, f64) {
    let offsets: Vec<[f64; 3]> = pts.iter().map(|p| brute_offset(b, p, x)).collect();
    let (radius_of, scale): (Box<dyn Fn(usize) -> f64>, f64) = match smoothing {
        Smoothing::Fixed(h) => (Box::new(move |_| support * h), h),
        Smoothing::PerParticle => (Box::new(|j| support * hs[j]), f64::NAN),
        Smoothing::Adaptive { neighbours } => {
            let mut d: Vec<f64> = offsets.iter().map(|o| norm2(o).sqrt()).collect();
            d.sort_by(f64::total_cmp);
            let n = neighbours.min(d.len());
            let radius = if d.len() > n {
                0.5 * (d[n - 1] + d[n])
            } else {
                2.0 * d[d.len() - 1]
            };
            (Box::new(move |_| radius), radius / support)
        }
        _ => unreachable!(),
    };
    let mut out = Vec::new();
    for (j, o) in offsets.iter().enumerate() {
        if norm2(o).sqrt() < radius_of(j) {
            let h = match smoothing {
                Smoothing::PerParticle => hs[j],
                _ => scale,
            };
            out.push((j as u32, *o, h));
        }
    }
    (out, scale)
}

fn sorted(nb: &Neighbourhood) -> Vec<(u32, [f64; 3], f64)> {
    let mut v: Vec<(u32, [f64; 3], f64)> = (0..nb.len()).map(|i| (nb.index[i], nb.offset[i], nb.h[i])).collect();
    v.sort_by_key(|e| e.0);
    v
}

/// A random box in 1 to 3 dimensions, some axes open, particles in it (a few on its faces, a few
/// repeated), targets in and far out of it.
struct Case {
    dim: usize,
    periodic: PeriodicBox,
    pts: Vec<[f64; 3]>,
    targets: Vec<[f64; 3]>,
    /// The shortest period.
    shortest: f64,
}

fn case(seed: u64) -> Case {
    let mut rng = SplitMix64::new(seed);
    let dim = 1 + (seed % 3) as usize;
    let mut origin = vec![0.0; dim];
    let mut lengths = vec![None; dim];
    let mut extent = vec![0.0; dim];
    for i in 0..dim {
        origin[i] = 10.0 * (rng.uniform() - 0.5);
        extent[i] = 0.5 + 1.5 * rng.uniform();
        if i == 0 || rng.uniform() < 0.7 {
            lengths[i] = Some(extent[i]);
        }
    }
    let periodic = PeriodicBox::with_open_axes(&origin, &lengths).unwrap();
    let n = 60 + (rng.next_u64() % 300) as usize;
    let mut coords = Vec::with_capacity(n * dim);
    for j in 0..n {
        for i in 0..dim {
            let u = match j % 17 {
                0 => 0.0,
                1 => 1.0,
                _ => rng.uniform(),
            };
            coords.push(origin[i] + u * extent[i]);
        }
    }
    // The upper face `o + L` can round out of the box: wrap (a no-op for the others).
    periodic.wrap(&mut coords);
    let mut pts: Vec<[f64; 3]> = coords
        .chunks(dim)
        .map(|c| {
            let mut p = [0.0; 3];
            p[..dim].copy_from_slice(c);
            p
        })
        .collect();
    pts.push(pts[3]);
    pts.push(pts[3]);
    let mut targets = Vec::new();
    for t in 0..40 {
        let mut x = [0.0; 3];
        for i in 0..dim {
            // Inside, or up to three periods out.
            let periods = if t % 3 == 0 {
                (rng.next_u64() % 7) as f64 - 3.0
            } else {
                0.0
            };
            x[i] = origin[i] + (rng.uniform() + periods) * extent[i];
        }
        if t % 5 == 1 {
            x = pts[t % pts.len()];
        }
        targets.push(x);
    }
    let shortest = periodic.periodic_axes().map(|(_, l)| l).fold(f64::INFINITY, f64::min);
    Case {
        dim,
        periodic,
        pts,
        targets,
        shortest,
    }
}

/// The largest `h` with `R h ≤ L/2` as the library computes it (`R·h` in `f64`).
fn largest_h(support: f64, shortest: f64) -> f64 {
    let mut h = 0.5 * shortest / support;
    while support * h > 0.5 * shortest {
        h = h.next_down();
    }
    h
}

#[test]
fn the_wrapped_search_matches_a_brute_force_oracle() {
    let mut checked = 0;
    for seed in 0..45u64 {
        let c = case(seed);
        let mut rng = SplitMix64::new(seed ^ 0xabcdef);
        let kind = if seed % 2 == 0 {
            KernelKind::WendlandC2
        } else {
            KernelKind::Gaussian
        };
        let support = kind.support_radius();
        let h_max = largest_h(support, c.shortest);
        let hs: Vec<f64> = (0..c.pts.len()).map(|_| h_max * (0.3 + 0.7 * rng.uniform())).collect();
        let coords = flat(&c.pts, c.dim);
        let set = ParticleSet::new(c.dim, &coords)
            .unwrap()
            .with_smoothing_lengths(hs.clone())
            .unwrap()
            .with_periodic_box(c.periodic.clone())
            .unwrap();
        // Up to R h = L/2 exactly, the largest support allowed.
        let h = if seed % 4 == 3 {
            h_max
        } else {
            h_max * (0.1 + 0.9 * rng.uniform())
        };
        let smoothings = [
            Smoothing::Fixed(h),
            Smoothing::PerParticle,
            Smoothing::Adaptive {
                neighbours: 1 + (rng.next_u64() % 12) as usize,
            },
        ];
        for smoothing in smoothings {
            let approx = Approximator::new(&set, Config::new(kind, 0, smoothing)).unwrap();
            let mut nb = Neighbourhood::default();
            for x in &c.targets {
                let mut inside = x[..c.dim].to_vec();
                c.periodic.wrap(&mut inside);
                let mut w = [0.0; 3];
                w[..c.dim].copy_from_slice(&inside);
                approx.neighbourhood(x, &mut nb);
                let (want, scale) = brute_neighbours(&c.periodic, &c.pts, &w, support, smoothing, &hs);
                let got = sorted(&nb);
                assert_eq!(got.len(), want.len(), "seed {seed} {smoothing:?} x {x:?}");
                for (g, e) in got.iter().zip(&want) {
                    assert_eq!(g.0, e.0, "seed {seed} {smoothing:?} x {x:?}");
                    assert_eq!(g.1.map(f64::to_bits), e.1.map(f64::to_bits), "offset, seed {seed}");
                    assert_eq!(g.2.to_bits(), e.2.to_bits(), "h, seed {seed}");
                }
                if !matches!(smoothing, Smoothing::PerParticle) && !want.is_empty() {
                    assert_eq!(nb.scale.to_bits(), scale.to_bits(), "seed {seed} {smoothing:?}");
                }
                checked += want.len();
            }
            // The fused pipeline (cell list, fixed h) and the per-target path see the same
            // neighbour counts as the oracle.
            if let Smoothing::Fixed(_) = smoothing {
                let targets = flat(&c.targets, c.dim);
                let ones = vec![1.0; c.pts.len()];
                for backend in [Backend::Auto, Backend::Reference] {
                    let config = Config::new(kind, 1, smoothing).backend(backend);
                    let eval = Approximator::new(&set, config)
                        .unwrap()
                        .evaluate(&targets, &[&ones])
                        .unwrap();
                    for (t, x) in c.targets.iter().enumerate() {
                        let mut w = *x;
                        let mut inside = x[..c.dim].to_vec();
                        c.periodic.wrap(&mut inside);
                        w[..c.dim].copy_from_slice(&inside);
                        let (want, _) = brute_neighbours(&c.periodic, &c.pts, &w, support, smoothing, &hs);
                        assert_eq!(
                            eval.neighbour_count(t),
                            want.len(),
                            "seed {seed} {backend:?} target {t} {x:?}"
                        );
                    }
                }
            }
        }
    }
    assert!(checked > 10_000, "only {checked} neighbours checked");
}

/// A lattice of `SIDE^d` particles with spacing `1/SIDE` in the box `[−1/2, 1/2)^d`: every
/// coordinate, offset and period is exact.
const SIDE: usize = 16;

fn lattice(dim: usize) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let dx = 1.0 / SIDE as f64;
    let total = SIDE.pow(dim as u32);
    let mut pts = Vec::with_capacity(total);
    let mut idx = Vec::with_capacity(total);
    for t in 0..total {
        let mut p = [0.0; 3];
        let mut i = [0usize; 3];
        let mut rest = t;
        for a in 0..dim {
            i[a] = rest % SIDE;
            rest /= SIDE;
            p[a] = -0.5 + i[a] as f64 * dx;
        }
        pts.push(p);
        idx.push(i);
    }
    (pts, idx)
}

/// The lattice index of a particle, back to its number.
fn number(i: [usize; 3], dim: usize) -> usize {
    (0..dim).rev().fold(0, |acc, a| acc * SIDE + i[a])
}

/// The largest `|first − second|/tolerance` over the derivatives of two results at target `x`
/// (order `k`), the tolerance `2 (n + 4M) ε κ₁ (max|f| + ‖ĉ‖∞)/H^{|α|}` of the target's
/// neighbourhood; at most 1 when they agree to the rounding of two evaluations of one system.
fn pair_ratio(
    approx: &Approximator<'_>,
    kernel: &Kernel,
    k: u32,
    x: &[f64; 3],
    f: &[f64],
    first: &[f64],
    second: &[f64],
) -> f64 {
    let dim = kernel.dim();
    let mut nb = Neighbourhood::default();
    approx.neighbourhood(x, &mut nb);
    let kappa = condition(&nb, kernel, k);
    let m = unknowns(dim, k);
    let alphas = multi_index::up_to(dim, k);
    let fmax = nb.index.iter().map(|&j| f[j as usize].abs()).fold(0.0, f64::max);
    let scaled: Vec<f64> = first
        .iter()
        .zip(&alphas)
        .map(|(v, a)| v * nb.scale.powi(a.degree() as i32))
        .collect();
    let cmax = scaled.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
    let tol = 2.0 * c_reproduction(nb.len(), m) * EPS * kappa * (fmax + cmax);
    alphas
        .iter()
        .enumerate()
        .map(|(i, a)| (first[i] - second[i]).abs() / (tol / nb.scale.powi(a.degree() as i32)))
        .fold(0.0, f64::max)
}

#[test]
fn every_target_of_a_periodic_lattice_is_interior() {
    let k = 2;
    let kind = KernelKind::WendlandC4;
    for dim in [2, 3] {
        let (pts, idx) = lattice(dim);
        let dx = 1.0 / SIDE as f64;
        let coords = flat(&pts, dim);
        let half = SIDE / 2;
        // Periodic with period L/2 by construction: from the index modulo half the side.
        let f: Vec<f64> = idx
            .iter()
            .map(|i| {
                let phase = |a: usize| 2.0 * std::f64::consts::PI * (i[a] % half) as f64 / half as f64;
                (1.0 + phase(0).sin()) * phase(1).cos() * if dim == 3 { 2.0 + phase(2).sin() } else { 1.0 }
            })
            .collect();
        // Per-particle h periodic with period 2 Δx.
        let hs: Vec<f64> = idx.iter().map(|i| dx * (1.3 + 0.2 * (i[0] % 2) as f64)).collect();
        let open = ParticleSet::new(dim, &coords)
            .unwrap()
            .with_volumes(vec![dx.powi(dim as i32); pts.len()])
            .unwrap()
            .with_smoothing_lengths(hs)
            .unwrap();
        let b = PeriodicBox::new(&vec![-0.5; dim], &vec![1.0; dim]).unwrap();
        let set = ParticleSet::new(dim, &coords)
            .unwrap()
            .with_volumes(vec![dx.powi(dim as i32); pts.len()])
            .unwrap()
            .with_smoothing_lengths(open.smoothing_lengths().unwrap().to_vec())
            .unwrap()
            .with_periodic_box(b)
            .unwrap();
        // Face targets (index 0 or SIDE − 1 along some axis) and their partners half a period
        // away along every axis, deep inside.
        let faces: Vec<usize> = (0..pts.len())
            .filter(|&t| (0..dim).any(|a| idx[t][a] == 0 || idx[t][a] == SIDE - 1))
            .step_by(if dim == 3 { 7 } else { 1 })
            .collect();
        let partner = |t: usize| {
            let mut i = idx[t];
            for v in i.iter_mut().take(dim) {
                *v = (*v + half) % SIDE;
            }
            number(i, dim)
        };
        let kernel = Kernel::new(kind, dim, k).unwrap();
        let h = 1.3 * dx;
        let configs = [
            ("fixed h, fused pipeline", Config::new(kind, k, Smoothing::Fixed(h))),
            (
                "fixed h, per-target path",
                Config::new(kind, k, Smoothing::Fixed(h)).backend(Backend::Reference),
            ),
            ("per-particle h", Config::new(kind, k, Smoothing::PerParticle)),
            (
                "adaptive h",
                // Past a whole shell of the lattice (1 + 4 + 4 + 4 in 2-D, 1 + 6 + 12 in 3-D), so
                // that the adaptive radius falls between two shells.
                Config::new(
                    kind,
                    k,
                    Smoothing::Adaptive {
                        neighbours: if dim == 3 { 19 } else { 13 },
                    },
                ),
            ),
        ];
        let targets: Vec<f64> = faces
            .iter()
            .flat_map(|&t| [t, partner(t)])
            .flat_map(|t| pts[t][..dim].to_vec())
            .collect();
        for (what, config) in configs {
            let approx = Approximator::new(&set, config.clone()).unwrap();
            let eval = approx.evaluate(&targets, &[&f]).unwrap();
            let counts: Vec<usize> = (0..eval.len()).map(|t| eval.neighbour_count(t)).collect();
            let mut worst = 0.0f64;
            for (p, &t) in faces.iter().enumerate() {
                let (a, b) = (2 * p, 2 * p + 1);
                assert_eq!(eval.status(a), Status::Ok, "{dim}-D {what}: face target {t}");
                assert_eq!(eval.status(b), Status::Ok);
                assert_eq!(counts[a], counts[b], "{dim}-D {what}: neighbours of face target {t}");
                let (ra, rb) = (eval.row(a, 0).unwrap(), eval.row(b, 0).unwrap());
                let ratio = pair_ratio(&approx, &kernel, k, &pts[t], &f, ra, rb);
                assert!(
                    ratio <= 1.0,
                    "{dim}-D {what}: face target {t}: {ra:?} against {rb:?} ({ratio:.2} × tolerance)"
                );
                worst = worst.max(ratio);
            }
            // Fixed h: every target of the lattice sees the same number of neighbours.
            if what.starts_with("fixed") {
                assert!(counts.iter().all(|&c| c == counts[0]), "{dim}-D {what}: {counts:?}");
            }
            eprintln!("{dim}-D {what}: worst |face − interior|/tolerance {worst:.2e}");
            // Stencils too.
            if what == "fixed h, per-target path" {
                let stencils = approx.stencils(&targets).unwrap();
                let se = stencils.apply(&[&f]).unwrap();
                for (p, &t) in faces.iter().enumerate() {
                    let (ra, rb) = (se.row(2 * p, 0).unwrap(), se.row(2 * p + 1, 0).unwrap());
                    let ratio = pair_ratio(&approx, &kernel, k, &pts[t], &f, ra, rb);
                    assert!(
                        ratio <= 1.0,
                        "{dim}-D stencils: face target {t} ({ratio:.2} × tolerance)"
                    );
                }
            }
        }
        // The same comparison fails in an open box, where the face targets' kernels are cut: the
        // test can tell a boundary from none.
        let approx = Approximator::new(&open, Config::new(kind, k, Smoothing::Fixed(h))).unwrap();
        let eval = approx.evaluate(&targets, &[&f]).unwrap();
        let (p, &t) = faces
            .iter()
            .enumerate()
            .find(|&(p, _)| eval.status(2 * p).is_ok())
            .expect("an ok face target");
        let (ra, rb) = (eval.row(2 * p, 0).unwrap(), eval.row(2 * p + 1, 0).unwrap());
        let ratio = pair_ratio(&approx, &kernel, k, &pts[t], &f, ra, rb);
        assert!(
            ratio > 1e3,
            "{dim}-D: in an open box face target {t} should differ from the interior ({ratio:e})"
        );
    }
}

/// The first-order effect on a neighbourhood's scaled system of moving each offset `o_j` by
/// `δ_j` (docs/method.md §4 notation): `W_{rj} = ΔΩ_j H^{|r|} (D^r K)(o_j; h_j)` moves by at most
/// `E_{rj} = ΔΩ_j H^{|r|} Σ_i |(D^{r+e_i} K)(o_j; h_j)| |δ_{ji}|` (the kernel one order up, its
/// rows from the reference assembly at order `k + 1`),
/// and the monomial `V_{jα} = (o_j/H)^α/α!` by at most
/// `F_{jα} = Σ_i |(o_j/H)^{α−e_i}/(α−e_i)!| |δ_{ji}|/H`. Then `|δb̂| ≤ E |f|`,
/// `|δÂ| ≤ E |V| + |W| F`, and `δĉ` follows as in `ArgumentRounding::solution`. The second-order
/// terms are smaller by `|δ|/h ≲ 10⁻⁹` and are covered by a factor 1.01.
struct OffsetPerturbation {
    e: DMatrix<f64>,
    moved: DMatrix<f64>,
}

impl OffsetPerturbation {
    fn new(nb: &Neighbourhood, delta: &[[f64; 3]], kind: KernelKind, order: u32) -> OffsetPerturbation {
        let dim = nb.dim;
        let kernel = Kernel::new(kind, dim, order).unwrap();
        let (_, w, _) = reference::assemble(nb, &kernel, order);
        // The rows one order up: `H^{|r'|} ΔΩ_j (D^{r'} K)(o_j; h_j)`, so that
        // `ΔΩ_j H^{|r|} ∂_i (D^r K)(o_j; h_j)` is the row of `r + e_i` divided by `H`.
        let (_, up, _) = reference::assemble(nb, &Kernel::new(kind, dim, order + 1).unwrap(), order + 1);
        let above = multi_index::up_to(dim, order + 1);
        let alphas = multi_index::up_to(dim, order);
        let (m, n) = (alphas.len(), nb.len());
        let big_h = nb.scale;
        let mut e = DMatrix::zeros(m, n);
        let mut v = DMatrix::zeros(n, m);
        let mut f = DMatrix::zeros(n, m);
        for j in 0..n {
            let y = nb.offset[j].map(|o| o / big_h);
            for (r, &alpha) in alphas.iter().enumerate() {
                let mut s = 0.0;
                let mut g = 0.0;
                for (i, d) in delta[j].iter().enumerate().take(dim) {
                    let mut ri = alpha;
                    ri.0[i] += 1;
                    let row = above.iter().position(|&b| b == ri).unwrap();
                    s += up[(row, j)].abs() * d.abs() / big_h;
                    if alpha.0[i] > 0 {
                        let mut lower = alpha;
                        lower.0[i] -= 1;
                        g += (lower.monomial(&y) / lower.factorial()).abs() * d.abs() / big_h;
                    }
                }
                e[(r, j)] = s;
                v[(j, r)] = (alpha.monomial(&y) / alpha.factorial()).abs();
                f[(j, r)] = g;
            }
        }
        let moved = &e * &v + w.abs() * &f;
        OffsetPerturbation { e, moved }
    }

    /// How far `ĉ` can move (per component, scaled).
    fn solution(&self, a: &DMatrix<f64>, data: &[f64], c: &[f64]) -> Vec<f64> {
        let inv = a.clone().try_inverse().expect("nonsingular").abs();
        let tau = (&inv * &self.moved).row_iter().map(|r| r.sum()).fold(0.0, f64::max);
        assert!(tau < 0.5, "‖|Â⁻¹| δÂ‖∞ = {tau:e}");
        let data = DVector::from_iterator(data.len(), data.iter().map(|v| v.abs()));
        let c = DVector::from_iterator(c.len(), c.iter().map(|v| v.abs()));
        let g = inv * (&self.e * data + &self.moved * c);
        let gmax = g.amax();
        g.iter().map(|v| 1.01 * (v + tau * gmax / (1.0 - tau))).collect()
    }
}

#[test]
fn results_are_invariant_to_moving_the_box_origin() {
    let kind = KernelKind::WendlandC6;
    // Jittered points: their coordinates use every bit, so moving them rounds (Halton points in
    // base 2 would move exactly). The bounds are computed at every `stride`-th target (each
    // takes a few explicit inverses); the statuses are compared at all.
    for (dim, n, k, stride) in [(2, 400, 2, 3), (2, 400, 3, 4), (3, 729, 2, 17)] {
        let (pts, dx) = layout(Layout::Jittered, dim, n, 0);
        let coords = flat(&pts, dim);
        let two_pi = 2.0 * std::f64::consts::PI;
        let f: Vec<f64> = pts
            .iter()
            .map(|p| (two_pi * p[0]).sin() * (two_pi * p[1]).cos() + if dim == 3 { (two_pi * p[2]).sin() } else { 0.0 })
            .collect();
        let mut rng = SplitMix64::new(7);
        let hs: Vec<f64> = (0..pts.len()).map(|_| dx * (1.6 + 0.4 * rng.uniform())).collect();
        let vol = vec![dx.powi(dim as i32); pts.len()];
        let build = |origin: &[f64], coords: &[f64]| {
            ParticleSet::new(dim, coords)
                .unwrap()
                .with_volumes(vol.clone())
                .unwrap()
                .with_smoothing_lengths(hs.clone())
                .unwrap()
                .with_periodic_box(PeriodicBox::new(origin, &vec![1.0; dim]).unwrap())
                .unwrap()
        };
        let base = build(&vec![0.0; dim], &coords);
        let shifts: [[f64; 3]; 3] = [
            [0.37, -0.81, 0.12],
            [123.456, -7.0e3, 0.5],
            [-4.0e5 - 0.3, 3.3e4 + 0.1, -2.2e3 - 0.7],
        ];
        let kernel = Kernel::new(kind, dim, k).unwrap();
        let m = unknowns(dim, k);
        let alphas = multi_index::up_to(dim, k);
        for s in shifts {
            let s = &s[..dim];
            let mut moved: Vec<f64> = coords
                .chunks(dim)
                .flat_map(|c| (0..dim).map(move |i| c[i] + s[i]))
                .collect();
            let b = PeriodicBox::new(s, &vec![1.0; dim]).unwrap();
            b.wrap(&mut moved);
            let shifted = build(s, &moved);
            for (what, smoothing, backend) in [
                ("fixed h, fused pipeline", Smoothing::Fixed(1.8 * dx), Backend::Auto),
                (
                    "fixed h, per-target path",
                    Smoothing::Fixed(1.8 * dx),
                    Backend::Reference,
                ),
                ("per-particle h", Smoothing::PerParticle, Backend::Auto),
            ] {
                let config = Config::new(kind, k, smoothing).backend(backend);
                let (a0, a1) = (
                    Approximator::new(&base, config.clone()).unwrap(),
                    Approximator::new(&shifted, config).unwrap(),
                );
                let (e0, e1) = (
                    a0.evaluate_at_particles(&[&f]).unwrap(),
                    a1.evaluate_at_particles(&[&f]).unwrap(),
                );
                let (mut nb0, mut nb1) = (Neighbourhood::default(), Neighbourhood::default());
                let (mut worst, mut worst_delta) = (0.0f64, 0.0f64);
                for t in 0..pts.len() {
                    assert_eq!(e0.status(t), e1.status(t), "{dim}-D {what} s {s:?} target {t}");
                    let (Some(r0), Some(r1)) = (e0.row(t, 0), e1.row(t, 0)) else {
                        continue;
                    };
                    if t % stride != 0 {
                        continue;
                    }
                    a0.neighbourhood(&base.position(t), &mut nb0);
                    a1.neighbourhood(&shifted.position(t), &mut nb1);
                    let (l0, l1) = (sorted(&nb0), sorted(&nb1));
                    assert_eq!(
                        l0.iter().map(|e| e.0).collect::<Vec<_>>(),
                        l1.iter().map(|e| e.0).collect::<Vec<_>>(),
                        "{dim}-D {what} s {s:?}: the neighbours of target {t}"
                    );
                    // nb0 in index order, and each offset's move.
                    let mut nb = Neighbourhood {
                        dim,
                        scale: nb0.scale,
                        ..Default::default()
                    };
                    let mut delta = Vec::new();
                    for (e, g) in l0.iter().zip(&l1) {
                        nb.index.push(e.0);
                        nb.offset.push(e.1);
                        nb.h.push(e.2);
                        nb.volume.push(vol[e.0 as usize]);
                        let d = [g.1[0] - e.1[0], g.1[1] - e.1[1], g.1[2] - e.1[2]];
                        for i in 0..dim {
                            // Rounding only: `x_j + s` and its wrap round each coordinate a few
                            // times (`≤ 2ε (|s| + L)` each), the offset once more (`ε/2 |o|`).
                            let bound = 4.0 * EPS * (s[i].abs() + 2.0) + EPS * e.1[i].abs();
                            assert!(
                                d[i].abs() <= bound,
                                "{dim}-D s {s:?}: offset {} of target {t} moved by {:e} > {bound:e}",
                                AXES[i],
                                d[i]
                            );
                            worst_delta = worst_delta.max(d[i].abs());
                        }
                        delta.push(d);
                    }
                    let (a_hat, _, _) = reference::assemble(&nb, &kernel, k);
                    let kappa = 1.0 / reference::reciprocal_condition(&a_hat);
                    let data: Vec<f64> = nb.index.iter().map(|&j| f[j as usize]).collect();
                    let fmax = data.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                    let c: Vec<f64> = r0
                        .iter()
                        .zip(&alphas)
                        .map(|(v, a)| v * nb.scale.powi(a.degree() as i32))
                        .collect();
                    let cmax = c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                    let rounding = 2.0 * c_reproduction(nb.len(), m) * EPS * kappa * (fmax + cmax);
                    let argument = ArgumentRounding::new(&nb, &kernel, k).solution(&a_hat, &data, &c);
                    let shift = OffsetPerturbation::new(&nb, &delta, kind, k).solution(&a_hat, &data, &c);
                    for (i, a) in alphas.iter().enumerate() {
                        let tol = (rounding + argument[i] + shift[i]) / nb.scale.powi(a.degree() as i32);
                        let diff = (r0[i] - r1[i]).abs();
                        assert!(
                            diff <= tol,
                            "{dim}-D k={k} {what} s {s:?}: {} of target {t} moved by {diff:e} > {tol:e}",
                            a.column_name("f")
                        );
                        worst = worst.max(diff / tol);
                    }
                }
                eprintln!(
                    "{dim}-D k={k} {what}, origin moved by {s:?}: offsets moved up to {worst_delta:.1e}, \
                     worst |difference|/tolerance {worst:.2e}"
                );
            }
        }
    }
}

#[test]
fn a_support_above_half_the_box_is_refused() {
    let b = PeriodicBox::with_open_axes(&[0.0, 0.0], &[Some(1.0), None]).unwrap();
    let (pts, _) = layout(Layout::Halton, 2, 300, 0);
    // Along y the box is open: the particles may span any extent there.
    let coords: Vec<f64> = pts.iter().flat_map(|p| [p[0], 5.0 * p[1]]).collect();
    let plain = ParticleSet::new(2, &coords).unwrap();
    let set = ParticleSet::new(2, &coords)
        .unwrap()
        .with_periodic_box(b.clone())
        .unwrap();
    let kind = KernelKind::WendlandC4;
    let support = kind.support_radius();
    let h = largest_h(support, 1.0);
    for method in [Method::Corrected, Method::PlainSph] {
        assert!(Approximator::new(&set, Config::new(kind, 1, Smoothing::Fixed(h)).method(method)).is_ok());
        let e = Approximator::new(&set, Config::new(kind, 1, Smoothing::Fixed(h.next_up())).method(method))
            .err()
            .expect("R h above L/2");
        assert_eq!(
            e,
            Error::SupportExceedsBox {
                what: "the smoothing length".into(),
                item: None,
                h: h.next_up(),
                radius: support * h.next_up(),
                axis: 'x',
                length: 1.0,
            }
        );
        let text = e.to_string();
        assert!(
            text.contains("more than half the periodic box length along x (L = 1)"),
            "{text}"
        );
    }
    // An open box takes any h.
    assert!(Approximator::new(&plain, Config::new(kind, 1, Smoothing::Fixed(3.0))).is_ok());
    // Per-particle h: the largest names its particle.
    let mut hs = vec![0.1; pts.len()];
    hs[17] = 0.26;
    let per = ParticleSet::new(2, &coords)
        .unwrap()
        .with_smoothing_lengths(hs)
        .unwrap()
        .with_periodic_box(b.clone())
        .unwrap();
    let e = Approximator::new(&per, Config::new(kind, 1, Smoothing::PerParticle))
        .err()
        .expect("R h_17 above L/2");
    assert!(
        matches!(
            e,
            Error::SupportExceedsBox {
                item: Some(("particle", 17)),
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("particle 17 h = 0.26"), "{e}");
    // Adaptive h: refused at evaluation (and for stencils), naming the first target whose
    // support came out too wide; fine when every support fits.
    let few = Approximator::new(&set, Config::new(kind, 1, Smoothing::Adaptive { neighbours: 12 })).unwrap();
    assert!(few.evaluate_at_particles(&[&vec![1.0; pts.len()]]).is_ok());
    // 300 particles on 1 × 5: the 150 nearest reach ~ √(150/300 · 5/π) ≈ 0.9 > L/2.
    let many = Approximator::new(&set, Config::new(kind, 1, Smoothing::Adaptive { neighbours: 150 })).unwrap();
    let e = many
        .evaluate(&[0.5, 2.5, 0.5, 2.5], &[&vec![1.0; pts.len()]])
        .expect_err("a support above L/2");
    assert!(
        matches!(
            e,
            Error::SupportExceedsBox {
                item: Some(("target", 0)),
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("target 0 (150 neighbours)"), "{e}");
    assert!(matches!(
        many.stencils(&[0.5, 2.5]),
        Err(Error::SupportExceedsBox { .. })
    ));
}

#[test]
fn a_particle_outside_the_box_is_refused_by_name_and_targets_wrap() {
    let b = PeriodicBox::new(&[0.0, -1.0], &[1.0, 2.0]).unwrap();
    let e = ParticleSet::new(2, &[0.5, 0.5, 0.5, 1.25])
        .unwrap()
        .with_periodic_box(b.clone())
        .unwrap_err();
    assert_eq!(
        e,
        Error::OutsideBox {
            index: 1,
            axis: 'y',
            value: 1.25,
            lo: -1.0,
            hi: 1.0
        }
    );
    let e = ParticleSet::new(1, &[0.5])
        .unwrap()
        .with_periodic_box(b.clone())
        .unwrap_err();
    assert!(
        e.to_string()
            .contains("2-dimensional but the particles are 1-dimensional"),
        "{e}"
    );
    // Both faces are inside.
    let (pts, dx) = layout(Layout::Halton, 2, 200, 3);
    let coords: Vec<f64> = pts
        .iter()
        .flat_map(|p| [p[0], -1.0 + 2.0 * p[1]])
        .chain([0.0, -1.0, 1.0, 1.0])
        .collect();
    let set = ParticleSet::new(2, &coords).unwrap().with_periodic_box(b).unwrap();
    // A target stands for its images: one three periods away gives the same results, to the
    // rounding of its wrap (here exact: the shifts are whole numbers).
    let f: Vec<f64> = coords
        .chunks(2)
        .map(|p| (2.0 * std::f64::consts::PI * p[0]).sin())
        .collect();
    let approx = Approximator::new(&set, Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(2.0 * dx))).unwrap();
    let eval = approx.evaluate(&[0.25, 0.5, 3.25, -5.5], &[&f]).unwrap();
    assert!(eval.status(0).is_ok());
    assert_eq!(eval.row(0, 0), eval.row(1, 0));
}
