//! Wendland's C4 function `w(q) = (1 − q/2)⁶ (35q²/12 + 3q + 1)` on `[0, 2)`. Smooth to order 4.

use super::poly::{Factored, Laurent, rat};

pub(super) const SUPPORT: f64 = 2.0;
pub(super) const SMOOTHNESS: u32 = 4;

/// `(1 − q/2)^6 = 2^-6 (2 − q)^6`, kept factored.
pub(super) fn pieces() -> Vec<(f64, Factored)> {
    let cofactor = Laurent::poly(&[rat(1, 1), rat(3, 1), rat(35, 12)]).scaled(rat(1, 1 << 6));
    vec![(2.0, Factored::times(rat(2, 1), 6, cofactor))]
}
