//! The SPH codes' conventions, in one place for every door (the command line's snapshot readers,
//! the Python package): how a code's stored smoothing length relates to ksph's `h`
//! ([`HConvention`]), and particle volumes `ΔΩ_j = m_j/ρ_j` from masses and densities
//! ([`volumes`]). Every value is checked on the way; the first bad one is a [`ConventionError`]
//! naming the input ([`Input`]) and its row, which each door prefixes with its own name for that
//! input (`masses`, `dataset /PartType0/Masses`).
//!
//! docs/formats.md states each convention with its source:
//!
//! | code | stored value | ksph's `h` |
//! |---|---|---|
//! | SWIFT | `2σ`, twice the kernel's standard deviation (Dehnen & Aly 2012) | `value / (2 √μ₂)`, the same σ |
//! | GADGET | the support radius `H` (Springel 2005, eq. 4) | `value / R`, the same support |
//! | PySPH | the `h` of `W(r/h)`, ksph's own (`pysph/base/kernels.py`) | `value` |
//!
//! ```
//! use ksph::conventions::{self, HConvention, Masses};
//! use ksph::KernelKind;
//!
//! let h = "gadget".parse::<HConvention>()?.to_ksph(&[0.4, 0.2], KernelKind::WendlandC4, 3)?;
//! assert_eq!(h, [0.2, 0.1]); // support radius 2 h
//! let vol = conventions::volumes(Masses::PerParticle(&[1.0, 2.0]), &[4.0, 4.0])?;
//! assert_eq!(vol, [0.25, 0.5]);
//! let e = conventions::volumes(Masses::One(1.0), &[4.0, -1.0]).unwrap_err();
//! assert_eq!((e.input(), e.row()), (conventions::Input::Densities, Some(1)));
//! # Ok::<(), ksph::conventions::ConventionError>(())
//! ```

use crate::audit::second_moment;
use crate::error::Error;
use crate::kernel::KernelKind;
use std::str::FromStr;

/// How a file's smoothing lengths relate to ksph's `h` (docs/method.md §7: `K(z; h) = σ_d h^{-d}
/// w(|z|/h)`, support `R h`); docs/formats.md gives the sources.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum HConvention {
    /// The value is ksph's `h` (CSV `h` column, `.npz` `h`, PySPH `h`).
    Ksph,
    /// The value is twice the kernel's standard deviation σ, `σ² = (1/d) ∫ |u|² W du` (SWIFT,
    /// after Dehnen & Aly 2012): ksph's `h` with the same σ is `value / (2 √μ₂)`, `μ₂` the
    /// kernel's second moment in units of `h²` ([`crate::audit::second_moment`]).
    TwiceSigma,
    /// The value is the kernel's support radius (GADGET): ksph's `h` with the same support is
    /// `value / R`.
    Support,
}

/// The codes by name, as `"swift".parse::<HConvention>()` reads them (and `"ksph"`).
pub const CODES: [(&str, HConvention); 4] = [
    ("ksph", HConvention::Ksph),
    ("pysph", HConvention::Ksph),
    ("swift", HConvention::TwiceSigma),
    ("gadget", HConvention::Support),
];

impl FromStr for HConvention {
    type Err = ConventionError;

    /// A code's name (`swift`, `gadget`, `pysph`, or `ksph`), case-insensitive.
    fn from_str(name: &str) -> Result<HConvention, ConventionError> {
        let key = name.trim().to_ascii_lowercase();
        CODES
            .iter()
            .find(|(n, _)| *n == key)
            .map(|&(_, c)| c)
            .ok_or_else(|| ConventionError::UnknownConvention { name: name.into() })
    }
}

impl HConvention {
    /// The factor that turns a stored value into ksph's `h` for `kernel` in `dim` dimensions.
    pub fn factor(self, kernel: KernelKind, dim: usize) -> Result<f64, Error> {
        Ok(match self {
            HConvention::Ksph => 1.0,
            HConvention::TwiceSigma => 1.0 / (2.0 * second_moment(kernel, dim)?.sqrt()),
            HConvention::Support => 1.0 / kernel.support_radius(),
        })
    }

    /// What the convention does, for notes and the output's `h_convention` attribute.
    pub fn describe(self, kernel: KernelKind, dim: usize) -> String {
        let factor = self.factor(kernel, dim).unwrap_or(f64::NAN);
        match self {
            HConvention::Ksph => "the file's h is ksph's h".into(),
            HConvention::TwiceSigma => format!(
                "the file's smoothing length is twice the kernel's standard deviation (SWIFT); \
                 ksph h = {factor:.9} × it, which gives {} the same sigma",
                kernel.name()
            ),
            HConvention::Support => format!(
                "the file's smoothing length is the kernel's support radius (GADGET); ksph h = \
                 it / {} (the support radius of {} in units of h)",
                kernel.support_radius(),
                kernel.name()
            ),
        }
    }

    /// The stored smoothing lengths `values` as ksph's `h` for `kernel` in `dim` dimensions:
    /// each stored value must be finite and `> 0` ([`check_smoothing_lengths`]), and so must its
    /// product with [`HConvention::factor`] (an under- or overflow is named).
    pub fn to_ksph(self, values: &[f64], kernel: KernelKind, dim: usize) -> Result<Vec<f64>, ConventionError> {
        check_smoothing_lengths(values)?;
        let factor = self.factor(kernel, dim).map_err(ConventionError::Library)?;
        let h: Vec<f64> = values.iter().map(|v| v * factor).collect();
        match h.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            Some(row) => Err(ConventionError::ConvertedSmoothingLength { row, value: h[row] }),
            None => Ok(h),
        }
    }
}

/// Particle masses: one per particle, or one for all (GADGET's `MassTable`).
#[derive(Clone, Copy, Debug)]
pub enum Masses<'a> {
    PerParticle(&'a [f64]),
    One(f64),
}

/// Volumes `ΔΩ_j = m_j/ρ_j` (docs/method.md §1), checked entry by entry: every mass and density
/// finite and `> 0`, every quotient representable (finite and `> 0`), else the first that is not.
pub fn volumes(masses: Masses<'_>, densities: &[f64]) -> Result<Vec<f64>, ConventionError> {
    if let Masses::PerParticle(m) = masses
        && m.len() != densities.len()
    {
        return Err(ConventionError::Length {
            expected: m.len(),
            found: densities.len(),
        });
    }
    let mass = |i: usize| match masses {
        Masses::PerParticle(m) => m[i],
        Masses::One(m) => m,
    };
    let positive = |v: f64| v.is_finite() && v > 0.0;
    let mut out = Vec::with_capacity(densities.len());
    for (row, &density) in densities.iter().enumerate() {
        let m = mass(row);
        if !positive(m) {
            return Err(ConventionError::Mass { row, value: m });
        }
        if !positive(density) {
            return Err(ConventionError::Density { row, value: density });
        }
        let volume = m / density;
        if !positive(volume) {
            return Err(ConventionError::Volume {
                row,
                mass: m,
                density,
                volume,
            });
        }
        out.push(volume);
    }
    Ok(out)
}

/// Stored smoothing lengths: each finite and `> 0`, else the first that is not.
pub fn check_smoothing_lengths(values: &[f64]) -> Result<(), ConventionError> {
    match values.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
        Some(row) => Err(ConventionError::SmoothingLength {
            row,
            value: values[row],
        }),
        None => Ok(()),
    }
}

/// The input a [`ConventionError`] is about; each door has its own name for it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Input {
    Masses,
    Densities,
    /// A quotient `m/ρ` that is not representable: both inputs.
    MassesAndDensities,
    SmoothingLengths,
    /// The convention's name.
    Convention,
}

/// A bad value among the inputs of a convention, by input and row. The message does not repeat
/// the input's name or the row: the door puts them first (`masses, row 3: the mass -1 is not a
/// finite number > 0`).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConventionError {
    #[error("the mass {value} is not a finite number > 0")]
    Mass { row: usize, value: f64 },
    #[error("the density {value} is not a finite number > 0")]
    Density { row: usize, value: f64 },
    #[error("the volume m/ρ = {mass:e}/{density:e} is not representable (it is {volume:e})")]
    Volume {
        row: usize,
        mass: f64,
        density: f64,
        volume: f64,
    },
    #[error("{expected} masses but {found} densities")]
    Length { expected: usize, found: usize },
    #[error("the smoothing length {value} is not a finite number > 0")]
    SmoothingLength { row: usize, value: f64 },
    #[error("the smoothing length converted to ksph's h ({value:e}) is not a finite number > 0")]
    ConvertedSmoothingLength { row: usize, value: f64 },
    #[error("unknown convention {name:?}; the known ones are swift, gadget, pysph and ksph")]
    UnknownConvention { name: String },
    #[error("{0}")]
    Library(Error),
}

impl ConventionError {
    /// The input the error is about.
    pub fn input(&self) -> Input {
        match self {
            ConventionError::Mass { .. } => Input::Masses,
            ConventionError::Density { .. } => Input::Densities,
            ConventionError::Volume { .. } | ConventionError::Length { .. } => Input::MassesAndDensities,
            ConventionError::SmoothingLength { .. } | ConventionError::ConvertedSmoothingLength { .. } => {
                Input::SmoothingLengths
            }
            ConventionError::UnknownConvention { .. } | ConventionError::Library(_) => Input::Convention,
        }
    }

    /// The first bad row, where the error is about one.
    pub fn row(&self) -> Option<usize> {
        match *self {
            ConventionError::Mass { row, .. }
            | ConventionError::Density { row, .. }
            | ConventionError::Volume { row, .. }
            | ConventionError::SmoothingLength { row, .. }
            | ConventionError::ConvertedSmoothingLength { row, .. } => Some(row),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SWIFT's `kernel_gamma = H/h` (support radius over its smoothing length, src/kernel_hydro.h,
    /// from Dehnen & Aly 2012, Table 1): with `h = 2σ` it is `R/(2√μ₂)` for ksph's kernel of the
    /// same shape, an independent check of the second moment and of the convention. The exact
    /// values, `R/(2√μ₂)` with `μ₂ = ∫q^{d+1}w / (d ∫q^{d−1}w)` integrated piecewise by SymPy
    /// (12 digits; e.g. √3, √(10/3), √6 in closed form), must be matched to rounding (the
    /// quadrature is exact for the polynomial pieces); SWIFT's printed constants agree with them
    /// to 1.6e-6 (its 2-D quintic 2.158131 against 2.1581298, Wendland C4 2.171239 against
    /// 2.1712406), which bounds how closely SWIFT's own files can be matched.
    #[test]
    fn twice_sigma_matches_swift_kernel_gamma() {
        let table = [
            (KernelKind::CubicSpline, 1, 1.732051, 1.73205080757),
            (KernelKind::CubicSpline, 2, 1.778002, 1.77800177800),
            (KernelKind::CubicSpline, 3, 1.825742, 1.82574185835),
            (KernelKind::QuinticSpline, 1, 2.121321, 2.12132034356),
            (KernelKind::QuinticSpline, 2, 2.158131, 2.15812982914),
            (KernelKind::QuinticSpline, 3, 2.195775, 2.19577516413),
            (KernelKind::WendlandC2, 2, 1.897367, 1.89736659610),
            (KernelKind::WendlandC2, 3, 1.936492, 1.93649167310),
            (KernelKind::WendlandC4, 2, 2.171239, 2.17124059337),
            (KernelKind::WendlandC4, 3, 2.207940, 2.20794021658),
            (KernelKind::WendlandC6, 2, 2.415230, 2.41522945770),
            (KernelKind::WendlandC6, 3, 2.449490, 2.44948974278),
        ];
        for (kernel, dim, swift, exact) in table {
            // ksph h = factor × SWIFT h, support R h = H, so H/h_SWIFT = R · factor.
            let ours = kernel.support_radius() * HConvention::TwiceSigma.factor(kernel, dim).unwrap();
            // The exact values are printed to 12 digits (half a unit: 5e-12).
            assert!(
                (ours - exact).abs() <= 5e-12 + 1e-13 * exact,
                "{kernel:?} d={dim}: {ours} vs {exact}"
            );
            assert!(
                (ours - swift).abs() <= 2e-6,
                "{kernel:?} d={dim}: {ours} vs SWIFT's {swift}"
            );
        }
    }

    #[test]
    fn support_and_ksph_conventions() {
        assert_eq!(HConvention::Ksph.factor(KernelKind::Gaussian, 2).unwrap(), 1.0);
        assert_eq!(HConvention::Support.factor(KernelKind::WendlandC4, 3).unwrap(), 0.5);
        assert_eq!(
            HConvention::Support.factor(KernelKind::QuinticSpline, 3).unwrap(),
            1.0 / 3.0
        );
        assert_eq!("PySPH".parse::<HConvention>().unwrap(), HConvention::Ksph);
        let e = "sph".parse::<HConvention>().unwrap_err();
        assert_eq!(e.input(), Input::Convention);
    }

    #[test]
    fn the_first_bad_value_is_named_by_input_and_row() {
        let nan = f64::NAN;
        let cases: [(Masses, &[f64], Input, usize); 5] = [
            (
                Masses::PerParticle(&[1.0, 0.0, -1.0]),
                &[1.0, 1.0, 1.0],
                Input::Masses,
                1,
            ),
            (
                Masses::PerParticle(&[1.0, 1.0, nan]),
                &[1.0, 1.0, 1.0],
                Input::Masses,
                2,
            ),
            (Masses::One(1.0), &[1.0, nan, 0.0], Input::Densities, 1),
            (Masses::One(1.0), &[-2.0, 1.0, 1.0], Input::Densities, 0),
            (Masses::One(1e-300), &[1.0, 1e300, 1.0], Input::MassesAndDensities, 1),
        ];
        for (m, rho, input, row) in cases {
            let e = volumes(m, rho).unwrap_err();
            assert_eq!((e.input(), e.row()), (input, Some(row)), "{e}");
        }
        let e = HConvention::Ksph
            .to_ksph(&[1.0, 2.0, 0.0], KernelKind::Gaussian, 2)
            .unwrap_err();
        assert_eq!((e.input(), e.row()), (Input::SmoothingLengths, Some(2)));
        let e = HConvention::Support
            .to_ksph(&[1.0, 5e-324], KernelKind::QuinticSpline, 2)
            .unwrap_err();
        assert!(
            matches!(e, ConventionError::ConvertedSmoothingLength { row: 1, .. }),
            "{e}"
        );
    }
}
