//! The reference path: any `(d, k)`, run-time multi-indices and derivative tables, an nalgebra
//! LU solve. It is written for clarity, straight from docs/method.md §3–§5, and is the oracle the
//! generated code is tested against.

use crate::kernel::{self, Kernel, derivatives};
use crate::multi_index::{self, MultiIndex};
use crate::search::neighbourhood::Neighbourhood;
use crate::solve::conditioning::{DATA_STEPS, FieldScale, finite_or_fail, rescale, unscale, worst};
use crate::solve::refine::{self, Refinement};
use crate::solve::spec::{Method, Outcome, SystemSpec};
use crate::status::Status;
use nalgebra::{DMatrix, DVector};

/// The scaled system of one target: `Â` (`M × M`) and the kernel-derivative rows `W` (`M × n`),
/// `W_{r j} = ΔΩ_j H^{|r|} (D^r K)(x_j − x; h_j)`, `Â_{r α} = Σ_j W_{r j} y_j^α / α!`.
/// Also returns how many neighbours are inside their kernel's support.
pub fn assemble(nb: &Neighbourhood, kernel: &Kernel, order: u32) -> (DMatrix<f64>, DMatrix<f64>, usize) {
    let dim = nb.dim;
    let alphas = multi_index::up_to(dim, order);
    let table = derivatives::table(dim, order);
    let m = alphas.len();
    let n = nb.len();
    let mut a = DMatrix::zeros(m, m);
    let mut w = DMatrix::zeros(m, n);
    let mut f = vec![0.0; order as usize + 1];
    let mut inside = 0;
    for j in 0..n {
        let h = nb.scale;
        let hj = nb.h[j];
        let y = nb.offset[j].map(|v| v / h);
        let q = kernel::norm(&nb.offset[j], dim) / hj;
        if q < kernel.support_radius() {
            inside += 1;
        }
        kernel.radial(q, &mut f);
        // H^{|r|} D^r K(x_j − x; h_j) = σ h_j^{-d} Σ_m (H/h_j)^{2m} P_{r,m}(y) F_m(q)
        // (P_{r,m} is homogeneous of degree 2m − |r|).
        let t2 = (h / hj).powi(2);
        let g: Vec<f64> = (0..f.len()).map(|mm| f[mm] * t2.powi(mm as i32)).collect();
        let base = kernel.normalisation() * nb.volume[j] / hj.powi(dim as i32);
        for (r, entry) in table.iter().enumerate() {
            w[(r, j)] = base * entry.eval(&y, &g);
        }
        for (c, alpha) in alphas.iter().enumerate() {
            let mono = alpha.monomial(&y) / alpha.factorial();
            for r in 0..m {
                a[(r, c)] += w[(r, j)] * mono;
            }
        }
    }
    (a, w, inside)
}

/// `1/κ₁(A)` from an explicit inverse, or 0 when `A` is singular.
pub fn reciprocal_condition(a: &DMatrix<f64>) -> f64 {
    let norm1 = |m: &DMatrix<f64>| m.column_iter().map(|c| c.abs().sum()).fold(0.0, f64::max);
    match a.clone().lu().try_inverse() {
        Some(inv) if inv.iter().all(|v| v.is_finite()) => {
            let r = 1.0 / (norm1(a) * norm1(&inv));
            if r.is_finite() { r } else { 0.0 }
        }
        _ => 0.0,
    }
}

/// `|α|` of every unknown, docs/method.md §6 order.
pub(crate) fn degrees(dim: usize, order: u32) -> Vec<u32> {
    multi_index::up_to(dim, order)
        .iter()
        .map(|a: &MultiIndex| a.degree())
        .collect()
}

fn field_vector(nb: &Neighbourhood, field: &[f64]) -> (DVector<f64>, FieldScale) {
    let max = nb.index.iter().map(|&j| field[j as usize].abs()).fold(0.0, f64::max);
    let scale = FieldScale::for_max(max);
    (
        DVector::from_iterator(nb.len(), nb.index.iter().map(|&j| field[j as usize] * scale.down)),
        scale,
    )
}

/// `Λ̂ = max_α Σ_j |Φ̂_{αj}|` over the kept rows of the scaled weights `Φ̂ = Â⁻¹ W`
/// (docs/method.md §10), summed in neighbour order.
fn amplification(phi: &DMatrix<f64>, rows: &[usize]) -> f64 {
    worst(rows.iter().map(|&r| phi.row(r).iter().map(|v| v.abs()).sum()))
}

/// `Λ̂_α` of each kept row of the scaled system (`rows` order), or NaN where `Â` has no inverse.
fn amplification_rows(a: &DMatrix<f64>, w: &DMatrix<f64>, rows: &[usize]) -> Vec<f64> {
    match a.clone().lu().try_inverse() {
        Some(inv) => {
            let phi = inv * w;
            rows.iter().map(|&r| phi.row(r).iter().map(|v| v.abs()).sum()).collect()
        }
        None => vec![f64::NAN; rows.len()],
    }
}

/// The fit at the data of one field (docs/method.md §12), as on the generated path
/// (`post::fit`): over the neighbours with some nonzero kernel-derivative row, the
/// `|W_{0j}|`-weighted sums of squared residuals of the order-`k` solution `c` and of the
/// order-`(k−1)` one `low`, the total weight, `max_j |r_j|` and `max_j |f_j|`.
fn fit(w: &DMatrix<f64>, v: &DMatrix<f64>, fv: &DVector<f64>, c: &DVector<f64>, low: Option<&DVector<f64>>) -> [f64; 6] {
    let (mut high, mut lo, mut weight, mut max_high, mut max_f, mut n) = (0.0, 0.0, 0.0, 0.0f64, 0.0f64, 0.0);
    for j in 0..w.ncols() {
        if w.column(j).iter().all(|&x| x == 0.0) {
            continue;
        }
        let g = w[(0, j)].abs();
        let rh = fv[j] - (0..c.len()).map(|i| v[(j, i)] * c[i]).sum::<f64>();
        let rl = low.map_or(0.0, |l| fv[j] - (0..l.len()).map(|i| v[(j, i)] * l[i]).sum::<f64>());
        high += g * rh * rh;
        lo += g * rl * rl;
        weight += g;
        max_high = max_high.max(rh.abs());
        max_f = max_f.max(fv[j].abs());
        n += 1.0;
    }
    [high, lo, weight, max_high, max_f, n]
}

/// `y^α/α!` of every neighbour and unknown: the `n × M` matrix `V` of docs/method.md §3.
fn vandermonde(nb: &Neighbourhood, order: u32) -> DMatrix<f64> {
    let alphas = multi_index::up_to(nb.dim, order);
    DMatrix::from_fn(nb.len(), alphas.len(), |j, c| {
        let y = nb.offset[j].map(|v| v / nb.scale);
        alphas[c].monomial(&y) / alphas[c].factorial()
    })
}

/// Checks the system: enough neighbours, finite, well enough conditioned; `Ok(rcond)`. Shared
/// with the fast-Gauss backend (`fast_gauss::solve`).
pub(crate) fn check(spec: &SystemSpec, a: &DMatrix<f64>, inside: usize) -> Result<f64, Outcome> {
    if inside < a.nrows() {
        return Err(Outcome::failed(Status::TooFewNeighbours, 0.0));
    }
    if a.iter().any(|v| !v.is_finite()) {
        return Err(Outcome::failed(Status::NonFinite, 0.0));
    }
    let rcond = reciprocal_condition(a);
    if rcond.is_nan() || rcond < spec.rcond_min || rcond == 0.0 {
        return Err(Outcome::failed(Status::IllConditioned, rcond));
    }
    Ok(rcond)
}

/// One target's derivatives (and, unless `est` is empty, the error estimate laid out like
/// them, NaN where there is none; docs/method.md §12).
pub(crate) fn solve(nb: &Neighbourhood, spec: &SystemSpec, fields: &[&[f64]], out: &mut [f64], est: &mut [f64]) -> Outcome {
    est.fill(f64::NAN);
    let (a, w, inside) = assemble(nb, &spec.kernel, spec.order);
    let deg = degrees(nb.dim, spec.order);
    let nrows = spec.rows.len();
    if spec.method == Method::PlainSph {
        if inside == 0 {
            return Outcome::failed(Status::TooFewNeighbours, 0.0);
        }
        for (f, field) in fields.iter().enumerate() {
            let (fv, scale) = field_vector(nb, field);
            let b = &w * fv;
            for (i, &r) in spec.rows.iter().enumerate() {
                let sign = if deg[r].is_multiple_of(2) { 1.0 } else { -1.0 };
                out[f * nrows + i] = sign * rescale(b[r], scale.up, nb.scale, deg[r]);
            }
        }
        let lambda = spec.amplification.then(|| amplification(&w, &spec.rows));
        return finite_or_fail(out, None).with_lambda(lambda);
    }
    let rcond = match check(spec, &a, inside) {
        Ok(r) => r,
        Err(o) => return o,
    };
    let lambda_rows = spec.amplification.then(|| amplification_rows(&a, &w, &spec.rows));
    let lambda = lambda_rows.as_ref().map(|l| worst(l.iter().copied()));
    if let Some(l) = lambda
        && (l.is_nan() || l > spec.lambda_max)
    {
        return Outcome {
            status: Status::UnstableStencil,
            rcond: Some(rcond),
            lambda,
            fit_ratio: None,
        };
    }
    let m = a.nrows();
    let lu = a.clone().lu();
    let v = vandermonde(nb, spec.order);
    // The order-(k−1) system: the leading block of Â (the multi-indices are sorted by degree).
    let m1 = deg.iter().filter(|&&d| d < spec.order).count();
    let lower = (m1 > 0).then(|| a.view((0, 0), (m1, m1)).into_owned().lu());
    let mut fit_ratio: Option<f64> = None;
    for (f, field) in fields.iter().enumerate() {
        let (fv, scale) = field_vector(nb, field);
        let b = &w * &fv;
        let Some(mut c) = lu.solve(&b) else {
            return Outcome::failed(Status::IllConditioned, 0.0);
        };
        if spec.refine == Refinement::Data {
            // Refinement against the data (as on the generated path, `fast::correct_against_data`):
            // r_j = f_j − Σ_α ĉ_α y_j^α/α! in twice the working precision, projected like the
            // data, solved with the same factors, while the correction shrinks.
            let mut last = f64::INFINITY;
            for _ in 0..DATA_STEPS {
                let r = DVector::from_iterator(
                    nb.len(),
                    (0..nb.len()).map(|j| {
                        refine::residual_row(Refinement::Compensated, fv[j], (0..m).map(|i| (v[(j, i)], c[i])))
                    }),
                );
                let Some(d) = lu.solve(&(&w * r)) else { break };
                let size = d.amax();
                if size.is_nan() || size >= last {
                    break;
                }
                c += d;
                if size <= f64::EPSILON * c.amax() {
                    break;
                }
                last = size;
            }
        } else if spec.refine != Refinement::None {
            let r = DVector::from_iterator(
                m,
                (0..m).map(|i| refine::residual_row(spec.refine, b[i], (0..m).map(|j| (a[(i, j)], c[j])))),
            );
            if let Some(d) = lu.solve(&r) {
                c += d;
            }
        }
        for (i, &r) in spec.rows.iter().enumerate() {
            out[f * nrows + i] = rescale(c[r], scale.up, nb.scale, deg[r]);
        }
        let low = lower.as_ref().and_then(|l| l.solve(&b.rows(0, m1).into_owned()));
        let [high, lo, weight, max_high, max_f, seen] = fit(&w, &v, &fv, &c, low.as_ref());
        if low.is_some() {
            let rms = |s: f64| if weight > 0.0 { (s / weight).sqrt() } else { 0.0 };
            let fl = (seen + 4.0 * m as f64) * f64::EPSILON / rcond * max_f;
            let q = rms(high).max(fl) / rms(lo).max(fl);
            fit_ratio = Some(worst([fit_ratio.unwrap_or(0.0), q].into_iter()));
        }
        if est.is_empty() {
            continue;
        }
        for (i, &r) in spec.rows.iter().enumerate() {
            let e = if deg[r] < spec.order {
                low.as_ref().map_or(f64::NAN, |l| (c[r] - l[r]).abs())
            } else {
                lambda_rows.as_ref().map_or(f64::NAN, |l| l[i] * max_high)
            };
            est[f * nrows + i] = rescale(e, scale.up, nb.scale, deg[r]);
        }
    }
    let outcome = Outcome {
        fit_ratio,
        ..finite_or_fail(out, Some(rcond)).with_lambda(lambda)
    };
    if outcome.status.is_ok()
        && let Some(q) = fit_ratio
        && (q.is_nan() || q > spec.fit_ratio_max)
    {
        return Outcome {
            status: Status::UnstableStencil,
            ..outcome
        };
    }
    outcome
}

pub(crate) fn stencil(nb: &Neighbourhood, spec: &SystemSpec, weights: &mut [f64]) -> Outcome {
    let (a, w, inside) = assemble(nb, &spec.kernel, spec.order);
    let deg = degrees(nb.dim, spec.order);
    let n = nb.len();
    if spec.method == Method::PlainSph {
        if inside == 0 {
            return Outcome::failed(Status::TooFewNeighbours, 0.0);
        }
        for (i, &r) in spec.rows.iter().enumerate() {
            let sign = if deg[r].is_multiple_of(2) { 1.0 } else { -1.0 };
            for j in 0..n {
                weights[i * n + j] = sign * unscale(w[(r, j)], nb.scale, deg[r]);
            }
        }
        let lambda = spec.amplification.then(|| amplification(&w, &spec.rows));
        return finite_or_fail(weights, None).with_lambda(lambda);
    }
    let rcond = match check(spec, &a, inside) {
        Ok(r) => r,
        Err(o) => return o,
    };
    let Some(inv) = a.lu().try_inverse() else {
        return Outcome::failed(Status::IllConditioned, 0.0);
    };
    let phi = inv * w;
    let lambda = spec.amplification.then(|| amplification(&phi, &spec.rows));
    if let Some(l) = lambda
        && (l.is_nan() || l > spec.lambda_max)
    {
        return Outcome {
            status: Status::UnstableStencil,
            rcond: Some(rcond),
            lambda,
            fit_ratio: None,
        };
    }
    for (i, &r) in spec.rows.iter().enumerate() {
        for j in 0..n {
            weights[i * n + j] = unscale(phi[(r, j)], nb.scale, deg[r]);
        }
    }
    finite_or_fail(weights, Some(rcond)).with_lambda(lambda)
}
