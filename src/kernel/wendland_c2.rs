//! Wendland's C2 function `w(q) = (1 − q/2)⁴ (2q + 1)` on `[0, 2)`. Smooth to order 2.

use super::poly::{Factored, Laurent, rat};

pub(super) const SUPPORT: f64 = 2.0;
pub(super) const SMOOTHNESS: u32 = 2;

/// `(1 − q/2)^4 = 2^-4 (2 − q)^4`, kept factored.
pub(super) fn pieces() -> Vec<(f64, Factored)> {
    let cofactor = Laurent::poly(&[rat(1, 1), rat(2, 1)]).scaled(rat(1, 1 << 4));
    vec![(2.0, Factored::times(rat(2, 1), 4, cofactor))]
}
