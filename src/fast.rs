//! The generated path: fill a [`Batch`] from a [`Neighbourhood`], then run the generated assembly
//! and LU of the target's `(d, k)` pair (METHOD.md §3–§5).

use crate::batch::Batch;
use crate::generated::{self, Pair, PairVisitor};
use crate::kernel::{self, Kernel};
use crate::lanes::{LANES, V};
use crate::neighbourhood::Neighbourhood;
use crate::status::Status;
use crate::system::{FieldScale, Method, Outcome, SystemSpec, Workspace, unscale};

/// Scaled offsets and radial values of every neighbour (METHOD.md §4): `y_j = (x_j − x)/H`,
/// `G_{m,j} = σ ΔΩ_j h_j^{-d} (H/h_j)^{2m} F_m(|x_j − x|/h_j)`. Neighbours outside their
/// kernel's support get `G = 0`. Returns how many are inside it.
pub(crate) fn fill_batch(nb: &Neighbourhood, kernel: &Kernel, order: u32, batch: &mut Batch, radial: &mut Vec<f64>) -> usize {
    let g = order as usize + 1;
    batch.reset(order as usize);
    radial.resize(g, 0.0);
    let (scale, dim, sigma, support) = (nb.scale, nb.dim, kernel.normalisation(), kernel.support_radius());
    let mut inside = 0;
    let mut gs = [0.0; 16];
    for j in 0..nb.len() {
        let off = nb.offset[j];
        let hj = nb.h[j];
        let q = kernel::norm(&off, dim) / hj;
        kernel.radial(q, &mut radial[..g]);
        if q < support {
            inside += 1;
        }
        let t2 = (scale / hj) * (scale / hj);
        let mut factor = sigma * nb.volume[j] / hj.powi(dim as i32);
        for m in 0..g {
            gs[m] = factor * radial[m];
            factor *= t2;
        }
        let y = [off[0] / scale, off[1] / scale, off[2] / scale];
        batch.push(nb.index[j], y, &gs[..g]);
    }
    batch.pad();
    inside
}

/// `max_j |f_j|` of one field over the batch.
fn max_abs(field: &[f64], batch: &Batch) -> f64 {
    batch.index.iter().map(|&j| field[j as usize].abs()).fold(0.0, f64::max)
}

/// `b̂_r = Σ_j W_{r,j} f_j · down` for every row, with the field gathered into `buf`.
fn right_hand_side<const M: usize>(w: &[f64], batch: &Batch, field: &[f64], down: f64, buf: &mut Vec<f64>) -> [f64; M] {
    let stride = batch.padded();
    buf.clear();
    buf.extend(batch.index.iter().map(|&j| field[j as usize] * down));
    buf.resize(stride, 0.0);
    let mut b = [0.0; M];
    for (r, br) in b.iter_mut().enumerate() {
        let row = &w[r * stride..(r + 1) * stride];
        let mut acc = V::ZERO;
        for c in (0..stride).step_by(LANES) {
            acc = acc + V::load(&row[c..]) * V::load(&buf[c..]);
        }
        *br = acc.sum();
    }
    b
}

/// `‖A‖₁`, the largest column sum of absolute values.
fn norm1<const M: usize>(a: &[[f64; M]; M]) -> f64 {
    (0..M).map(|c| (0..M).map(|r| a[r][c].abs()).sum::<f64>()).fold(0.0, f64::max)
}

/// The factors of `Â`, its inverse and `1/κ₁(Â)`, or why there are none.
struct Factored<const M: usize> {
    lu: [[f64; M]; M],
    piv: [usize; M],
    inverse: [[f64; M]; M],
    rcond: f64,
}

fn factor<const D: usize, const G: usize, const M: usize, P: Pair<D, G, M>>(
    a: &[[f64; M]; M],
    rcond_min: f64,
) -> Result<Factored<M>, Outcome> {
    let anorm = norm1(a);
    if !anorm.is_finite() {
        return Err(Outcome::failed(Status::NonFinite, 0.0));
    }
    let mut lu = *a;
    let mut piv = [0; M];
    if !P::lu_factor(&mut lu, &mut piv) {
        return Err(Outcome::failed(Status::IllConditioned, 0.0));
    }
    // Column c of the inverse solves Â x = e_c; ‖Â⁻¹‖₁ is the largest column sum.
    let mut inverse = [[0.0; M]; M];
    let mut inv_norm = 0.0f64;
    for c in 0..M {
        let mut x = [0.0; M];
        x[c] = 1.0;
        P::lu_solve(&lu, &piv, &mut x);
        inv_norm = inv_norm.max(x.iter().map(|v| v.abs()).sum());
        for r in 0..M {
            inverse[r][c] = x[r];
        }
    }
    let rcond = 1.0 / (anorm * inv_norm);
    // `!(rcond >= min)` also catches a NaN from an overflowed inverse.
    if !(rcond >= rcond_min) {
        return Err(Outcome::failed(Status::IllConditioned, if rcond.is_finite() { rcond } else { 0.0 }));
    }
    Ok(Factored { lu, piv, inverse, rcond })
}

struct SolveJob<'a> {
    nb: &'a Neighbourhood,
    spec: &'a SystemSpec,
    fields: &'a [&'a [f64]],
    ws: &'a mut Workspace,
    out: &'a mut [f64],
}

impl PairVisitor for SolveJob<'_> {
    type Output = Outcome;

    fn visit<const D: usize, const G: usize, const M: usize, P: Pair<D, G, M>>(self) -> Outcome {
        let SolveJob { nb, spec, fields, ws, out } = self;
        let inside = fill_batch(nb, &spec.kernel, spec.order, &mut ws.batch, &mut ws.radial);
        let batch = &ws.batch;
        ws.w.resize(M * batch.padded(), 0.0);
        let h = nb.scale;
        let degrees = P::MULTI_INDICES.map(|e| u32::from(e[0]) + u32::from(e[1]) + u32::from(e[2]));
        let nrows = spec.rows.len();
        if spec.method == Method::PlainSph {
            if inside == 0 {
                return Outcome::failed(Status::TooFewNeighbors, 0.0);
            }
            P::weights(batch, &mut ws.w);
            for (f, field) in fields.iter().enumerate() {
                let scale = FieldScale::for_max(max_abs(field, batch));
                let b = right_hand_side::<M>(&ws.w, batch, field, scale.down, &mut ws.f);
                for (i, &r) in spec.rows.iter().enumerate() {
                    let sign = if degrees[r] % 2 == 0 { 1.0 } else { -1.0 };
                    out[f * nrows + i] = sign * unscale(b[r] * scale.up, h, degrees[r]);
                }
            }
            return finite_or_fail(out, None);
        }
        if inside < M {
            return Outcome::failed(Status::TooFewNeighbors, 0.0);
        }
        let mut a = [[0.0; M]; M];
        P::assemble(batch, &mut a, &mut ws.w);
        let fac = match factor::<D, G, M, P>(&a, spec.rcond_min) {
            Ok(f) => f,
            Err(o) => return o,
        };
        for (f, field) in fields.iter().enumerate() {
            let scale = FieldScale::for_max(max_abs(field, batch));
            let mut c = right_hand_side::<M>(&ws.w, batch, field, scale.down, &mut ws.f);
            P::lu_solve(&fac.lu, &fac.piv, &mut c);
            for (i, &r) in spec.rows.iter().enumerate() {
                out[f * nrows + i] = unscale(c[r] * scale.up, h, degrees[r]);
            }
        }
        finite_or_fail(out, Some(fac.rcond))
    }
}

fn finite_or_fail(out: &[f64], rcond: Option<f64>) -> Outcome {
    if out.iter().all(|v| v.is_finite()) {
        Outcome { status: Status::Ok, rcond }
    } else {
        Outcome::failed(Status::NonFinite, rcond.unwrap_or(0.0))
    }
}

struct StencilJob<'a> {
    nb: &'a Neighbourhood,
    spec: &'a SystemSpec,
    ws: &'a mut Workspace,
    weights: &'a mut [f64],
}

impl PairVisitor for StencilJob<'_> {
    type Output = Outcome;

    fn visit<const D: usize, const G: usize, const M: usize, P: Pair<D, G, M>>(self) -> Outcome {
        let StencilJob { nb, spec, ws, weights } = self;
        let inside = fill_batch(nb, &spec.kernel, spec.order, &mut ws.batch, &mut ws.radial);
        let batch = &ws.batch;
        let (n, stride) = (batch.len(), batch.padded());
        ws.w.resize(M * stride, 0.0);
        let h = nb.scale;
        let degrees = P::MULTI_INDICES.map(|e| u32::from(e[0]) + u32::from(e[1]) + u32::from(e[2]));
        if spec.method == Method::PlainSph {
            if inside == 0 {
                return Outcome::failed(Status::TooFewNeighbors, 0.0);
            }
            P::weights(batch, &mut ws.w);
            for (i, &r) in spec.rows.iter().enumerate() {
                let sign = if degrees[r] % 2 == 0 { 1.0 } else { -1.0 };
                for j in 0..n {
                    weights[i * n + j] = sign * unscale(ws.w[r * stride + j], h, degrees[r]);
                }
            }
            return finite_or_fail(weights, None);
        }
        if inside < M {
            return Outcome::failed(Status::TooFewNeighbors, 0.0);
        }
        let mut a = [[0.0; M]; M];
        P::assemble(batch, &mut a, &mut ws.w);
        let fac = match factor::<D, G, M, P>(&a, spec.rcond_min) {
            Ok(f) => f,
            Err(o) => return o,
        };
        // φ_{α j} = Σ_r (Â⁻¹)_{α r} W_{r j} / H^{|α|} (METHOD.md §5), only for the kept rows.
        for (i, &alpha) in spec.rows.iter().enumerate() {
            let row = &mut weights[i * n..(i + 1) * n];
            row.fill(0.0);
            for r in 0..M {
                let coef = fac.inverse[alpha][r];
                let wr = &ws.w[r * stride..r * stride + n];
                for (o, &wv) in row.iter_mut().zip(wr) {
                    *o += coef * wv;
                }
            }
            for o in row.iter_mut() {
                *o = unscale(*o, h, degrees[alpha]);
            }
        }
        finite_or_fail(weights, Some(fac.rcond))
    }
}

pub(crate) fn solve(nb: &Neighbourhood, spec: &SystemSpec, fields: &[&[f64]], ws: &mut Workspace, out: &mut [f64]) -> Outcome {
    generated::dispatch(spec.dim(), spec.order, SolveJob { nb, spec, fields, ws, out })
        .expect("the caller checked that the pair is generated")
}

pub(crate) fn stencil(nb: &Neighbourhood, spec: &SystemSpec, ws: &mut Workspace, weights: &mut [f64]) -> Outcome {
    generated::dispatch(spec.dim(), spec.order, StencilJob { nb, spec, ws, weights })
        .expect("the caller checked that the pair is generated")
}
