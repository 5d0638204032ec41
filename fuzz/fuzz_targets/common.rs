//! Shared by the fuzz targets: floats from bytes, biased towards the values that break code,
//! and the checks every output must pass (docs/method.md §9: no NaN or Inf, no numbers on failure).

#![allow(dead_code)]

use libfuzzer_sys::arbitrary::Unstructured;

/// A float: the raw bits of the next 8 bytes half of the time, else a special or ordinary value.
pub fn float(u: &mut Unstructured) -> f64 {
    const SPECIAL: [f64; 16] = [
        0.0,
        -0.0,
        1.0,
        -1.0,
        0.5,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::MAX,
        -f64::MAX,
        f64::MIN_POSITIVE,
        5e-324,
        1e300,
        1e-300,
        1e150,
        -1e-150,
    ];
    match u.int_in_range(0u8..=7).unwrap_or(0) {
        0..=3 => f64::from_bits(u.arbitrary().unwrap_or(0)),
        4 | 5 => SPECIAL[u.choose_index(SPECIAL.len()).unwrap_or(0)],
        _ => u.int_in_range(-2000i32..=2000).unwrap_or(0) as f64 / 1000.0,
    }
}

/// A float in `[0.01, 2]` most of the time (volumes, smoothing lengths), else any [`float`].
pub fn positive(u: &mut Unstructured) -> f64 {
    if u.ratio(3u8, 4).unwrap_or(true) {
        0.01 + u.int_in_range(0u32..=2000).unwrap_or(0) as f64 / 1000.0
    } else {
        float(u)
    }
}

pub fn kernel(u: &mut Unstructured) -> ksph::KernelKind {
    ksph::KernelKind::ALL[u.choose_index(ksph::KernelKind::ALL.len()).unwrap_or(0)]
}

pub fn method(u: &mut Unstructured) -> ksph::Method {
    if u.ratio(1u8, 4).unwrap_or(false) {
        ksph::Method::PlainSph
    } else {
        ksph::Method::Corrected
    }
}

pub fn backend(u: &mut Unstructured) -> ksph::Backend {
    if u.ratio(1u8, 4).unwrap_or(false) {
        ksph::Backend::Reference
    } else {
        ksph::Backend::Auto
    }
}

/// Panics (a finding) on a NaN or Inf, or on a failed target with numbers.
pub fn check(ok: bool, values: &[f64], what: &str) {
    assert!(
        values.iter().all(|v| v.is_finite()),
        "{what}: non-finite output {values:?}"
    );
    if !ok {
        assert!(values.iter().all(|&v| v == 0.0), "{what}: numbers on a failed target");
    }
}
