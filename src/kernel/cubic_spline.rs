//! The cubic B-spline M4 (Monaghan 2005): `w(q) = (2 − q)³/4 − (1 − q)³` on `[0, 1)`,
//! `(2 − q)³/4` on `[1, 2)`, zero beyond. `C²`: smooth to order 2.

use super::poly::{Factored, Laurent};

pub(super) const SUPPORT: f64 = 2.0;
pub(super) const SMOOTHNESS: u32 = 2;

pub(super) fn pieces() -> Vec<(f64, Factored)> {
    let outer = Laurent::linear(2.0, -1.0).pow(3) * 0.25;
    let inner = Laurent::linear(1.0, -1.0).pow(3) * -1.0;
    vec![(1.0, Factored::plain(&outer + &inner)), (2.0, Factored::power(2.0, 3, 0.25))]
}
