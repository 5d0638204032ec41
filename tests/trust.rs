//! "ok must mean right" (docs/method.md §10, docs/stability.md): the amplification indicator `Λ̂`
//! is the `Σ|w|` of the stencils, targets whose weights blow up are `unstable_stencil` rather than
//! ok with a wrong answer, the adaptive support cures them, and refinement against the data brings
//! minimal stencils to the accuracy of a column-pivoted QR solve.

use crate::common::{EPS, condition, least_squares};
use ksph::multi_index;
use ksph::reference;
use ksph::scene::{self, Layout, SplitMix64, TestFunction};
use ksph::system::{self, Backend, SystemSpec, Workspace};
use ksph::{
    Approximator, Config, Error, KernelKind, Neighbourhood, ParticleSet, Refinement, Smoothing, Status, Support,
};

/// A lattice (cell-centred, `side^d` points in the unit box) with Franke's function on it.
fn lattice(d: usize, side: usize) -> (ParticleSet, Vec<f64>, f64) {
    let (pts, dx) = scene::layout(Layout::Lattice, d, side.pow(d as u32), 0);
    let coords: Vec<f64> = pts.iter().flat_map(|p| p[..d].to_vec()).collect();
    let particles = ParticleSet::new(d, &coords)
        .unwrap()
        .with_volumes(vec![dx.powi(d as i32); pts.len()])
        .unwrap();
    let f = pts.iter().map(|p| TestFunction::Franke.value(p, d)).collect();
    (particles, f, dx)
}

/// Compadre's window at `x`: the support radius `R h` is `multiplier` times the distance of the
/// `M`-th nearest particle (issue "ok must mean right": the neighbours of its first example).
fn window_h(particles: &ParticleSet, x: &[f64; 3], m: usize, multiplier: f64, support: f64) -> f64 {
    let d = particles.dim();
    let mut dist: Vec<f64> = particles
        .positions()
        .iter()
        .map(|p| (0..d).map(|i| (p[i] - x[i]).powi(2)).sum::<f64>().sqrt())
        .collect();
    dist.sort_by(f64::total_cmp);
    multiplier * dist[m - 1] / support
}

/// The largest scaled error `max_α |ĉ_α − H^{|α|} D^α f| / max_j |f_j|` of `scaled` (derivatives
/// already in units of `H`) at `x`.
fn scaled_error(nb: &Neighbourhood, f: &[f64], k: u32, x: &[f64; 3], scaled: &[f64]) -> f64 {
    let d = nb.dim;
    let fmax = nb.index.iter().map(|&j| f[j as usize].abs()).fold(0.0, f64::max);
    multi_index::up_to(d, k)
        .iter()
        .zip(scaled)
        .map(|(a, c)| (c - TestFunction::Franke.derivative(*a, x, d) * nb.scale.powi(a.degree() as i32)).abs() / fmax)
        .fold(0.0, f64::max)
}

/// ksph's solve of `nb` (all derivatives, in units of `H`) under `lambda_max`, and its status.
fn solve_scaled(nb: &Neighbourhood, kind: KernelKind, k: u32, f: &[f64], lambda_max: f64) -> (Status, Vec<f64>) {
    let mut spec = SystemSpec::new(ksph::Kernel::new(kind, nb.dim, k).unwrap(), k);
    spec.amplification = true;
    spec.lambda_max = lambda_max;
    let mut out = vec![0.0; spec.unknowns()];
    let o = system::solve(nb, &spec, &[f], &mut Workspace::default(), &mut out);
    let scaled = multi_index::up_to(nb.dim, k)
        .iter()
        .zip(&out)
        .map(|(a, c)| c * nb.scale.powi(a.degree() as i32))
        .collect();
    (o.status, scaled)
}

/// The first example: 3-D lattice, targets just inside a face, Compadre's window with the
/// compact Wendland kernels. Without a threshold on `Λ̂` ksph calls targets ok whose error is
/// orders of magnitude above a least-squares fit on the same neighbours (the premise, asserted so
/// that the test shows what it guards against); with the default threshold every target whose
/// error exceeds 1000× the least-squares error is flagged. (Not every one above 10×: the survey in
/// docs/stability.md finds errors up to 370× the least-squares error under `Λ̂` below the default
/// in such windows, which is why the issue stays open on that point.)
#[test]
fn near_face_targets_with_large_errors_are_not_ok() {
    let (particles, f, dx) = lattice(3, 16);
    let (k, m) = (2, multi_index::count(3, 2));
    let mut rng = SplitMix64::new(3);
    let (mut premise, mut checked) = (0usize, 0usize);
    let mut nb = Neighbourhood::default();
    for kind in [KernelKind::WendlandC4, KernelKind::WendlandC6] {
        for delta in [0.01, 0.05, 0.07] {
            for multiplier in [1.4, 1.5, 1.6] {
                for _ in 0..4 {
                    let x = [
                        0.5 * dx + delta * dx,
                        0.35 + 0.3 * rng.uniform(),
                        0.35 + 0.3 * rng.uniform(),
                    ];
                    let h = window_h(&particles, &x, m, multiplier, kind.support_radius());
                    let approx = Approximator::new(&particles, Config::new(kind, k, Smoothing::Fixed(h))).unwrap();
                    approx.neighbourhood(&x, &mut nb);
                    let values: Vec<f64> = nb.index.iter().map(|&j| f[j as usize]).collect();
                    let Some(fit) = least_squares::fit(&nb, k, kind.support_radius(), &values) else {
                        continue;
                    };
                    let wls = scaled_error(&nb, &f, k, &x, &fit).max(1e-13);
                    let (before, c) = solve_scaled(&nb, kind, k, &f, f64::INFINITY);
                    let err = scaled_error(&nb, &f, k, &x, &c);
                    if before.is_ok() && err > 1000.0 * wls {
                        premise += 1;
                    }
                    // The default configuration (Λ̂ on by default), through the Approximator as
                    // users call it.
                    let judged = Approximator::new(&particles, Config::new(kind, k, Smoothing::Fixed(h))).unwrap();
                    let eval = judged.evaluate(&x[..3], &[&f]).unwrap();
                    let what = format!("{kind} δ={delta} ×{multiplier} at {x:?}: error {err:e}, least squares {wls:e}");
                    if eval.status(0).is_ok() {
                        assert!(err <= 1000.0 * wls, "{what}: ok with Λ̂ {:?}", eval.lambda(0));
                    } else {
                        assert!(eval.row(0, 0).is_none(), "{what}: numbers on a failed target");
                    }
                    checked += 1;
                }
            }
        }
    }
    assert!(
        premise >= 3,
        "only {premise} wrong targets reported ok without a threshold"
    );
    assert!(checked > 50, "{checked} targets checked");
}

/// `Λ̂` is the `Σ|w|` of the stencils: with `h` a power of two, unscaling the weights is exact, so
/// `max_α h^{|α|} Σ_j |w_{αj}|` summed in neighbour order is `Stencils::lambda` bit for bit (both
/// paths); on the reference path the direct evaluation computes the same numbers the same way;
/// the generated path's direct evaluation (lane sums, fused multiply-adds) agrees within the
/// rounding of `Φ̂ = Â⁻¹ W`: `(2M κ₁ + M + n) ε max_α Σ_j Σ_r |Â⁻¹_{αr}| |W_{rj}|`.
#[test]
fn lambda_is_the_sum_of_absolute_weights() {
    let mut rng = SplitMix64::new(17);
    for (d, k) in [(1, 2), (2, 2), (2, 3), (3, 2)] {
        let h = 0.0625;
        let side = [0, 200, 32, 16][d];
        let (pts, dx) = scene::layout(Layout::Jittered, d, side_pow(side, d), 5);
        let coords: Vec<f64> = pts.iter().flat_map(|p| p[..d].to_vec()).collect();
        let particles = ParticleSet::new(d, &coords)
            .unwrap()
            .with_volumes(vec![dx.powi(d as i32); pts.len()])
            .unwrap();
        let targets: Vec<f64> = (0..40 * d).map(|_| rng.uniform()).collect();
        for backend in [Backend::Auto, Backend::Reference] {
            let config = Config::new(KernelKind::Gaussian, k, Smoothing::Fixed(h))
                .backend(backend)
                .lambda_max(f64::INFINITY);
            let approx = Approximator::new(&particles, config).unwrap();
            let st = approx.stencils(&targets).unwrap();
            let f = vec![1.0; particles.len()];
            let eval = approx.evaluate(&targets, &[&f]).unwrap();
            let degrees: Vec<i32> = st.derivatives().iter().map(|a| a.degree() as i32).collect();
            for t in 0..st.len() {
                let Some((nbrs, w)) = st.weights(t) else { continue };
                let n = nbrs.len();
                let from_weights = degrees
                    .iter()
                    .enumerate()
                    .map(|(i, &deg)| {
                        w[i * n..(i + 1) * n]
                            .iter()
                            .map(|v| (v * h.powi(deg)).abs())
                            .sum::<f64>()
                    })
                    .fold(0.0, f64::max);
                let what = format!("d={d} k={k} {backend:?} target {t}");
                assert_eq!(st.lambda(t).map(f64::to_bits), Some(from_weights.to_bits()), "{what}");
                let direct = eval.lambda(t).expect("solved");
                if backend == Backend::Reference {
                    assert_eq!(direct.to_bits(), from_weights.to_bits(), "{what}");
                } else {
                    let mut nb = Neighbourhood::default();
                    let mut x = [0.0; 3];
                    x[..d].copy_from_slice(&targets[t * d..(t + 1) * d]);
                    approx.neighbourhood(&x, &mut nb);
                    let kernel = ksph::Kernel::new(KernelKind::Gaussian, d, k).unwrap();
                    let (a, wm, _) = reference::assemble(&nb, &kernel, k);
                    let inv = a.clone().try_inverse().unwrap();
                    let abs = inv.abs() * wm.abs();
                    let scale = (0..abs.nrows()).map(|r| abs.row(r).sum()).fold(0.0, f64::max);
                    let mm = a.nrows() as f64;
                    let kappa = condition(&nb, &kernel, k);
                    let bound = (2.0 * mm * kappa + mm + n as f64) * EPS * scale;
                    assert!(
                        (direct - from_weights).abs() <= bound,
                        "{what}: direct {direct:e}, stencil {from_weights:e}, bound {bound:e}"
                    );
                }
            }
        }
    }
}

fn side_pow(side: usize, d: usize) -> usize {
    side.pow(d as u32)
}

/// The adaptive support recovers targets that the default flags, and reports the `h` it used; the
/// targets that were ok keep their numbers and their `h`.
#[test]
fn adaptive_support_recovers_flagged_targets() {
    let (particles, f, dx) = lattice(3, 16);
    let (k, m) = (2, multi_index::count(3, 2));
    let kind = KernelKind::WendlandC6;
    let mut rng = SplitMix64::new(9);
    let (mut flagged, mut recovered, mut untouched) = (0, 0, 0);
    for delta in [0.01, 0.05, 0.1, 0.3] {
        for _ in 0..6 {
            let x = [
                0.5 * dx + delta * dx,
                0.35 + 0.3 * rng.uniform(),
                0.35 + 0.3 * rng.uniform(),
            ];
            let h = window_h(&particles, &x, m, 1.5, kind.support_radius());
            let config = Config::new(kind, k, Smoothing::Fixed(h)).amplification(true);
            let before = Approximator::new(&particles, config.clone())
                .unwrap()
                .evaluate(&x, &[&f])
                .unwrap();
            let cured = Approximator::new(&particles, config.support(Support::adaptive()))
                .unwrap()
                .evaluate(&x, &[&f])
                .unwrap();
            if before.status(0).is_ok() {
                assert_eq!(cured.row(0, 0), before.row(0, 0), "{x:?}");
                assert_eq!(cured.scale(0), h);
                untouched += 1;
                continue;
            }
            flagged += 1;
            if cured.status(0).is_ok() {
                recovered += 1;
                let used = cured.scale(0);
                assert!(
                    used > h && used <= 2.0 * h * (1.0 + 1e-12),
                    "{x:?}: h used {used} for {h}"
                );
                assert!(cured.lambda(0).unwrap() <= system::default_lambda_max(k));
            }
        }
    }
    assert!(
        flagged >= 3 && untouched >= 1,
        "flagged {flagged}, untouched {untouched}"
    );
    assert_eq!(recovered, flagged, "the cure recovered {recovered} of {flagged}");
}

/// Refinement against the data on minimal and near-minimal stencils (`n = M … M + 2`, the outer
/// neighbours at the support's edge, where the kernel is nearly zero): on polynomial data of
/// degree ≤ k, value and gradient errors within `10 ε max|f|` of a column-pivoted QR solve of the
/// same fit (whose error is rounding alone) is the goal; what one can promise is less: the residual
/// `f_j − Σ_α ĉ_α y_j^α/α!` is known only to the rounding of its terms, `(M + 2) ε T` with
/// `T = max_j Σ_α |ĉ_α y_j^α/α!|` (the monomials and the data each rounded), and that reaches the
/// result through ksph's weights, amplified by at most `Λ̂`. So the bound is the QR error plus
/// `(M + 2) ε Λ̂ T`, and never worse than the unrefined path, wherever ksph reports the target ok
/// (docs/stability.md, "Refinement against the data", has how far this is from `10 ε`).
#[test]
fn refinement_against_the_data_reaches_qr_accuracy_on_minimal_stencils() {
    let mut rng = SplitMix64::new(23);
    let mut cases = 0;
    // The largest (refined − QR) and (unrefined − QR) excess seen, in units of ε max|f|.
    let (mut worst_refined, mut worst_plain) = (0.0f64, 0.0f64);
    for (d, k) in [(1usize, 1u32), (1, 2), (2, 1), (2, 2)] {
        let m = multi_index::count(d, k);
        for kind in [KernelKind::WendlandC4, KernelKind::WendlandC2, KernelKind::CubicSpline] {
            if kind.smoothness().is_some_and(|s| s < k) {
                continue;
            }
            let kernel = ksph::Kernel::new(kind, d, k).unwrap();
            let support = kernel.support_radius();
            for extra in 0..=2 {
                for _ in 0..20 {
                    let n = m + extra;
                    let h = 1.0;
                    let mut nb = Neighbourhood {
                        dim: d,
                        scale: h,
                        ..Default::default()
                    };
                    for j in 0..n {
                        // The first M − 1 well inside, the rest just inside the edge.
                        let radius = if j + 1 < m {
                            0.3 + 0.9 * rng.uniform()
                        } else {
                            support * (1.0 - 0.05 * (1.0 - rng.uniform()))
                        };
                        let mut dir = [0.0; 3];
                        for c in dir.iter_mut().take(d) {
                            *c = rng.uniform() - 0.5;
                        }
                        let norm = (0..d).map(|i| dir[i] * dir[i]).sum::<f64>().sqrt();
                        let mut off = [0.0; 3];
                        for i in 0..d {
                            off[i] = dir[i] / norm * radius;
                        }
                        nb.offset.push(off);
                        nb.volume.push(1.0);
                        nb.h.push(h);
                        nb.index.push(j as u32);
                    }
                    // A random polynomial of degree ≤ k; its exact scaled derivatives.
                    let alphas = multi_index::up_to(d, k);
                    let coef: Vec<f64> = alphas.iter().map(|_| rng.uniform() * 2.0 - 1.0).collect();
                    let f: Vec<f64> = nb
                        .offset
                        .iter()
                        .map(|o| {
                            alphas
                                .iter()
                                .zip(&coef)
                                .map(|(a, c)| c * a.monomial(o) / a.factorial())
                                .sum()
                        })
                        .collect();
                    let fmax = f.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                    let Some(qr) = least_squares::fit(&nb, k, support, &f) else {
                        continue;
                    };
                    for backend in [Backend::Auto, Backend::Reference] {
                        let mut spec = SystemSpec::new(kernel.clone(), k);
                        // The default rcond threshold: what ksph calls ok.
                        spec.backend = backend;
                        spec.amplification = true;
                        spec.lambda_max = f64::INFINITY;
                        let mut plain = vec![0.0; m];
                        let o = system::solve(&nb, &spec, &[&f], &mut Workspace::default(), &mut plain);
                        if !o.status.is_ok() {
                            continue;
                        }
                        spec.refine = Refinement::Data;
                        let mut refined = vec![0.0; m];
                        let o = system::solve(&nb, &spec, &[&f], &mut Workspace::default(), &mut refined);
                        assert!(o.status.is_ok());
                        let lambda = o.lambda.expect("amplification was asked for");
                        let t_max = nb
                            .offset
                            .iter()
                            .map(|o| {
                                alphas
                                    .iter()
                                    .zip(&coef)
                                    .map(|(a, c)| (c * a.monomial(o) / a.factorial()).abs())
                                    .sum::<f64>()
                            })
                            .fold(0.0, f64::max);
                        let floor = (m + 2) as f64 * EPS * lambda * t_max;
                        // Value and gradient (degrees 0 and 1; h = 1, so no unscaling).
                        for (i, a) in alphas.iter().enumerate().filter(|(_, a)| a.degree() <= 1) {
                            let e_qr = (qr[i] - coef[i]).abs();
                            let e_ref = (refined[i] - coef[i]).abs();
                            let e_plain = (plain[i] - coef[i]).abs();
                            let what = format!(
                                "d={d} k={k} {kind} n={n} {backend:?} {a}: refined {e_ref:e}, QR {e_qr:e}, unrefined {e_plain:e}, rcond {:?}",
                                o.rcond
                            );
                            worst_refined = worst_refined.max((e_ref - e_qr) / (EPS * fmax));
                            worst_plain = worst_plain.max((e_plain - e_qr) / (EPS * fmax));
                            assert!(e_ref <= e_qr + floor, "{what}, Λ̂ {lambda}");
                            assert!(e_ref <= e_plain.max(e_qr + floor), "{what}, Λ̂ {lambda}");
                        }
                        cases += 1;
                    }
                }
            }
        }
    }
    eprintln!(
        "{cases} cases: error above QR's at most {worst_refined:.1} ε max|f| refined, {worst_plain:.1} ε max|f| unrefined"
    );
    assert!(cases > 300, "{cases} cases");
}

/// A threshold that is not positive, and an adaptive support that cannot grow, are refused.
#[test]
fn bad_thresholds_are_refused() {
    let particles = ParticleSet::new(1, &[0.0, 1.0, 2.0, 3.0]).unwrap();
    for bad in [0.0, -1.0, f64::NAN] {
        let config = Config::new(KernelKind::Gaussian, 1, Smoothing::Fixed(1.0)).lambda_max(bad);
        assert!(
            matches!(
                Approximator::new(&particles, config),
                Err(Error::BadLambdaThreshold { .. })
            ),
            "{bad}"
        );
    }
    for (growth, max_factor) in [
        (1.0, 2.0),
        (0.5, 2.0),
        (1.5, 1.2),
        (f64::NAN, 2.0),
        (1.5, f64::INFINITY),
    ] {
        let config = Config::new(KernelKind::Gaussian, 1, Smoothing::Fixed(1.0))
            .support(Support::Adaptive { growth, max_factor });
        assert!(
            matches!(
                Approximator::new(&particles, config),
                Err(Error::BadSupportGrowth { .. })
            ),
            "{growth} {max_factor}"
        );
    }
}
