//! Vector fields (issue 12, docs/method.md §11): the divergence, curl, gradient tensor and strain
//! rate of a `Vector` are sums of its components' first derivatives, computed exactly so; they
//! reproduce polynomial vector fields to the library's bound, and match the closed forms of smooth
//! periodic flows (tests/common/flows.rs: the Taylor–Green vortex in 2-D, the ABC flow with
//! `∇ × u = u` and a Taylor–Green field in 3-D), each column read by its documented name, within
//! the truncation bound; an overflowing sum makes the target `non_finite`.
//!
//! Tolerances:
//!
//! - **Polynomials**: each component derivative is within docs/method.md §3's
//!   `C ε κ₁(Â) S / H^{|α|}` (`C = n + 4M`, `κ₁` of the target's system in the tests' own
//!   computation), with `S = max_j Σ_β |c_β x_j^β|` over the neighbours instead of `max_j |f_j|`:
//!   the test evaluates the polynomial in global coordinates, whose rounding is relative to the
//!   sum of the absolute terms. A vector column `Σ_t c_t D^{α_t} u_{i_t}` is within
//!   `Σ_t |c_t| (bound_t + e_t) + ε Σ_t |c_t v_t|`: the terms' bounds, the rounding `e_t` of the
//!   test's exact derivative (`(k + M) ε` of its absolute terms), and the one rounding of the sum.
//! - **Smooth fields**: the stencil form (docs/method.md §5, §10) gives the truncation error
//!   exactly as `Σ_j φ_{αj} ρ_j`, with the Taylor remainder
//!   `|ρ_j| ≤ ‖o_j‖₁^{k+1}/(k+1)! · max_{|β|=k+1} sup |D^β u|` (here `(2π)^{k+1}`); the computed
//!   weights are used for `φ`. Added to it: the rounding of the stencils, the agreement bound
//!   `2 (n + 4M) ε κ₁ (max|f| + ‖ĉ‖∞)/H^{|α|}`, and the data's own rounding, `Λ_α · 2ε max|f|`.

use crate::common::*;
use ksph::kernel::{Kernel, KernelKind};
use ksph::multi_index::{self, MultiIndex};
use ksph::neighbourhood::Neighbourhood;
use ksph::scene::{Layout, SplitMix64, layout};
use ksph::{
    Approximator, Config, Error, Evaluation, Fallback, ParticleSet, PeriodicBox, Request, Smoothing, Status, Vector,
    VectorColumn,
};

const ALL: &str = "divergence,curl,gradient-tensor,strain-rate";

fn flat(pts: &[[f64; 3]], dim: usize) -> Vec<f64> {
    pts.iter().flat_map(|p| p[..dim].to_vec()).collect()
}

fn e(i: usize) -> MultiIndex {
    let mut a = [0u8; 3];
    a[i] = 1;
    MultiIndex(a)
}

/// The exact value of a vector column from the components' exact first derivatives
/// (`grad[i][j] = ∂u_i/∂x_j`), summed as the library sums it.
fn exact(column: VectorColumn, dim: usize, grad: &[[f64; 3]; 3]) -> f64 {
    let terms = column.terms(dim);
    let mut s = 0.0;
    for (n, &(c, alpha, coefficient)) in terms.iter().enumerate() {
        let j = (0..3).find(|&j| alpha.0[j] == 1).unwrap();
        let v = coefficient * grad[c][j];
        s = if n == 0 { v } else { s + v };
    }
    s
}

#[test]
fn vector_columns_are_the_sums_of_the_component_derivatives() {
    for seed in replay::seeds("vector_columns_are_the_sums") {
        vector_columns_are_the_sums(&seed);
    }
}

/// The fields are random (fresh seeds, tests/common/replay.rs).
fn vector_columns_are_the_sums(seed: &replay::Seed) {
    for dim in [2, 3] {
        let (pts, dx) = layout(Layout::Jittered, dim, 600, 1);
        let coords = flat(&pts, dim);
        let set = ParticleSet::new(dim, &coords)
            .unwrap()
            .with_volumes(vec![dx.powi(dim as i32); pts.len()])
            .unwrap();
        // Fields: a scalar, then the components in a scrambled order.
        let mut rng = SplitMix64::new(seed.value ^ dim as u64);
        let fields: Vec<Vec<f64>> = (0..=dim)
            .map(|_| {
                let (a, b, c) = (rng.normal(), rng.normal(), rng.normal());
                pts.iter()
                    .map(|p| (a * p[0] + b * p[1] * p[1] + c * p[2]).sin())
                    .collect()
            })
            .collect();
        let field_refs: Vec<&[f64]> = fields.iter().map(Vec::as_slice).collect();
        let components: Vec<usize> = (1..=dim).rev().collect();
        let vel = Vector::new("vel", &components);
        let request: Request = ALL.parse().unwrap();
        let kind = KernelKind::WendlandC4;
        let smoothing = Smoothing::Fixed(1.6 * dx);
        let config = request
            .config_with_vectors(kind, Some(2), smoothing, dim, vec![vel.clone()])
            .unwrap();
        assert_eq!(config.columns, Some(vec![]), "no per-field column was asked for");
        let part = Approximator::new(&set, config).unwrap();
        let full = Approximator::new(&set, Config::new(kind, 2, smoothing)).unwrap();
        let (pe, fe) = (
            part.evaluate(&coords, &field_refs).unwrap(),
            full.evaluate(&coords, &field_refs).unwrap(),
        );
        let columns = request.vector_columns(dim).unwrap();
        let names: Vec<String> = columns.iter().map(|c| c.name("vel", dim)).collect();
        let want: Vec<&str> = if dim == 2 {
            vec![
                "vel_divergence",
                "vel_curl",
                "vel_grad_xx",
                "vel_grad_xy",
                "vel_grad_yx",
                "vel_grad_yy",
                "vel_strain_xx",
                "vel_strain_xy",
                "vel_strain_yy",
            ]
        } else {
            vec![
                "vel_divergence",
                "vel_curl_x",
                "vel_curl_y",
                "vel_curl_z",
                "vel_grad_xx",
                "vel_grad_xy",
                "vel_grad_xz",
                "vel_grad_yx",
                "vel_grad_yy",
                "vel_grad_yz",
                "vel_grad_zx",
                "vel_grad_zy",
                "vel_grad_zz",
                "vel_strain_xx",
                "vel_strain_xy",
                "vel_strain_xz",
                "vel_strain_yy",
                "vel_strain_yz",
                "vel_strain_zz",
            ]
        };
        assert_eq!(names, want);
        let mut ok = 0;
        for t in 0..pe.len() {
            assert_eq!(pe.status(t), fe.status(t), "{seed}");
            if !fe.status(t).is_ok() {
                assert!(columns.iter().all(|c| c.value(&pe, dim, t, &vel).is_none()), "{seed}");
                continue;
            }
            ok += 1;
            let g = |i: usize, j: usize| fe.derivative(t, components[i], e(j)).unwrap();
            let grad: [[f64; 3]; 3] =
                std::array::from_fn(|i| std::array::from_fn(|j| if i < dim && j < dim { g(i, j) } else { 0.0 }));
            for &c in &columns {
                let v = c.value(&pe, dim, t, &vel).unwrap();
                assert_eq!(
                    v.to_bits(),
                    exact(c, dim, &grad).to_bits(),
                    "{dim}-D {c:?} target {t}, {seed}"
                );
            }
            // The 2-D curl is v_x − u_y, the divergence u_x + v_y (+ w_z).
            if dim == 2 {
                let curl = VectorColumn::Curl(2).value(&pe, 2, t, &vel).unwrap();
                assert_eq!(curl, g(1, 0) - g(0, 1), "{seed}");
            }
            let div = VectorColumn::Divergence.value(&pe, dim, t, &vel).unwrap();
            let mut want = g(0, 0);
            for i in 1..dim {
                want += g(i, i);
            }
            assert_eq!(div, want, "{seed}");
        }
        assert!(ok > pe.len() / 2, "{dim}-D: only {ok} ok, {seed}");
    }
}

/// `p(x) = Σ_β c_β x^β` in global coordinates.
struct Poly {
    terms: Vec<(MultiIndex, f64)>,
}

impl Poly {
    fn random(dim: usize, k: u32, rng: &mut SplitMix64) -> Poly {
        Poly {
            terms: multi_index::up_to(dim, k)
                .into_iter()
                .map(|b| (b, 2.0 * rng.uniform() - 1.0))
                .collect(),
        }
    }

    fn value(&self, x: &[f64; 3]) -> f64 {
        self.terms.iter().map(|&(b, c)| c * b.monomial(x)).sum()
    }

    /// `Σ_β |c_β x^β|`, the scale of the rounding of [`Poly::value`].
    fn abs_sum(&self, x: &[f64; 3]) -> f64 {
        self.terms.iter().map(|&(b, c)| (c * b.monomial(x)).abs()).sum()
    }

    /// `∂p/∂x_i` and the sum of its absolute terms.
    fn first(&self, i: usize, x: &[f64; 3]) -> (f64, f64) {
        let (mut v, mut a) = (0.0, 0.0);
        for &(b, c) in &self.terms {
            if b.0[i] > 0 {
                let mut lower = b;
                lower.0[i] -= 1;
                let t = c * b.0[i] as f64 * lower.monomial(x);
                v += t;
                a += t.abs();
            }
        }
        (v, a)
    }
}

#[test]
fn polynomial_vector_fields_are_reproduced_to_the_bound() {
    for seed in replay::seeds("polynomial_vector_fields") {
        polynomial_vector_fields(&seed);
    }
}

/// The polynomials and the targets between the particles are random (fresh seeds).
fn polynomial_vector_fields(seed: &replay::Seed) {
    let mut worst = 0.0f64;
    for (dim, k, layout_kind) in [
        (2, 1, Layout::Halton),
        (2, 2, Layout::Random),
        (2, 3, Layout::Jittered),
        (3, 1, Layout::Random),
        (3, 2, Layout::Halton),
    ] {
        let (pts, dx) = layout(layout_kind, dim, if dim == 2 { 500 } else { 900 }, 5);
        let coords = flat(&pts, dim);
        let set = ParticleSet::new(dim, &coords)
            .unwrap()
            .with_volumes(vec![dx.powi(dim as i32); pts.len()])
            .unwrap();
        let mut rng = SplitMix64::new(seed.value ^ (11 + k as u64));
        let polys: Vec<Poly> = (0..dim).map(|_| Poly::random(dim, k, &mut rng)).collect();
        let fields: Vec<Vec<f64>> = polys.iter().map(|p| pts.iter().map(|x| p.value(x)).collect()).collect();
        let refs: Vec<&[f64]> = fields.iter().map(Vec::as_slice).collect();
        let u = Vector::new("u", &(0..dim).collect::<Vec<_>>());
        let request: Request = ALL.parse().unwrap();
        let kind = KernelKind::WendlandC6;
        let config = request
            .config_with_vectors(
                kind,
                Some(k),
                Smoothing::Adaptive {
                    neighbours: 3 * unknowns(dim, k) + 6,
                },
                dim,
                vec![u.clone()],
            )
            .unwrap()
            .rcond_min(0.0);
        let approx = Approximator::new(&set, config).unwrap();
        // Targets at the particles and between them.
        let mut targets = coords.clone();
        targets.extend((0..200 * dim).map(|_| rng.uniform()));
        let eval = approx.evaluate(&targets, &refs).unwrap();
        let kernel = Kernel::new(kind, dim, k).unwrap();
        let m = unknowns(dim, k);
        let mut nb = Neighbourhood::default();
        let mut checked = 0;
        for (t, x) in targets.chunks(dim).enumerate() {
            if !eval.status(t).is_ok() {
                continue;
            }
            let mut p = [0.0; 3];
            p[..dim].copy_from_slice(x);
            approx.neighbourhood(&p, &mut nb);
            let kappa = condition(&nb, &kernel, k);
            // Numerically singular systems (or a non-finite κ) are no test of the bound.
            if kappa.is_nan() || kappa >= 1e13 {
                continue;
            }
            let c = c_reproduction(nb.len(), m);
            let mut grad = [[0.0; 3]; 3];
            let mut bound = [[0.0; 3]; 3];
            for (i, poly) in polys.iter().enumerate() {
                let s = nb
                    .index
                    .iter()
                    .map(|&j| poly.abs_sum(&pts[j as usize]))
                    .fold(0.0, f64::max);
                for j in 0..dim {
                    let (v, a) = poly.first(j, &p);
                    grad[i][j] = v;
                    bound[i][j] = c * EPS * kappa * s / nb.scale + (k as usize + m) as f64 * EPS * a;
                }
            }
            for column in request.vector_columns(dim).unwrap() {
                let got = column.value(&eval, dim, t, &u).unwrap();
                let want = exact(column, dim, &grad);
                let mut tol = 0.0;
                let mut sum = 0.0;
                for (ci, alpha, coefficient) in column.terms(dim) {
                    let j = (0..3).find(|&j| alpha.0[j] == 1).unwrap();
                    tol += coefficient.abs() * bound[ci][j];
                    sum += (coefficient * eval.derivative(t, ci, alpha).unwrap()).abs();
                }
                tol += EPS * sum;
                let err = (got - want).abs();
                assert!(
                    err <= tol,
                    "{dim}-D k={k} {column:?} target {t}: {got:e} against {want:e} ({err:e} > {tol:e}), {seed}"
                );
                worst = worst.max(err / tol);
            }
            checked += 1;
        }
        assert!(
            checked > targets.len() / dim / 2,
            "{dim}-D k={k}: only {checked} checked, {seed}"
        );
    }
    eprintln!("polynomial vector fields: worst error/bound {worst:.2e}");
}

/// Every vector column against the closed forms of tests/common/flows.rs, read by its documented
/// name (`u_grad_ab = ∂u_a/∂b`, …), not through `VectorColumn::terms`: the 2-D Taylor–Green vortex
/// in the unit box at orders 2 and 3, the ABC flow (`∇ × u = u`) and a 3-D Taylor–Green field in
/// `[0, 2π)³` at order 2, Halton points, periodic. The tolerance is the truncation bound of the
/// module's header for each component derivative, combined by the column's documented terms.
#[test]
fn smooth_periodic_flows_are_within_the_truncation_bound() {
    for (flow, k, n) in [
        (flows::taylor_green_2d(), 2, 900),
        (flows::taylor_green_2d(), 3, 900),
        (flows::abc(), 2, 1500),
        (flows::taylor_green_3d(), 2, 1500),
    ] {
        let dim = flow.dim;
        let (unit, unit_dx) = layout(Layout::Halton, dim, n, 0);
        let (pts, dx) = flow.scaled(&unit, unit_dx);
        let coords = flat(&pts, dim);
        let set = ParticleSet::new(dim, &coords)
            .unwrap()
            .with_volumes(vec![dx.powi(dim as i32); pts.len()])
            .unwrap()
            .with_periodic_box(PeriodicBox::new(&vec![0.0; dim], &vec![flow.side; dim]).unwrap())
            .unwrap();
        let values: Vec<[f64; 3]> = pts.iter().map(flow.components).collect();
        let fields: Vec<Vec<f64>> = (0..dim).map(|i| values.iter().map(|v| v[i]).collect()).collect();
        let refs: Vec<&[f64]> = fields.iter().map(Vec::as_slice).collect();
        let u = Vector::new("u", &(0..dim).collect::<Vec<_>>());
        let request: Request = ALL.parse().unwrap();
        let kind = KernelKind::WendlandC6;
        let h = 2.0 * dx;
        // Every first derivative is kept, so the stencils' rows are x, y (, z).
        let config = request
            .config_with_vectors(kind, Some(k), Smoothing::Fixed(h), dim, vec![u.clone()])
            .unwrap();
        let approx = Approximator::new(&set, config).unwrap();
        let stencils = approx.stencils_at_particles().unwrap();
        assert_eq!(stencils.derivatives(), (0..dim).map(e).collect::<Vec<_>>());
        let eval: Evaluation = stencils.apply(&refs).unwrap();
        let direct = approx.evaluate_at_particles(&refs).unwrap();
        let kernel = Kernel::new(kind, dim, k).unwrap();
        let m = unknowns(dim, k);
        let factorial: f64 = (1..=k + 1).map(f64::from).product();
        let remainder = (flow.sup)(k) / factorial;
        let columns = request.vector_columns(dim).unwrap();
        let names: Vec<String> = columns
            .iter()
            .map(|c| c.name("u", dim)["u_".len()..].to_string())
            .collect();
        let mut nb = Neighbourhood::default();
        let (mut worst_face, mut worst_inside) = (0.0f64, 0.0f64);
        for (t, x) in pts.iter().enumerate() {
            assert_eq!(direct.status(t), Status::Ok, "{} target {t}", flow.name);
            let (nbrs, w) = stencils.weights(t).expect("ok");
            approx.neighbourhood(x, &mut nb);
            assert_eq!(nb.len(), nbrs.len());
            let kappa = condition(&nb, &kernel, k);
            // The neighbours' ‖o_j‖₁^{k+1}, in the stencil's neighbour order.
            let mut order: Vec<usize> = (0..nb.len()).collect();
            order.sort_by_key(|&i| nb.index[i]);
            let mut l1 = vec![0.0; nbrs.len()];
            for (s, &j) in nbrs.iter().enumerate() {
                let i = order[order.binary_search_by_key(&j, |&i| nb.index[i]).unwrap()];
                l1[s] = nb.offset[i][..dim]
                    .iter()
                    .map(|v| v.abs())
                    .sum::<f64>()
                    .powi(k as i32 + 1);
            }
            // Per component i and axis j: the bound on |computed ∂u_i/∂x_j − exact|.
            let mut bound = [[0.0; 3]; 3];
            for i in 0..dim {
                let fmax = nbrs.iter().map(|&j| fields[i][j as usize].abs()).fold(0.0, f64::max);
                let c: Vec<f64> = (0..dim).map(|j| direct.derivative(t, i, e(j)).unwrap() * h).collect();
                let cmax = c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                for j in 0..dim {
                    let row = &w[j * nbrs.len()..(j + 1) * nbrs.len()];
                    let truncation: f64 = row.iter().zip(&l1).map(|(p, l)| p.abs() * l).sum::<f64>() * remainder;
                    let lambda: f64 = row.iter().map(|p| p.abs()).sum();
                    let rounding =
                        2.0 * c_reproduction(nb.len(), m) * EPS * kappa * (fmax + cmax) / h + lambda * 2.0 * EPS * fmax;
                    bound[i][j] = truncation + rounding;
                }
            }
            let grad = (flow.gradient)(x);
            let face = (0..dim).any(|a| x[a].min(flow.side - x[a]) < kind.support_radius() * h);
            for (column, name) in columns.iter().zip(&names) {
                let got = column.value(&eval, dim, t, &u).unwrap();
                let want = flow.closed_form(name, x);
                // The documented terms' bounds, the rounding of the column's sum and of the
                // closed form (a few roundings of products of sines and cosines of its terms).
                let terms = flows::meaning(name, dim);
                let tol: f64 = terms.iter().map(|&(i, j, c)| c.abs() * bound[i][j]).sum::<f64>()
                    + EPS * got.abs()
                    + 8.0 * EPS * terms.iter().map(|&(i, j, c)| (c * grad[i][j]).abs()).sum::<f64>();
                let err = (got - want).abs();
                assert!(
                    err <= tol,
                    "{} k={k} u_{name} at {:?}: {got:e} against the closed form {want:e} ({err:e} > {tol:e})",
                    flow.name,
                    &x[..dim]
                );
                let r = err / tol;
                if face {
                    worst_face = worst_face.max(r);
                } else {
                    worst_inside = worst_inside.max(r);
                }
            }
        }
        eprintln!(
            "{} k={k}: worst error/bound {worst_face:.2e} within R h of a face, {worst_inside:.2e} inside",
            flow.name
        );
    }
}

#[test]
fn an_overflowing_divergence_makes_the_target_non_finite() {
    // u = A x, v = A y: u_x = v_y = A, finite, their sum 2A not; the curl v_x − u_y is 0.
    const A: f64 = 0.9e308;
    let n = 9;
    let dx = 1.0 / (n - 1) as f64;
    let coords: Vec<f64> = (0..n * n)
        .flat_map(|i| [(i % n) as f64 * dx, (i / n) as f64 * dx])
        .collect();
    let set = ParticleSet::new(2, &coords)
        .unwrap()
        .with_volumes(vec![dx * dx; n * n])
        .unwrap();
    let u: Vec<f64> = coords.chunks(2).map(|p| A * p[0]).collect();
    let v: Vec<f64> = coords.chunks(2).map(|p| A * p[1]).collect();
    let vel = Vector::new("vel", &[0, 1]);
    let kind = KernelKind::WendlandC4;
    for (smoothing, fallback) in [
        (Smoothing::Fixed(1.6 * dx), Fallback::None),
        (Smoothing::Adaptive { neighbours: 12 }, Fallback::None),
        (Smoothing::Fixed(1.6 * dx), Fallback::LowerOrder),
    ] {
        let run = |list: &str| {
            let r: Request = list.parse().unwrap();
            let config = r
                .config_with_vectors(kind, None, smoothing, 2, vec![vel.clone()])
                .unwrap()
                .fallback(fallback);
            Approximator::new(&set, config)
                .unwrap()
                .evaluate(&coords, &[&u, &v])
                .unwrap()
        };
        let (div, rest) = (run("divergence"), run("curl,gradient-tensor,strain-rate"));
        for t in 0..div.len() {
            assert_eq!(rest.status(t), Status::Ok, "target {t}: nothing overflows");
            let (ux, vy) = (
                rest.derivative(t, 0, e(0)).unwrap(),
                rest.derivative(t, 1, e(1)).unwrap(),
            );
            assert!(ux.is_finite() && vy.is_finite() && (ux + vy).is_infinite());
            assert_eq!(
                div.status(t),
                Status::NonFinite,
                "target {t} {smoothing:?} {fallback:?}"
            );
            assert_eq!(div.rcond(t), rest.rcond(t), "the overflow came after the solve");
            assert_eq!(VectorColumn::Divergence.value(&div, 2, t, &vel), None);
            assert_eq!(div.row(t, 0), None);
            // The strain rate halves before it adds: (u_y + v_x)/2 never overflows.
            assert!(
                VectorColumn::StrainRate(0, 1)
                    .value(&rest, 2, t, &vel)
                    .unwrap()
                    .is_finite()
            );
        }
    }
}

#[test]
fn bad_vectors_are_refused_by_name() {
    let (pts, dx) = layout(Layout::Halton, 2, 100, 0);
    let coords = flat(&pts, 2);
    let set = ParticleSet::new(2, &coords).unwrap();
    let f = vec![1.0; pts.len()];
    let kind = KernelKind::WendlandC4;
    let smoothing = Smoothing::Fixed(2.0 * dx);
    let new = |vectors: Vec<Vector>, columns: Vec<VectorColumn>| {
        Approximator::new(&set, Config::new(kind, 1, smoothing).vectors(vectors, columns))
    };
    let msg = |r: Result<Approximator<'_>, Error>| r.err().expect("refused").to_string();
    assert!(
        msg(new(vec![Vector::new("u", &[0])], vec![]))
            .contains("vector u: it has 1 component, but a vector in 2-D has 2")
    );
    assert!(msg(new(vec![Vector::new("u", &[1, 1])], vec![])).contains("field 1 is its component along x and along y"));
    assert_eq!(
        new(vec![], vec![VectorColumn::Divergence]).err(),
        Some(Error::NeedsVector {
            name: "divergence".into()
        })
    );
    assert!(matches!(
        new(vec![Vector::new("u", &[0, 1])], vec![VectorColumn::Curl(0)]).err(),
        Some(Error::BadDerivative { .. })
    ));
    // A component beyond the fields given: at evaluation, naming the vector and the axis.
    let approx = new(vec![Vector::new("u", &[0, 5])], vec![VectorColumn::Divergence]).unwrap();
    let e = approx.evaluate(&coords, &[&f, &f]).unwrap_err();
    assert!(
        e.to_string()
            .contains("vector u: its component along y is field 5, but 2 fields were given"),
        "{e}"
    );
    // A vector read from an evaluation of fewer fields has no numbers.
    let ok = new(vec![Vector::new("u", &[0, 1])], vec![VectorColumn::Divergence]).unwrap();
    let eval = ok.evaluate(&coords, &[&f, &f]).unwrap();
    let t = (0..eval.len()).find(|&t| eval.status(t).is_ok()).unwrap();
    assert!(
        VectorColumn::Divergence
            .value(&eval, 2, t, &Vector::new("u", &[0, 1]))
            .is_some()
    );
    assert_eq!(
        VectorColumn::Divergence.value(&eval, 2, t, &Vector::new("u", &[0, 2])),
        None
    );
    // The terms must be kept.
    let x = MultiIndex::from_letters("x", 2).unwrap();
    let e = Approximator::new(
        &set,
        Config::new(kind, 1, smoothing)
            .derivatives(vec![x])
            .vectors(vec![Vector::new("vel", &[0, 1])], vec![VectorColumn::Divergence]),
    )
    .err()
    .unwrap();
    assert!(e.to_string().contains("y (column vel_divergence needs it"), "{e}");
    // Requests: a vector operator without a vector, the curl in 1-D.
    let r: Request = "gradient,divergence".parse().unwrap();
    assert_eq!(
        r.config(kind, None, smoothing, 2).err(),
        Some(Error::NeedsVector {
            name: "divergence".into()
        })
    );
    let curl: Request = "vorticity".parse().unwrap();
    assert_eq!(curl.vector_columns(1), Err(Error::CurlDimension { dim: 1 }));
    assert_eq!(curl.vector_columns(2).unwrap(), vec![VectorColumn::Curl(2)]);
    assert_eq!(curl.order(), 1);
    for bad in ["div", "curl_x", "grad"] {
        assert!(bad.parse::<Request>().is_err(), "{bad}");
    }
}
