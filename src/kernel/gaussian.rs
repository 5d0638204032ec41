//! The Gaussian `w(q) = exp(−q²)`, cut at `q = 3` and normalised over the ball it is cut to,
//! so that it integrates to exactly 1 (docs/method.md §7); and the uncut Gaussian, normalised
//! over all space.

/// Support radius in units of `h`.
pub(super) const SUPPORT: f64 = 3.0;

/// `erf(3)`, to double precision.
const ERF_3: f64 = 0.999_977_909_503_001_4;

/// `∫_{|y| < 3} exp(−|y|²) dy` in dimension `dim`: `√π erf 3`, `π (1 − e^{−9})`,
/// `π^{3/2} erf 3 − 6π e^{−9}`.
pub(super) fn mass(dim: usize) -> f64 {
    let pi = std::f64::consts::PI;
    let e9 = (-9.0f64).exp();
    match dim {
        1 => pi.sqrt() * ERF_3,
        2 => pi * (1.0 - e9),
        _ => pi.powf(1.5) * ERF_3 - 6.0 * pi * e9,
    }
}

/// Where the direct path cuts the uncut Gaussian: `e^{−42.25} ≈ 4.5e-19`, far below the rounding
/// of its peak value 1; even the highest moment weight of order 2 there, `q⁴ e^{−q²}`, is 8e-16
/// (`q⁸ e^{−q²} ≈ 1.4e-12` at order 4).
pub(super) const UNCUT_SUPPORT: f64 = 6.5;

/// `∫ exp(−|y|²) dy` over all of `R^d`: `π^{d/2}`.
pub(super) fn uncut_mass(dim: usize) -> f64 {
    std::f64::consts::PI.powf(dim as f64 / 2.0)
}
