//! The quintic B-spline M6 (Monaghan 2005): `w(q) = (3 − q)⁵₊ − 6 (2 − q)⁵₊ + 15 (1 − q)⁵₊`.
//! `C⁴`: smooth to order 4.

use super::poly::{Factored, Laurent, rat};

pub(super) const SUPPORT: f64 = 3.0;
pub(super) const SMOOTHNESS: u32 = 4;

pub(super) fn pieces() -> Vec<(f64, Factored)> {
    let t3 = Laurent::linear(rat(3, 1), rat(-1, 1)).pow(5);
    let t2 = Laurent::linear(rat(2, 1), rat(-1, 1)).pow(5).scaled(rat(-6, 1));
    let t1 = Laurent::linear(rat(1, 1), rat(-1, 1)).pow(5).scaled(rat(15, 1));
    let outer_two = &t3 + &t2;
    vec![
        (1.0, Factored::plain(&outer_two + &t1)),
        (2.0, Factored::plain(outer_two)),
        (3.0, Factored::times(rat(3, 1), 5, Laurent::poly(&[rat(1, 1)]))),
    ]
}
