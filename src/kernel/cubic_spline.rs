//! The cubic B-spline M4 (Monaghan 2005): `w(q) = (2 − q)³/4 − (1 − q)³` on `[0, 1)`,
//! `(2 − q)³/4` on `[1, 2)`, zero beyond. `C²`: smooth to order 2.

use super::poly::{Factored, Laurent, rat};

pub(super) const SUPPORT: f64 = 2.0;
pub(super) const SMOOTHNESS: u32 = 2;

pub(super) fn pieces() -> Vec<(f64, Factored)> {
    let outer = Laurent::linear(rat(2, 1), rat(-1, 1)).pow(3).scaled(rat(1, 4));
    let inner = Laurent::linear(rat(1, 1), rat(-1, 1)).pow(3).scaled(rat(-1, 1));
    vec![
        (1.0, Factored::plain(&outer + &inner)),
        (2.0, Factored::times(rat(2, 1), 3, Laurent::poly(&[rat(1, 4)]))),
    ]
}
