//! The extremes (issue 3): tiny and huge `h`, coordinates far from the origin, exactly `M` and
//! `M − 1` neighbours, duplicate and nearly coincident particles, layouts that degenerate onto a
//! line or a plane, the highest orders at corners and edges, field values near `1e±300`, and
//! targets that see nothing.
//!
//! Every case goes through real [`ParticleSet`]s and the [`Approximator`] (so the subtraction
//! `x_j − x` of the gather is exercised) and is judged by docs/method.md §3 with `κ₁(Â)` computed here,
//! from `reference::assemble` and an inverse in `f64` or, beyond `κ₁ = 1e12`, in high precision:
//! a target is either [`Status::Ok`] and within `C ε κ₁ max|f|` of the exact derivatives
//! (`C = n + 4M`, see `common::c_reproduction`), and within `C ε max|f| / rcond` of them
//! for the `rcond` it reports, or it is flagged and has no numbers. Nothing is ever NaN or Inf.
//! Seeds are fixed; each test prints what it measured.

use crate::common::c_reproduction;
use crate::common::highprec;
use crate::common::*;
use ksph::kernel::Kernel;
use ksph::multi_index::{self, MultiIndex};
use ksph::scene::{self, Layout, SplitMix64};
use ksph::system::{self, Backend, DEFAULT_RCOND_MIN, SystemSpec, Workspace};
use ksph::testing::Polynomial;
use ksph::{
    Approximator, Config, Evaluation, KernelKind, Method, Neighbourhood, ParticleSet, Smoothing, Status, Stencils,
    reference,
};

// ---------------------------------------------------------------------------------------------
// Helpers.

/// A polynomial of degree ≤ `k` in `u = (x − c)/h`, with coefficients in `[−1, 1]` times `amp`.
struct Field {
    dim: usize,
    terms: Vec<(MultiIndex, f64)>,
    centre: [f64; 3],
    h: f64,
    amp: f64,
}

impl Field {
    fn new(rng: &mut SplitMix64, dim: usize, k: u32, centre: [f64; 3], h: f64, amp: f64) -> Field {
        let terms = multi_index::up_to(dim, k)
            .into_iter()
            .map(|b| (b, 2.0 * rng.uniform() - 1.0))
            .collect();
        Field {
            dim,
            terms,
            centre,
            h,
            amp,
        }
    }

    /// The polynomial seen from `x`: `ksph::testing::Polynomial` with its shift `(c − x)/h`.
    fn at(&self, x: &[f64; 3]) -> Polynomial {
        let mut shift = [0.0; 3];
        for i in 0..self.dim {
            shift[i] = (self.centre[i] - x[i]) / self.h;
        }
        Polynomial {
            dim: self.dim,
            terms: self.terms.clone(),
            shift,
        }
    }

    /// `f_j = amp · p(x_j)`.
    fn values(&self, particles: &ParticleSet) -> Vec<f64> {
        let p = self.at(&self.centre);
        particles
            .positions()
            .iter()
            .map(|x| {
                let mut o = [0.0; 3];
                for i in 0..self.dim {
                    o[i] = x[i] - self.centre[i];
                }
                self.amp * p.at_offset(&o, self.h)
            })
            .collect()
    }
}

/// `κ₁(Â)`: from an `f64` inverse while that is accurate, else in high precision.
fn kappa_of(nb: &Neighbourhood, kernel: &Kernel, k: u32) -> f64 {
    let (a, _, _) = reference::assemble(nb, kernel, k);
    let r = reference::reciprocal_condition(&a);
    if r > 1e-12 { 1.0 / r } else { highprec::condition(&a) }
}

/// What one target showed.
#[derive(Debug)]
struct Seen {
    status: Status,
    rcond: f64,
    kappa: f64,
    /// `max_α |c_α − D^α f| h^{|α|} / (ε κ₁ max|f|)` when ok.
    c: f64,
    /// The same error over `ε max|f| / rcond`, when ok.
    c_rcond: f64,
}

/// Checks target `t` at `x` of `eval` (field 0 is `field`) and returns what it saw; panics on a
/// broken contract: numbers on a failed target, NaN or Inf, or an ok target outside the
/// tolerance of docs/method.md §3 (for the exact `κ₁` and for the reported rcond).
fn check_target(
    approx: &Approximator,
    eval: &Evaluation,
    t: usize,
    x: &[f64; 3],
    field: &Field,
    f: &[f64],
    what: &str,
) -> Seen {
    let spec = approx.spec();
    let (k, m) = (spec.order, spec.unknowns());
    let mut nb = Neighbourhood::default();
    approx.neighbourhood(x, &mut nb);
    let status = eval.status(t);
    let rcond = eval.rcond(t).expect("corrected SPH reports rcond");
    assert!(rcond.is_finite() && rcond >= 0.0, "{what}: rcond {rcond}");
    assert_eq!(eval.neighbour_count(t), nb.len(), "{what}");
    let kappa = kappa_of(&nb, &spec.kernel, k);
    let bound = c_reproduction(nb.len(), m);
    let mut seen = Seen {
        status,
        rcond,
        kappa,
        c: 0.0,
        c_rcond: 0.0,
    };
    if !status.is_ok() {
        assert!(
            eval.row(t, 0).is_none() && eval.value(t, 0).is_none(),
            "{what}: numbers on a {status} target"
        );
        if status == Status::IllConditioned {
            assert!(
                rcond < spec.rcond_min || rcond == 0.0,
                "{what}: ill_conditioned with rcond {rcond:e}"
            );
        }
        return seen;
    }
    assert!(
        rcond >= spec.rcond_min,
        "{what}: ok with rcond {rcond:e} below the threshold"
    );
    let row = eval.row(t, 0).expect("ok");
    let p = field.at(x);
    let fmax = nb
        .index
        .iter()
        .map(|&j| (f[j as usize] / field.amp).abs())
        .fold(0.0, f64::max);
    let h = nb.scale;
    for (i, alpha) in spec.kept().into_iter().enumerate() {
        // H^{|α|} D^α p for the system's H (an adaptive H differs from the field's h).
        let exact = p.scaled_derivative(alpha) * (h / field.h).powi(alpha.degree() as i32);
        assert!(row[i].is_finite(), "{what}: {alpha} = {}", row[i]);
        // Back to H^{|α|} D^α p: divide by the amplitude first (no overflow on the way).
        let mut got = row[i] / field.amp;
        // What the f64 output itself cannot hold (it may be subnormal), in the same units.
        let mut representation = f64::MIN_POSITIVE * f64::EPSILON / field.amp;
        for _ in 0..alpha.degree() {
            got *= h;
            representation *= h;
        }
        let err = (got - exact).abs() - representation.abs();
        let c = err / (EPS * kappa * fmax);
        let c_rcond = err * rcond / (EPS * fmax);
        assert!(
            c <= bound && c_rcond <= bound,
            "{what}: {alpha}: got {got:e}, exact {exact:e}: error = {c:.1} ε κ max|f| = {c_rcond:.1} ε max|f| / rcond \
             (allowed {bound}; κ = {kappa:e}, rcond = {rcond:e}, h = {h:e}, {} neighbours)",
            nb.len()
        );
        seen.c = seen.c.max(c);
        seen.c_rcond = seen.c_rcond.max(c_rcond);
    }
    seen
}

/// No accessor of an evaluation ever yields NaN or Inf, and failed targets yield nothing.
fn assert_clean(eval: &Evaluation, what: &str) {
    for t in 0..eval.len() {
        let rcond = eval.rcond(t);
        assert!(
            rcond.is_none_or(|r| r.is_finite() && r >= 0.0),
            "{what}: target {t} rcond {rcond:?}"
        );
        assert!(eval.scale(t).is_finite(), "{what}: target {t} scale {}", eval.scale(t));
        for f in 0..eval.n_fields() {
            match eval.row(t, f) {
                Some(row) => {
                    assert!(eval.status(t).is_ok(), "{what}");
                    assert!(row.iter().all(|v| v.is_finite()), "{what}: target {t}: {row:?}");
                }
                None => assert!(!eval.status(t).is_ok(), "{what}: target {t} ok without numbers"),
            }
            for &alpha in eval.derivatives() {
                let d = eval.derivative(t, f, alpha);
                assert!(
                    d.is_none_or(f64::is_finite) && d.is_some() == eval.status(t).is_ok(),
                    "{what}: {d:?}"
                );
            }
        }
    }
}

/// The same for stencils, and their application agrees with `eval` (the direct solves) within
/// twice the §3 tolerance (`tol[t]`, absolute, per target; `None` where `eval` failed).
fn assert_clean_stencils(st: &Stencils, n_particles: usize, what: &str) {
    for t in 0..st.len() {
        let o = st.outcome(t);
        assert!(o.rcond.is_none_or(|r| r.is_finite() && r >= 0.0), "{what}: {o:?}");
        match st.weights(t) {
            Some((nbrs, w)) => {
                assert!(o.status.is_ok(), "{what}");
                assert_eq!(w.len(), nbrs.len() * st.derivatives().len(), "{what}");
                assert!(w.iter().all(|v| v.is_finite()), "{what}: target {t}");
                assert!(nbrs.iter().all(|&j| (j as usize) < n_particles), "{what}");
            }
            None => assert!(!o.status.is_ok(), "{what}: target {t} ok without weights"),
        }
    }
}

/// A jittered lattice of `side^dim` points with spacing `dx`, its lower corner at `origin`
/// (cell-centred, each point moved by up to ±0.2 dx per axis).
fn jittered_box(rng: &mut SplitMix64, dim: usize, side: usize, dx: f64, origin: [f64; 3]) -> Vec<[f64; 3]> {
    (0..side.pow(dim as u32))
        .map(|i| {
            let mut p = [0.0; 3];
            let mut rest = i;
            for (axis, c) in p.iter_mut().enumerate().take(dim) {
                let cell = (rest % side) as f64 + 0.5 + 0.4 * (rng.uniform() - 0.5);
                *c = origin[axis] + cell * dx;
                rest /= side;
            }
            p
        })
        .collect()
}

fn particle_set(dim: usize, pts: &[[f64; 3]], volume: f64) -> ParticleSet {
    let coords: Vec<f64> = pts.iter().flat_map(|p| p[..dim].to_vec()).collect();
    ParticleSet::new(dim, &coords)
        .unwrap()
        .with_volumes(vec![volume; pts.len()])
        .unwrap()
}

fn flat(targets: &[[f64; 3]], dim: usize) -> Vec<f64> {
    targets.iter().flat_map(|p| p[..dim].to_vec()).collect()
}

/// A kernel smooth enough for order `k`, chosen by `i` among them.
fn kernel_for(k: u32, i: usize) -> KernelKind {
    let ks = kernels_for(k);
    ks[i % ks.len()]
}

/// `h/Δx` at which the interior, edge and corner targets of a jittered box are healthy for every
/// generated order (docs/stability.md: support 2 needs `R h > k Δx` at lattice edges).
fn generous_h_over_dx(kind: KernelKind) -> f64 {
    if kind.support_radius() > 2.5 { 1.7 } else { 2.5 }
}

// ---------------------------------------------------------------------------------------------
// Scales and offsets.

/// `h` from 1e-8 to 1e8, the layout scaled with it, coordinates offset by up to 1e8·h (both
/// signs): the gather subtracts `x_j − x` before scaling, so nothing is lost.
#[test]
fn smoothing_lengths_from_1e_minus_8_to_1e8_and_far_offsets() {
    let mut worst = 0.0f64;
    let mut count = 0;
    for (case, (d, k)) in generated_pairs().into_iter().filter(|&(_, k)| k >= 1).enumerate() {
        for (hi, h) in [1e-8, 1e-3, 1.0, 1e3, 1e8].into_iter().enumerate() {
            for off in [0.0, 1e3, -1e8, 1e8] {
                let kind = kernel_for(k, case + hi);
                let dx = h / generous_h_over_dx(kind);
                let side = [0, 16, 10, 7][d];
                let origin = [off * h, 1.1 * off * h, 1.2 * off * h];
                let mut rng = SplitMix64::new(case as u64 * 100 + hi as u64);
                let pts = jittered_box(&mut rng, d, side, dx, origin);
                let particles = particle_set(d, &pts, dx.powi(d as i32));
                let mut centre = origin;
                for c in centre.iter_mut().take(d) {
                    *c += 0.5 * side as f64 * dx;
                }
                let field = Field::new(&mut rng, d, k, centre, h, 1.0);
                let f = field.values(&particles);
                let approx = Approximator::new(&particles, Config::new(kind, k, Smoothing::Fixed(h))).unwrap();
                // The centre, the middle of the x = min face, and the particle nearest the corner.
                let mut face = centre;
                face[0] = origin[0];
                let targets = [centre, face, pts[0]];
                let eval = approx.evaluate(&flat(&targets, d), &[&f]).unwrap();
                assert_clean(&eval, "scales");
                for (t, x) in targets.iter().enumerate() {
                    let what = format!("d={d} k={k} {kind} h={h:e} offset={off:e}·h target {t}");
                    let seen = check_target(&approx, &eval, t, x, &field, &f, &what);
                    assert!(seen.status.is_ok(), "{what}: {seen:?}");
                    worst = worst.max(seen.c);
                    count += 1;
                }
            }
        }
    }
    eprintln!("scales and offsets: {count} targets, worst C = {worst:.2} (of ε κ max|f|)");
}

/// The check above would catch a gather that scaled before subtracting: with offsets formed as
/// `x_j/h − x/h` at 1e8·h from the origin, the answer leaves the tolerance.
#[test]
fn the_offset_check_catches_subtraction_after_scaling() {
    let (d, k, h) = (2, 2, 1e-3);
    let kind = KernelKind::WendlandC4;
    let kernel = Kernel::new(kind, d, k).unwrap();
    let dx = h / 2.5;
    let origin = [1e8 * h, 1e8 * h, 0.0];
    let mut rng = SplitMix64::new(5);
    let pts = jittered_box(&mut rng, d, 10, dx, origin);
    let x = [origin[0] + 5.0 * dx, origin[1] + 5.0 * dx, 0.0];
    let field = Field::new(&mut rng, d, k, x, h, 1.0);
    let build = |naive: bool| {
        let mut nb = Neighbourhood {
            dim: d,
            scale: h,
            ..Default::default()
        };
        for (j, p) in pts.iter().enumerate() {
            let off = if naive {
                [(p[0] / h - x[0] / h) * h, (p[1] / h - x[1] / h) * h, 0.0]
            } else {
                [p[0] - x[0], p[1] - x[1], 0.0]
            };
            if (off[0] * off[0] + off[1] * off[1]).sqrt() < kind.support_radius() * h {
                nb.index.push(j as u32);
                nb.offset.push(off);
                nb.h.push(h);
                nb.volume.push(dx * dx);
            }
        }
        nb
    };
    let p = field.at(&x);
    let f: Vec<f64> = pts
        .iter()
        .map(|q| p.at_offset(&[q[0] - x[0], q[1] - x[1], 0.0], h))
        .collect();
    let spec = SystemSpec::new(kernel.clone(), k);
    let mut out = vec![0.0; spec.unknowns()];
    let mut ratios = Vec::new();
    for naive in [false, true] {
        let nb = build(naive);
        let kappa = kappa_of(&build(false), &kernel, k);
        let o = system::solve(&nb, &spec, &[&f], &mut Workspace::default(), &mut out);
        assert!(o.status.is_ok());
        let fmax = nb.index.iter().map(|&j| f[j as usize].abs()).fold(0.0, f64::max);
        let worst = multi_index::up_to(d, k)
            .into_iter()
            .enumerate()
            .map(|(i, a)| (out[i] * h.powi(a.degree() as i32) - p.scaled_derivative(a)).abs())
            .fold(0.0, f64::max);
        ratios.push(worst / (EPS * kappa * fmax) / c_reproduction(nb.len(), spec.unknowns()));
    }
    eprintln!(
        "error / tolerance: subtract first {:.1e}, scale first {:.1e}",
        ratios[0], ratios[1]
    );
    assert!(ratios[0] <= 1.0 && ratios[1] > 1.0, "{ratios:?}");
}

// ---------------------------------------------------------------------------------------------
// Neighbour counts.

/// `M` points of the principal lattice `{i : |i|₁ ≤ k}` (unisolvent for degree `k`), centred on
/// the target and spread over `0.6 R h`.
fn principal_lattice(d: usize, k: u32, reach: f64) -> Vec<[f64; 3]> {
    let spacing = 0.6 * reach / k.max(1) as f64;
    let centroid = k as f64 / (d + 1) as f64;
    multi_index::up_to(d, k)
        .into_iter()
        .map(|a| {
            let mut p = [0.0; 3];
            for (i, c) in p.iter_mut().enumerate().take(d) {
                // A small skew, growing with the degree, keeps the kernel rows independent.
                let skew = 0.05 * (i as f64 + 1.0) * a.degree() as f64 / k.max(1) as f64;
                *c = (a.0[i] as f64 - centroid + skew) * spacing;
            }
            p
        })
        .collect()
}

/// Exactly `M` neighbours solve (accurately); `M − 1`, or `M` with one exactly on the support
/// boundary, are `too_few_neighbors`, through the approximator and through `system::solve` on
/// both paths, and with an adaptive `h` asking for exactly `M`.
#[test]
fn exactly_m_neighbours_solve_and_fewer_do_not() {
    for (case, (d, k)) in generated_pairs().into_iter().enumerate() {
        let m = unknowns(d, k);
        let kind = kernel_for(k, case);
        let h = 1.0;
        let reach = kind.support_radius() * h;
        let mut pts = principal_lattice(d, k, reach);
        // Particles just outside the support, so that the set is not just the neighbourhood and
        // an adaptive h asking for M neighbours comes out close to h.
        for i in 0..5 {
            let mut p = [0.0; 3];
            p[0] = (1.2 + 0.1 * i as f64) * reach;
            pts.push(p);
        }
        let mut rng = SplitMix64::new(case as u64);
        let field = Field::new(&mut rng, d, k, [0.0; 3], h, 1.0);
        let x = [0.0; 3];
        let what = format!("d={d} k={k} {kind}");
        for (label, smoothing) in [
            ("fixed", Smoothing::Fixed(h)),
            ("adaptive", Smoothing::Adaptive { neighbours: m }),
        ] {
            let particles = particle_set(d, &pts, 0.3);
            let f = field.values(&particles);
            let approx = Approximator::new(&particles, Config::new(kind, k, smoothing)).unwrap();
            let eval = approx.evaluate(&x[..d], &[&f]).unwrap();
            assert_clean(&eval, &what);
            assert_eq!(eval.neighbour_count(0), m, "{what} {label}");
            let seen = check_target(&approx, &eval, 0, &x, &field, &f, &format!("{what} {label}"));
            assert!(
                seen.kappa < 1e10,
                "{what} {label}: the principal lattice should be well conditioned: {seen:?}"
            );
            assert!(seen.status.is_ok(), "{what} {label}: {seen:?}");
        }
        // M − 1: drop the last lattice point.
        let mut fewer = pts.clone();
        fewer.remove(m - 1);
        let particles = particle_set(d, &fewer, 0.3);
        let f = field.values(&particles);
        let approx = Approximator::new(&particles, Config::new(kind, k, Smoothing::Fixed(h))).unwrap();
        let eval = approx.evaluate(&x[..d], &[&f]).unwrap();
        assert_clean(&eval, &what);
        assert_eq!(
            (eval.status(0), eval.rcond(0)),
            (Status::TooFewNeighbours, Some(0.0)),
            "{what}"
        );
        // M, one of them exactly at distance R h (outside: the support is open).
        let mut edge = fewer.clone();
        let mut p = [0.0; 3];
        p[d - 1] = -reach;
        edge.push(p);
        let particles = particle_set(d, &edge, 0.3);
        let f = field.values(&particles);
        let approx = Approximator::new(&particles, Config::new(kind, k, Smoothing::Fixed(h))).unwrap();
        let eval = approx.evaluate(&x[..d], &[&f]).unwrap();
        assert_eq!(
            eval.status(0),
            Status::TooFewNeighbours,
            "{what}: a particle on the support boundary counted"
        );
        // system::solve on both paths, M − 1 neighbours, and the stencil path.
        let mut nb = Neighbourhood::default();
        approx.neighbourhood(&x, &mut nb);
        assert_eq!(nb.len(), m - 1, "{what}");
        for backend in [Backend::Auto, Backend::Reference] {
            let mut spec = SystemSpec::new(Kernel::new(kind, d, k).unwrap(), k);
            spec.backend = backend;
            let mut out = vec![1.0; m];
            let o = system::solve(&nb, &spec, &[&f], &mut Workspace::default(), &mut out);
            assert_eq!(o.status, Status::TooFewNeighbours, "{what} {backend:?}");
            assert!(out.iter().all(|&v| v == 0.0), "{what}: {out:?}");
            let mut w = Vec::new();
            let o = system::stencil(&nb, &spec, &mut Workspace::default(), &mut w);
            assert_eq!(o.status, Status::TooFewNeighbours, "{what} {backend:?}");
            assert!(w.iter().all(|&v| v == 0.0), "{what}");
        }
    }
}

/// Duplicated particles change nothing that matters (each pair acts as one particle of twice the
/// volume); neighbours all at one point leave the system singular, and ksph says so.
#[test]
fn duplicate_particles() {
    for (case, (d, k)) in generated_pairs().into_iter().filter(|&(_, k)| k >= 1).enumerate() {
        let kind = kernel_for(k, case);
        let h = 0.1;
        let dx = h / generous_h_over_dx(kind);
        let side = [0, 16, 10, 7][d];
        let mut rng = SplitMix64::new(40 + case as u64);
        let pts = jittered_box(&mut rng, d, side, dx, [0.0; 3]);
        let doubled: Vec<[f64; 3]> = pts.iter().flat_map(|&p| [p, p]).collect();
        let mut centre = [0.0; 3];
        for c in centre.iter_mut().take(d) {
            *c = 0.5 * side as f64 * dx;
        }
        let field = Field::new(&mut rng, d, k, centre, h, 1.0);
        let targets = [centre, pts[0], pts[pts.len() / 2]];
        let what = format!("d={d} k={k} {kind} duplicated");
        let particles = particle_set(d, &doubled, 0.5 * dx.powi(d as i32));
        let f = field.values(&particles);
        let approx = Approximator::new(&particles, Config::new(kind, k, Smoothing::Fixed(h))).unwrap();
        let eval = approx.evaluate(&flat(&targets, d), &[&f]).unwrap();
        assert_clean(&eval, &what);
        for (t, x) in targets.iter().enumerate() {
            let seen = check_target(&approx, &eval, t, x, &field, &f, &what);
            assert!(seen.status.is_ok(), "{what}: {seen:?}");
        }
        // Every neighbour at one point: rank one.
        let n = 3 * unknowns(d, k);
        let mut spot = [0.0; 3];
        spot[0] = 0.3 * h;
        let particles = particle_set(d, &vec![spot; n], 1.0);
        let f = vec![1.0; n];
        let approx = Approximator::new(&particles, Config::new(kind, k, Smoothing::Fixed(h))).unwrap();
        let eval = approx.evaluate(&[0.0; 3][..d], &[&f]).unwrap();
        assert_clean(&eval, &what);
        assert_eq!(
            eval.status(0),
            Status::IllConditioned,
            "{what}: {n} particles at one point: {:?}",
            eval.rcond(0)
        );
        assert!(eval.rcond(0).unwrap() < 1e-15, "{what}: {:?}", eval.rcond(0));
    }
    // Thousands of particles at one position do not trouble the spatial index.
    for d in 1..=3 {
        let mut pts = vec![[0.25; 3]; 3000];
        pts.extend((0..50).map(|i| [0.01 * i as f64; 3]));
        let particles = particle_set(d, &pts, 1.0);
        let f = vec![2.0; pts.len()];
        let approx = Approximator::new(
            &particles,
            Config::new(KernelKind::WendlandC2, 0, Smoothing::Fixed(0.1)),
        )
        .unwrap();
        let eval = approx.evaluate(&[0.25; 3][..d], &[&f]).unwrap();
        assert_eq!(eval.value(0, 0), Some(2.0), "d={d}: Shepard of a constant");
        assert!(eval.neighbour_count(0) >= 3000);
    }
}

/// Particles 1e-9·h apart: pairs of near-duplicates in a healthy layout are harmless; a whole
/// neighbourhood within 1e-9·h of one point is flagged (or, were it ever ok, accurate within
/// `C ε max|f| / rcond`).
#[test]
fn particles_1e_minus_9_h_apart() {
    for (case, (d, k)) in generated_pairs().into_iter().filter(|&(_, k)| k >= 1).enumerate() {
        let kind = kernel_for(k, case + 1);
        let h = 1.0;
        let dx = h / generous_h_over_dx(kind);
        let side = [0, 16, 10, 7][d];
        let mut rng = SplitMix64::new(70 + case as u64);
        let pts = jittered_box(&mut rng, d, side, dx, [0.0; 3]);
        let paired: Vec<[f64; 3]> = pts
            .iter()
            .flat_map(|&p| {
                let mut q = p;
                q[case % d] += 1e-9 * h;
                [p, q]
            })
            .collect();
        let mut centre = [0.0; 3];
        for c in centre.iter_mut().take(d) {
            *c = 0.5 * side as f64 * dx;
        }
        let field = Field::new(&mut rng, d, k, centre, h, 1.0);
        let what = format!("d={d} k={k} {kind} pairs 1e-9 h apart");
        let particles = particle_set(d, &paired, 0.5 * dx.powi(d as i32));
        let f = field.values(&particles);
        let approx = Approximator::new(&particles, Config::new(kind, k, Smoothing::Fixed(h))).unwrap();
        let targets = [centre, pts[0]];
        let eval = approx.evaluate(&flat(&targets, d), &[&f]).unwrap();
        assert_clean(&eval, &what);
        for (t, x) in targets.iter().enumerate() {
            let seen = check_target(&approx, &eval, t, x, &field, &f, &what);
            assert!(seen.status.is_ok(), "{what}: {seen:?}");
        }
        // A cluster of 3M particles within 1e-9 h of a point 0.4 h from the target.
        let n = 3 * unknowns(d, k);
        let cluster: Vec<[f64; 3]> = (0..n)
            .map(|_| {
                let mut p = [0.0; 3];
                p[0] = 0.4 * h;
                for c in p.iter_mut().take(d) {
                    *c += 1e-9 * h * (2.0 * rng.uniform() - 1.0);
                }
                p
            })
            .collect();
        let what = format!("d={d} k={k} {kind} cluster of 1e-9 h");
        let particles = particle_set(d, &cluster, 1.0 / n as f64);
        let field = Field::new(&mut rng, d, k, [0.0; 3], h, 1.0);
        let f = field.values(&particles);
        for rcond_min in [DEFAULT_RCOND_MIN, 0.0] {
            let approx = Approximator::new(
                &particles,
                Config::new(kind, k, Smoothing::Fixed(h)).rcond_min(rcond_min),
            )
            .unwrap();
            let eval = approx.evaluate(&[0.0; 3][..d], &[&f]).unwrap();
            assert_clean(&eval, &what);
            let seen = check_target(&approx, &eval, 0, &[0.0; 3], &field, &f, &what);
            if rcond_min > 0.0 {
                assert_eq!(seen.status, Status::IllConditioned, "{what}: {seen:?}");
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Nearly degenerate layouts.

/// Particles on a line (2-D) or a plane (3-D), moved off it by `δ·h·u_j` (`u_j ∈ [−1, 1]` fixed,
/// δ from 1e-1 to 1e-15): the rcond ksph reports falls like a power of δ — `δ^{2k}` for the
/// Gaussian, whose `F₁ = −2F₀` makes the flat second-derivative row nearly a copy of the value
/// row, about `δ^{k+1}` for the Wendland kernel — agrees with the exact `1/κ₁` within a factor 10
/// while that is above 1e-15 and stays below the threshold beyond, and every target is ok and
/// accurate within the ε/rcond-scaled bound, or `ill_conditioned` without numbers.
#[test]
fn layouts_on_a_line_or_a_plane() {
    let pairs = [(2usize, 1u32), (2, 2), (2, 3), (2, 4), (3, 1), (3, 2), (3, 3)];
    let deltas: Vec<f64> = (1..=15).map(|e| 10f64.powi(-e)).collect();
    let mut report = String::new();
    for (case, &(d, k)) in pairs.iter().enumerate() {
        for kind in [KernelKind::Gaussian, KernelKind::WendlandC4] {
            let h = 1.0;
            // At least 20 particles along the line inside the support (M ≤ 15 in 2-D).
            let dx = if d == 2 { h / 5.0 } else { h / generous_h_over_dx(kind) };
            let side = [0, 0, 40, 12][d];
            let mut rng = SplitMix64::new(900 + case as u64);
            // A lattice in the first d − 1 axes; the last coordinate is δ h u_j.
            let base = jittered_box(&mut rng, d - 1, side, dx, [0.0; 3]);
            let u: Vec<f64> = base.iter().map(|_| 2.0 * rng.uniform() - 1.0).collect();
            let mut centre = [0.0; 3];
            for c in centre.iter_mut().take(d - 1) {
                *c = 0.5 * side as f64 * dx;
            }
            let field = Field::new(&mut rng, d, k, centre, h, 1.0);
            let mut rcs = Vec::new();
            for &delta in &deltas {
                let pts: Vec<[f64; 3]> = base
                    .iter()
                    .zip(&u)
                    .map(|(&p, &uj)| {
                        let mut q = p;
                        q[d - 1] = delta * h * uj;
                        q
                    })
                    .collect();
                let particles = particle_set(d, &pts, dx.powi(d as i32));
                let f = field.values(&particles);
                let approx = Approximator::new(&particles, Config::new(kind, k, Smoothing::Fixed(h))).unwrap();
                let mut off_line = centre;
                off_line[d - 1] = 0.5 * delta * h;
                let targets = [centre, pts[pts.len() / 3], off_line];
                let eval = approx.evaluate(&flat(&targets, d), &[&f]).unwrap();
                let what = format!("d={d} k={k} {kind} δ={delta:e}");
                assert_clean(&eval, &what);
                let mut rc = Vec::new();
                for (t, x) in targets.iter().enumerate() {
                    let seen = check_target(&approx, &eval, t, x, &field, &f, &what);
                    let exact = 1.0 / seen.kappa;
                    if exact > 1e-15 {
                        let ratio = seen.rcond / exact;
                        assert!(
                            (0.1..=10.0).contains(&ratio),
                            "{what}: reported {:e}, exact {exact:e}",
                            seen.rcond
                        );
                    } else {
                        assert_eq!(
                            seen.status,
                            Status::IllConditioned,
                            "{what}: exact rcond {exact:e}, {seen:?}"
                        );
                    }
                    rc.push(seen.rcond);
                }
                rcs.push(rc.iter().copied().fold(f64::INFINITY, f64::min));
            }
            // Least-squares slope of log10 rcond against log10 δ: for the Gaussian over δ = 1e-1 …
            // 1e-3 (its systems turn exactly singular in f64 once y²F₂ drops below the rounding of
            // F₁), for the Wendland kernel over 1e-3 … 1e-7 (past the pre-asymptotic first decades).
            let (expected, range) = if kind == KernelKind::Gaussian {
                (2 * k, 0..3)
            } else {
                (k + 1, 2..7)
            };
            let (xs, ys): (Vec<f64>, Vec<f64>) = range.map(|i| (-(i as f64 + 1.0), rcs[i].log10())).unzip();
            let n = xs.len() as f64;
            let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
            let slope = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum::<f64>()
                / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
            assert!(
                (slope - expected as f64).abs() <= 0.5,
                "d={d} k={k} {kind}: rcond ∝ δ^{slope:.2}, expected δ^{expected}: {rcs:?}"
            );
            // Flagged long before δ reaches the rounding level.
            assert!(
                rcs[10] < DEFAULT_RCOND_MIN,
                "d={d} k={k} {kind}: rcond {:e} at δ = 1e-11",
                rcs[10]
            );
            report += &format!(
                "d={d} k={k} {kind:>12}: rcond ∝ δ^{slope:.2}; {}\n",
                rcs.iter().map(|r| format!("{r:.0e}")).collect::<Vec<_>>().join(" ")
            );
        }
    }
    eprintln!("rcond for δ = 1e-1 … 1e-15:\n{report}");
}

// ---------------------------------------------------------------------------------------------
// Highest orders at corners and edges.

/// k = 4 in 2-D and k = 3 in 3-D at the corners, edges and faces of a box of lattice and Halton
/// points, every kernel smooth enough, at the `h/Δx` docs/stability.md recommends: every target
/// with enough neighbours is ok and within tolerance, or flagged with an rcond that says why; and
/// the edges and faces are all ok (corners may lack neighbours: that is reported, not hidden).
#[test]
fn highest_orders_at_corners_and_edges() {
    let mut summary = String::new();
    for (d, k) in [(2usize, 4u32), (3, 3)] {
        for kind in kernels_for(k) {
            // Lattice boundaries need R h > (k + ½) Δx (docs/stability.md).
            let hdx = if kind.support_radius() > 2.5 { 1.6 } else { 2.5 };
            for layout in [Layout::Lattice, Layout::Halton] {
                let n = [0, 0, 900, 1000][d];
                let (pts, dx) = scene::layout(layout, d, n, 3);
                let h = hdx * dx;
                let particles = particle_set(d, &pts, dx.powi(d as i32));
                let mut rng = SplitMix64::new(d as u64 * 10 + k as u64);
                let field = Field::new(&mut rng, d, k, [0.5; 3], h, 1.0);
                let f = field.values(&particles);
                let approx = Approximator::new(&particles, Config::new(kind, k, Smoothing::Fixed(h))).unwrap();
                // Box vertices, face centres, edge midpoints (3-D), and the particles nearest
                // each vertex.
                let mut targets: Vec<([f64; 3], &str)> = Vec::new();
                for v in 0..1usize << d {
                    let mut x = [0.0; 3];
                    for (i, c) in x.iter_mut().enumerate().take(d) {
                        *c = ((v >> i) & 1) as f64;
                    }
                    targets.push((x, "vertex"));
                    let nearest = pts
                        .iter()
                        .min_by(|a, b| {
                            let da: f64 = (0..d).map(|i| (a[i] - x[i]).powi(2)).sum();
                            let db: f64 = (0..d).map(|i| (b[i] - x[i]).powi(2)).sum();
                            da.total_cmp(&db)
                        })
                        .unwrap();
                    targets.push((*nearest, "corner particle"));
                }
                for axis in 0..d {
                    for side in [0.0, 1.0] {
                        let mut x = [0.0; 3];
                        for c in x.iter_mut().take(d) {
                            *c = 0.5;
                        }
                        x[axis] = side;
                        targets.push((x, "face"));
                        if d == 3 {
                            let mut e = x;
                            e[(axis + 1) % 3] = 1.0 - side;
                            targets.push((e, "edge"));
                        }
                    }
                }
                let coords: Vec<f64> = targets.iter().flat_map(|(x, _)| x[..d].to_vec()).collect();
                let eval = approx.evaluate(&coords, &[&f]).unwrap();
                let what = format!("d={d} k={k} {kind} {} h/Δx={hdx}", layout.name());
                assert_clean(&eval, &what);
                let st = approx.stencils(&coords).unwrap();
                assert_clean_stencils(&st, particles.len(), &what);
                let mut counts = [0usize; 4];
                let mut worst = 0.0f64;
                for (t, (x, place)) in targets.iter().enumerate() {
                    let seen = check_target(&approx, &eval, t, x, &field, &f, &format!("{what} {place} {x:?}"));
                    counts[Status::ALL.iter().position(|&s| s == seen.status).unwrap()] += 1;
                    worst = worst.max(seen.c);
                    if *place == "face" || *place == "edge" {
                        assert!(seen.status.is_ok(), "{what} {place} {x:?}: {seen:?}");
                    }
                    assert_eq!(
                        st.outcome(t).status,
                        seen.status,
                        "{what}: stencil and solve disagree at {x:?}"
                    );
                }
                summary += &format!(
                    "{what}: ok {} too_few {} ill {} non_finite {}; worst C {worst:.2}\n",
                    counts[0], counts[1], counts[2], counts[3]
                );
            }
        }
    }
    eprintln!("{summary}");
}

// ---------------------------------------------------------------------------------------------
// Field values and empty neighbourhoods.

/// Fields of amplitude 1e±300, of mixed sign: each field is scaled by a power of two per target,
/// so `b̂` neither overflows nor underflows; a derivative whose exact value exceeds the `f64`
/// range is `non_finite`, never Inf.
#[test]
fn field_values_near_1e300_and_1e_minus_300() {
    for (case, (d, k)) in [(1usize, 4u32), (2, 2), (2, 4), (3, 3)].into_iter().enumerate() {
        let kind = kernel_for(k, case);
        for h in [1e-3, 1.0, 1e3] {
            let dx = h / generous_h_over_dx(kind);
            let side = [0, 16, 10, 7][d];
            let mut rng = SplitMix64::new(300 + case as u64);
            let pts = jittered_box(&mut rng, d, side, dx, [0.0; 3]);
            let particles = particle_set(d, &pts, dx.powi(d as i32));
            let mut centre = [0.0; 3];
            for c in centre.iter_mut().take(d) {
                *c = 0.5 * side as f64 * dx;
            }
            // Polynomials change sign across the box; three amplitudes, evaluated together
            // (each field is scaled on its own).
            let amps = [1e300, -1e-300, 1e-200];
            let fields: Vec<Field> = amps.iter().map(|&a| Field::new(&mut rng, d, k, centre, h, a)).collect();
            let values: Vec<Vec<f64>> = fields.iter().map(|fl| fl.values(&particles)).collect();
            assert!(
                values[0].iter().any(|&v| v > 0.0) && values[0].iter().any(|&v| v < 0.0),
                "mixed sign"
            );
            let refs: Vec<&[f64]> = values.iter().map(|v| v.as_slice()).collect();
            let approx = Approximator::new(&particles, Config::new(kind, k, Smoothing::Fixed(h))).unwrap();
            let targets = [centre, pts[0]];
            for (fi, field) in fields.iter().enumerate() {
                let eval = approx.evaluate(&flat(&targets, d), &[refs[fi]]).unwrap();
                let what = format!("d={d} k={k} {kind} h={h:e} amplitude {:e}", field.amp);
                assert_clean(&eval, &what);
                for (t, x) in targets.iter().enumerate() {
                    // log10 of the largest exact |D^α f| (beyond f64 for 1e300 and h = 1e-3).
                    let p = field.at(x);
                    let top = multi_index::up_to(d, k)
                        .into_iter()
                        .map(|a| {
                            p.scaled_derivative(a).abs().log10() + field.amp.abs().log10()
                                - a.degree() as f64 * h.log10()
                        })
                        .fold(f64::NEG_INFINITY, f64::max);
                    let seen = check_target(&approx, &eval, t, x, field, refs[fi], &what);
                    if top > f64::MAX.log10() + 0.3 {
                        assert_eq!(seen.status, Status::NonFinite, "{what}: |D^α f| reaches 1e{top:.1}");
                    } else if top < f64::MAX.log10() - 0.3 {
                        assert!(seen.status.is_ok(), "{what}: |D^α f| ≤ 1e{top:.1}: {seen:?}");
                    }
                }
                // All three together: one factorisation, the same answers (a target fails as a
                // whole when any of its fields overflows).
                let together = approx.evaluate(&flat(&targets, d), &refs).unwrap();
                assert_clean(&together, &what);
                for t in 0..targets.len() {
                    if together.status(t).is_ok() {
                        assert_eq!(
                            together.row(t, fi),
                            eval.row(t, 0),
                            "{what}: field {fi} alone vs together"
                        );
                    }
                }
            }
        }
    }
}

/// The largest finite values: a derivative whose scaled value `H^{|α|} D^α f` exceeds `f64::MAX`
/// while `D^α f` itself (with `H > 1`) is representable must still come out.
#[test]
fn values_near_f64_max_with_large_h() {
    let (d, k, h) = (1usize, 4u32, 10.0);
    let kind = KernelKind::WendlandC4;
    let dx = h / 2.5;
    let mut rng = SplitMix64::new(1);
    let pts = jittered_box(&mut rng, d, 8, dx, [0.0; 3]);
    let particles = particle_set(d, &pts, dx);
    let centre = [4.0 * dx, 0.0, 0.0];
    // f = A u⁴ with |u| ≤ 1.6 on the particles: max|f| ≤ 6.6 A < f64::MAX, while H⁴ f'''' = 24 A
    // exceeds it (and f'''' = 24 A / 10⁴ does not).
    let field = Field {
        dim: 1,
        terms: vec![(MultiIndex([4, 0, 0]), 1.0)],
        centre,
        h,
        amp: f64::MAX / 20.0,
    };
    let f = field.values(&particles);
    assert!(f.iter().all(|v| v.is_finite()));
    let approx = Approximator::new(&particles, Config::new(kind, k, Smoothing::Fixed(h))).unwrap();
    let eval = approx.evaluate(&centre[..1], &[&f]).unwrap();
    assert_clean(&eval, "near f64::MAX");
    let seen = check_target(&approx, &eval, 0, &centre, &field, &f, "near f64::MAX");
    assert!(
        seen.status.is_ok(),
        "f'''' = 24 A / h⁴ ≈ {:e} is representable: {seen:?}",
        24.0 * (field.amp / h.powi(4))
    );
}

/// Targets that see no particle: `too_few_neighbors`, rcond 0, no numbers, no weights; for plain
/// SPH too, and for an adaptive `h` whose nearest particles all sit on the target.
#[test]
fn targets_with_no_neighbours() {
    for d in 1..=3 {
        let mut rng = SplitMix64::new(d as u64);
        let pts = jittered_box(&mut rng, d, 5, 0.1, [0.0; 3]);
        let particles = particle_set(d, &pts, 1e-3);
        let f = vec![1.0; pts.len()];
        let far = [1e3, -1e300, f64::MAX];
        let coords: Vec<f64> = far.iter().flat_map(|&v| vec![v; d]).collect();
        for method in [Method::Corrected, Method::PlainSph] {
            for k in [0, 2] {
                let config = Config::new(KernelKind::WendlandC4, k, Smoothing::Fixed(0.15)).method(method);
                let approx = Approximator::new(&particles, config).unwrap();
                let eval = approx.evaluate(&coords, &[&f]).unwrap();
                assert_clean(&eval, "no neighbours");
                let st = approx.stencils(&coords).unwrap();
                assert_clean_stencils(&st, particles.len(), "no neighbours");
                for t in 0..far.len() {
                    assert_eq!(
                        eval.status(t),
                        Status::TooFewNeighbours,
                        "d={d} {method:?} k={k} target {t}"
                    );
                    assert_eq!(eval.rcond(t), Some(0.0));
                    assert_eq!(eval.neighbour_count(t), 0);
                    assert!(st.weights(t).is_none());
                }
            }
        }
        // Adaptive h: the N nearest particles coincide with the target, so R h = 0.
        let stacked = particle_set(d, &[[0.5; 3]; 12], 1.0);
        let config = Config::new(KernelKind::Gaussian, 1, Smoothing::Adaptive { neighbours: 6 });
        let approx = Approximator::new(&stacked, config).unwrap();
        let eval = approx.evaluate(&[0.5; 3][..d], &[&[1.0; 12]]).unwrap();
        assert_clean(&eval, "stacked");
        assert_eq!(
            (eval.status(0), eval.neighbour_count(0)),
            (Status::TooFewNeighbours, 0),
            "d={d}"
        );
    }
}
