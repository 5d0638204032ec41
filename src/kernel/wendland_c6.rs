//! Wendland's C6 function `w(q) = (1 − q/2)⁸ (4q³ + 25q²/4 + 4q + 1)` on `[0, 2)`.
//! Smooth to order 6.

use super::poly::{Factored, Laurent, rat};

pub(super) const SUPPORT: f64 = 2.0;
pub(super) const SMOOTHNESS: u32 = 6;

/// `(1 − q/2)^8 = 2^-8 (2 − q)^8`, kept factored.
pub(super) fn pieces() -> Vec<(f64, Factored)> {
    let cofactor = Laurent::poly(&[rat(1, 1), rat(4, 1), rat(25, 4), rat(4, 1)]).scaled(rat(1, 1 << 8));
    vec![(2.0, Factored::times(rat(2, 1), 8, cofactor))]
}
