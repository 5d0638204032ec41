//! `Stencils::to_csr` (feature `sparse`): the CSR matrix holds exactly the stencil weights, in
//! sorted columns; its product with a field equals `Stencils::apply` within the rounding of two
//! summation orders; failed targets have empty rows; a derivative that was not kept is refused.

use crate::common::EPS;
use ksph::scene::{Layout, TestFunction, layout};
use ksph::{Approximator, Column, Config, Error, KernelKind, MultiIndex, ParticleSet, Smoothing, Stencils};

/// `γ_n = n u / (1 − n u)`, `u = ε/2`: the relative error bound of a recursive sum of `n`
/// rounded products (Higham, *Accuracy and Stability*, §3.1).
fn gamma(n: usize) -> f64 {
    let nu = n as f64 * EPS / 2.0;
    nu / (1.0 - nu)
}

/// Halton points in the unit square, Franke's function, and stencils at the particles and at
/// two targets outside (which have no neighbours).
fn scene(derivs: Option<Vec<MultiIndex>>) -> (Vec<f64>, Vec<f64>, Stencils) {
    let (pts, dx) = layout(Layout::Halton, 2, 900, 0);
    let coords: Vec<f64> = pts.iter().flat_map(|p| [p[0], p[1]]).collect();
    let f: Vec<f64> = pts.iter().map(|p| TestFunction::Franke.value(p, 2)).collect();
    let set = ParticleSet::new(2, &coords)
        .unwrap()
        .with_volumes(vec![dx * dx; pts.len()])
        .unwrap();
    let mut config = Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(1.6 * dx));
    if let Some(d) = derivs {
        config = config.derivatives(d);
    }
    let approx = Approximator::new(&set, config).unwrap();
    let mut targets = coords.clone();
    targets.extend([5.0, 5.0, -3.0, 0.5]);
    let stencils = approx.stencils(&targets).unwrap();
    (coords, f, stencils)
}

fn letters(s: &str) -> MultiIndex {
    MultiIndex::from_letters(s, 2).unwrap()
}

#[test]
fn rows_hold_the_weights_in_sorted_columns_and_failed_rows_are_empty() {
    let (coords, _, stencils) = scene(None);
    let n = coords.len() / 2;
    for (i, &alpha) in stencils.derivatives().iter().enumerate() {
        let csr = stencils.to_csr(Column::Derivative(alpha), 2).unwrap();
        assert_eq!((csr.nrows(), csr.ncols()), (n + 2, n));
        for t in 0..stencils.len() {
            let row = csr.row(t);
            match stencils.weights(t) {
                None => assert_eq!(row.nnz(), 0, "failed target {t} has an empty row"),
                Some((nbrs, w)) => {
                    let k = nbrs.len();
                    assert_eq!(row.nnz(), k);
                    assert!(row.col_indices().windows(2).all(|c| c[0] < c[1]), "sorted, unique");
                    for (jj, &j) in nbrs.iter().enumerate() {
                        let at = row.col_indices().iter().position(|&c| c == j as usize).unwrap();
                        // The same number, not a recomputed one.
                        assert_eq!(row.values()[at].to_bits(), w[i * k + jj].to_bits());
                    }
                }
            }
        }
    }
    // The two outside targets failed: the matrix must not pretend otherwise.
    assert!(!stencils.outcome(n).status.is_ok() && !stencils.outcome(n + 1).status.is_ok());
}

/// `Φ f` by the CSR matrix against `Stencils::apply`: each is a recursive sum of the same `n`
/// rounded products (for the Laplacian, of `n` products of rounded sums `w_xx + w_yy`, then a
/// sum of two), so each is within `γ_{n+1} Σ_j |w_j| |f_j|` of the exact sum, and the two within
/// twice that.
#[test]
fn the_product_with_a_field_equals_apply() {
    let (_, f, stencils) = scene(None);
    let eval = stencils.apply(&[&f]).unwrap();
    let parts = [letters("xx"), letters("yy")];
    let mut checked = 0;
    for column in [
        Column::Derivative(letters("x")),
        Column::Derivative(letters("xy")),
        Column::Laplacian,
    ] {
        let csr = stencils.to_csr(column, 2).unwrap();
        let abs = match column {
            Column::Laplacian => parts
                .iter()
                .map(|&a| stencils.to_csr(Column::Derivative(a), 2).unwrap())
                .collect::<Vec<_>>(),
            _ => vec![csr.clone()],
        };
        for t in 0..stencils.len() {
            let Some(want) = column.value(&eval, 2, t, 0) else {
                assert_eq!(csr.row(t).nnz(), 0);
                continue;
            };
            let row = csr.row(t);
            let got: f64 = row.col_indices().iter().zip(row.values()).map(|(&j, w)| w * f[j]).sum();
            let scale: f64 = abs
                .iter()
                .map(|m| {
                    let r = m.row(t);
                    r.col_indices()
                        .iter()
                        .zip(r.values())
                        .map(|(&j, w)| (w * f[j]).abs())
                        .sum::<f64>()
                })
                .sum();
            let bound = 2.0 * gamma(row.nnz() + 1) * scale;
            assert!(
                (got - want).abs() <= bound,
                "{column:?} at {t}: {got} vs {want}, bound {bound:e}"
            );
            checked += 1;
        }
    }
    assert!(checked > 2000, "most targets are ok: {checked}");
}

#[test]
fn a_derivative_that_was_not_kept_and_a_bad_dimension_are_refused() {
    let (_, _, stencils) = scene(Some(vec![letters("x"), letters("xx")]));
    let e = stencils.to_csr(Column::Laplacian, 2).unwrap_err();
    assert!(
        matches!(e, Error::BadDerivative { .. }) && e.to_string().contains("yy"),
        "{e}"
    );
    assert!(stencils.to_csr(Column::Derivative(letters("xx")), 2).is_ok());
    assert_eq!(
        stencils.to_csr(Column::Derivative(letters("x")), 4).unwrap_err(),
        Error::Dimension { dim: 4 }
    );
}
