//! Wendland's C4 function `w(q) = (1 − q/2)⁶ (35q²/12 + 3q + 1)` on `[0, 2)`. Smooth to order 4.

use super::poly::{Factored, Laurent};

pub(super) const SUPPORT: f64 = 2.0;
pub(super) const SMOOTHNESS: u32 = 4;

/// `(1 − q/2)^6 = 2^-6 (2 − q)^6`, kept factored.
pub(super) fn pieces() -> Vec<(f64, Factored)> {
    let cofactor = Laurent::poly(&[1.0, 3.0, 35.0 / 12.0]) * 0.5f64.powi(6);
    vec![(2.0, Factored::times(2.0, 6, cofactor))]
}
