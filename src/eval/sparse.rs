//! Stencils as sparse matrices (cargo feature `sparse`): the weights `φ_{αj}` of one derivative,
//! or of a sum of derivatives such as the Laplacian, as an `n_targets × n_particles` CSR matrix
//! (nalgebra-sparse), so that `D^α f ≈ Φ f` can be used as an operator in a PDE solve
//! (docs/method.md §5). Bindings hand the same three arrays to `scipy.sparse.csr_matrix`.

use crate::error::Error;
use crate::eval::request::Column;
use crate::eval::stencil::Stencils;

/// The matrix type of [`Stencils::to_csr`], re-exported so that callers need no dependency of
/// their own on a matching nalgebra-sparse.
pub use nalgebra_sparse::CsrMatrix;

impl Stencils {
    /// The stencils of `column` in `dim` dimensions (the particles' dimension) as a CSR matrix:
    /// row `t` holds target `t`'s weights, column `j` particle `j`, so that the product with a
    /// field's values is the column's number at every ok target. For [`Column::Laplacian`] each
    /// entry is the sum of its parts' weights, in x, y, z order. Within a row the columns are
    /// sorted (CSR's canonical form); each particle appears at most once.
    ///
    /// A target that is not ok has an **empty row**, whose product is 0: that is not a result.
    /// Check [`Stencils::outcome`]`(t).status` before using a row.
    ///
    /// An error if `dim` is not 1, 2 or 3, or if a derivative the column needs was not kept.
    ///
    /// ```
    /// use ksph::{Approximator, Column, Config, KernelKind, ParticleSet, Smoothing};
    ///
    /// let n = 11;
    /// let dx = 1.0 / (n - 1) as f64;
    /// let coords: Vec<f64> = (0..n * n).flat_map(|i| [(i % n) as f64 * dx, (i / n) as f64 * dx]).collect();
    /// let particles = ParticleSet::new(2, &coords)?.with_volumes(vec![dx * dx; n * n])?;
    /// let config = Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(1.6 * dx));
    /// let stencils = Approximator::new(&particles, config)?.stencils(&[0.5, 0.5])?;
    /// let laplacian = stencils.to_csr(Column::Laplacian, 2)?;
    /// // f = x² + y² has Laplacian 4.
    /// let f: Vec<f64> = coords.chunks(2).map(|p| p[0] * p[0] + p[1] * p[1]).collect();
    /// let lap_f: f64 = laplacian.row(0).col_indices().iter().zip(laplacian.row(0).values()).map(|(&j, w)| w * f[j]).sum();
    /// assert!((lap_f - 4.0).abs() < 1e-9);
    /// # Ok::<(), ksph::Error>(())
    /// ```
    pub fn to_csr(&self, column: Column, dim: usize) -> Result<CsrMatrix<f64>, Error> {
        if !(1..=3).contains(&dim) {
            return Err(Error::Dimension { dim });
        }
        let rows: Vec<usize> = column
            .parts(dim)
            .into_iter()
            .map(|alpha| {
                self.derivatives()
                    .iter()
                    .position(|&a| a == alpha)
                    .ok_or_else(|| Error::BadDerivative {
                        name: format!("{} (the stencils do not keep it)", alpha.letters()),
                        dim,
                    })
            })
            .collect::<Result<_, _>>()?;
        let kept = self.derivatives().len();
        let mut offsets = Vec::with_capacity(self.len() + 1);
        let mut columns = Vec::new();
        let mut values = Vec::new();
        offsets.push(0);
        let mut order: Vec<usize> = Vec::new();
        for t in 0..self.len() {
            if let Some((neighbours, weights)) = self.weights(t) {
                let n = neighbours.len();
                debug_assert_eq!(weights.len(), kept * n);
                // Sorted by particle index; a neighbourhood never holds a particle twice.
                order.clear();
                order.extend(0..n);
                order.sort_unstable_by_key(|&j| neighbours[j]);
                for &j in &order {
                    columns.push(neighbours[j] as usize);
                    let mut w = weights[rows[0] * n + j];
                    for &r in &rows[1..] {
                        w += weights[r * n + j];
                    }
                    values.push(w);
                }
            }
            offsets.push(columns.len());
        }
        Ok(
            CsrMatrix::try_from_csr_data(self.len(), self.n_particles(), offsets, columns, values)
                .expect("sorted, unique, in-range column indices: a valid CSR matrix"),
        )
    }
}
