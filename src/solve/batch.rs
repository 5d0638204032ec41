//! The neighbours of one target in structure-of-arrays form, as the generated kernels read them.

use crate::simd::LANES;

/// Scaled offsets `y_j = (x_j − x)/H`, scaled radial values `G_{m,j}` and field values of one
/// target's neighbours, padded with zero-weight entries to a multiple of [`LANES`].
///
/// `G_{m,j} = σ ΔΩ_j h_j^{-d} (H/h_j)^{2m} F_m(q_j)` with `q_j = |x_j − x|/h_j`, so that the
/// kernel-derivative row `W_r = Σ_m P_{r,m}(y_j) G_{m,j}` equals `ΔΩ_j · H^{|r|} (D^r K)(x_j − x; h_j)`
/// (docs/method.md §4 and §7).
#[derive(Clone, Debug, Default)]
pub struct Batch {
    len: usize,
    padded: usize,
    /// `y[i][j]`: component `i < dim` of the scaled offset of neighbour `j` (raw offsets until
    /// scaled; the components past the dimension are not written).
    pub y: [Vec<f64>; 3],
    /// `g[m][j]`: scaled radial function `m` of neighbour `j`.
    pub g: Vec<Vec<f64>>,
    /// `f[field][j]`: field value at neighbour `j`, scaled by the field's power of two.
    pub f: Vec<Vec<f64>>,
    /// Particle index of neighbour `j`.
    pub index: Vec<u32>,
    /// `σ ΔΩ_j h_j^{-d}`, the kernel's weight before its radial factor.
    pub base: Vec<f64>,
    /// `(H/h_j)²`.
    pub t2: Vec<f64>,
}

impl Batch {
    /// Sets the number of radial functions per neighbour (`order + 1`).
    pub fn reset(&mut self, order: usize) {
        self.g.resize_with(order + 1, Vec::new);
    }

    /// Sizes every array for `n` neighbours plus padding, with the padding already set to
    /// zero-weight entries; the caller then writes entries `0..n` by index.
    pub fn prepare(&mut self, n: usize) {
        self.len = n;
        self.padded = n.div_ceil(LANES) * LANES;
        let p = self.padded;
        for v in self.y.iter_mut().chain(self.g.iter_mut()).chain([&mut self.base]) {
            v.resize(p, 0.0);
            v[n..].fill(0.0);
        }
        self.t2.resize(p, 1.0);
        self.t2[n..].fill(1.0);
        self.index.resize(n, 0);
    }

    /// Gathers `fields` at the neighbours, padded with zeros.
    pub fn gather_fields(&mut self, fields: &[&[f64]]) {
        self.f.resize_with(fields.len(), Vec::new);
        self.f.truncate(fields.len());
        for (dst, field) in self.f.iter_mut().zip(fields) {
            dst.resize(self.padded, 0.0);
            for (d, &j) in dst.iter_mut().zip(&self.index) {
                *d = field[j as usize];
            }
            dst[self.len..].fill(0.0);
        }
    }

    /// Number of real neighbours.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Number of entries including padding (the row stride of `W`).
    pub fn padded(&self) -> usize {
        self.padded
    }
}
