//! Wendland's C6 function `w(q) = (1 − q/2)⁸ (4q³ + 25q²/4 + 4q + 1)` on `[0, 2)`.
//! Smooth to order 6.

use super::poly::{Factored, Laurent};

pub(super) const SUPPORT: f64 = 2.0;
pub(super) const SMOOTHNESS: u32 = 6;

/// `(1 − q/2)^8 = 2^-8 (2 − q)^8`, kept factored.
pub(super) fn pieces() -> Vec<(f64, Factored)> {
    let cofactor = Laurent::poly(&[1.0, 4.0, 25.0 / 4.0, 4.0]) * 0.5f64.powi(8);
    vec![(2.0, Factored::times(2.0, 8, cofactor))]
}
