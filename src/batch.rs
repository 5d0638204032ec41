//! The neighbours of one target in structure-of-arrays form, as the generated kernels read them.

use crate::lanes::LANES;

/// Scaled offsets `y_j = (x_j − x)/H` and scaled radial values `G_{m,j}` of one target's
/// neighbours, padded with zero-weight entries to a multiple of [`LANES`].
///
/// `G_{m,j} = σ ΔΩ_j h_j^{-d} (H/h_j)^{2m} F_m(q_j)` with `q_j = |x_j − x|/h_j`, so that the
/// kernel-derivative row `W_r = Σ_m P_{r,m}(y_j) G_{m,j}` equals `ΔΩ_j · H^{|r|} (D^r K)(x_j − x; h_j)`
/// (METHOD.md §4 and §7).
#[derive(Clone, Debug, Default)]
pub struct Batch {
    len: usize,
    padded: usize,
    /// `y[i][j]`: component `i` of the scaled offset of neighbour `j`.
    pub y: [Vec<f64>; 3],
    /// `g[m][j]`: scaled radial function `m` of neighbour `j`.
    pub g: Vec<Vec<f64>>,
    /// Particle index of neighbour `j`.
    pub index: Vec<u32>,
}

impl Batch {
    /// Empties the batch for a new target whose radial functions go up to `order`.
    pub fn reset(&mut self, order: usize) {
        self.len = 0;
        self.padded = 0;
        for y in &mut self.y {
            y.clear();
        }
        self.g.resize_with(order + 1, Vec::new);
        self.g.truncate(order + 1);
        for g in &mut self.g {
            g.clear();
        }
        self.index.clear();
    }

    /// Adds one neighbour.
    #[inline]
    pub fn push(&mut self, index: u32, y: [f64; 3], g: &[f64]) {
        for (dst, v) in self.y.iter_mut().zip(y) {
            dst.push(v);
        }
        for (dst, &v) in self.g.iter_mut().zip(g) {
            dst.push(v);
        }
        self.index.push(index);
        self.len += 1;
    }

    /// Pads with zero-weight neighbours to a multiple of [`LANES`]; call once after the pushes.
    pub fn pad(&mut self) {
        self.padded = self.len.div_ceil(LANES) * LANES;
        for y in &mut self.y {
            y.resize(self.padded, 0.0);
        }
        for g in &mut self.g {
            g.resize(self.padded, 0.0);
        }
    }

    /// Number of real neighbours.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Number of entries including padding (the row stride of `W`).
    pub fn padded(&self) -> usize {
        self.padded
    }
}
