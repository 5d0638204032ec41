//! The scaling and conditioning helpers both paths share (docs/method.md §4, §9, §10): the
//! per-field power of two, unscaling, the finite check, the amplification's maximum and the
//! number of refinement steps against the data. Below `fast.rs` and `reference.rs`, so that the
//! oracle borrows nothing from the path it checks.

use crate::solve::spec::Outcome;
use crate::status::Status;

/// Per-field scaling by a power of two near `1 / max |f_j|`, exact in both directions, so that
/// values near `1e±300` neither overflow nor underflow in `b̂` (docs/method.md §9, issue "extremes").
#[derive(Clone, Copy, Debug)]
pub(crate) struct FieldScale {
    /// Multiply the field by this before the solve.
    pub down: f64,
    /// Multiply the solution by this after.
    pub up: f64,
}

impl FieldScale {
    pub(crate) fn for_max(max_abs: f64) -> FieldScale {
        if max_abs.is_nan() || max_abs <= 0.0 || !max_abs.is_finite() {
            return FieldScale { down: 1.0, up: 1.0 };
        }
        // max_abs = m · 2^e with m in [1, 2); both 2^e and 2^-e are representable for
        // e in [-1022, 1023] when built as below.
        let e = max_abs.log2().floor() as i32;
        let e = e.clamp(-1020, 1020);
        FieldScale {
            down: pow2(-e),
            up: pow2(e),
        }
    }
}

/// `2^e` exactly, for `e` in `[-1074, 1023]`.
pub(crate) fn pow2(e: i32) -> f64 {
    if e >= -1022 {
        f64::from_bits(((e + 1023) as u64) << 52)
    } else {
        f64::from_bits(1u64 << (e + 1074))
    }
}

/// Status `ok` with `rcond` when every number of `out` (derivatives or stencil weights) is
/// finite, else `non_finite` (docs/method.md §9). Shared by the generated and reference paths.
pub(crate) fn finite_or_fail(out: &[f64], rcond: Option<f64>) -> Outcome {
    if out.iter().all(|v| v.is_finite()) {
        Outcome {
            status: Status::Ok,
            rcond,
            lambda: None,
            fit_ratio: None,
        }
    } else {
        Outcome::failed(Status::NonFinite, rcond.unwrap_or(0.0))
    }
}

/// `v / H^n` by repeated division (no overflow of `H^-n` on the way).
#[inline]
pub(crate) fn unscale(mut v: f64, h: f64, n: u32) -> f64 {
    for _ in 0..n {
        v /= h;
    }
    v
}

/// `c · up / H^n`, the solution of the scaled system back in the user's units (docs/method.md §4
/// and the per-field power of two `up`). The two factors are applied in the order that keeps the
/// intermediate in range: a representable result never overflows on the way.
#[inline]
pub(crate) fn rescale(c: f64, up: f64, h: f64, n: u32) -> f64 {
    let v = if h >= 1.0 {
        unscale(c, h, n) * up
    } else {
        unscale(c * up, h, n)
    };
    if v.is_finite() && (v != 0.0 || c == 0.0) {
        return v;
    }
    let w = if h >= 1.0 {
        unscale(c * up, h, n)
    } else {
        unscale(c, h, n) * up
    };
    if w.is_finite() { w } else { v }
}

/// The largest of `sums`, or NaN if any is NaN (an overflowed inverse must not pass a threshold).
pub(crate) fn worst(sums: impl Iterator<Item = f64>) -> f64 {
    sums.fold(
        0.0,
        |m: f64, s| if s.is_nan() || m.is_nan() { f64::NAN } else { m.max(s) },
    )
}

/// The most steps of refinement against the data: each gains a factor of about `ε κ₁(Â)`, so
/// four reach full accuracy for every `rcond` above the default threshold (`ε κ₁ ≤ 2e-4`, and
/// `(2e-4)^4 ≈ 2e-15`).
pub(crate) const DATA_STEPS: usize = 4;
