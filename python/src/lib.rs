//! The native half of the Python package `ksph` (module `ksph._ksph`): thin pyo3 classes over the
//! library's `Approximator`, `Stencils` and audit. The Python half (`ksph/`) checks and converts
//! the arguments (shapes, dtypes, one C-contiguous float64 array each) and builds the friendly
//! result objects; this half turns the library's errors into `ValueError`s naming the argument,
//! runs the library with the GIL released (on a pinned rayon pool if `threads` was given) and
//! hands the results back as NumPy arrays, NaN wherever the library has no number.
//!
//! Not for direct use: `import ksph` is the API (`help(ksph)`).

mod approximator;
mod arrays;
mod audit;
mod errors;
mod output;
mod stencils;
mod threads;

use pyo3::prelude::*;

/// The factor that turns a smoothing length stored in `convention` (`swift`, `gadget`, `pysph`,
/// `ksph`) into ksph's `h` for `kernel` in `dim` dimensions (`ksph::conventions::HConvention::factor`).
#[pyfunction]
fn h_factor(convention: &str, kernel: &str, dim: usize) -> PyResult<f64> {
    let c: ksph::conventions::HConvention = convention.parse().map_err(|e| errors::convention_error(&e))?;
    let kind: ksph::KernelKind = kernel.parse().map_err(|e| errors::error(&e))?;
    c.factor(kind, dim).map_err(|e| errors::error(&e))
}

#[pymodule]
fn _ksph(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<approximator::NativeApproximator>()?;
    m.add_class::<stencils::NativeStencils>()?;
    m.add("KERNELS", ksph::KernelKind::names())?;
    let smoothness: Vec<Option<u32>> = ksph::KernelKind::ALL.iter().map(|k| k.smoothness()).collect();
    m.add("KERNEL_SMOOTHNESS", smoothness)?;
    m.add("STATUS_NAMES", ksph::Status::ALL.map(ksph::Status::name).to_vec())?;
    m.add("DEFAULT_RCOND_MIN", ksph::system::DEFAULT_RCOND_MIN)?;
    m.add("MAX_ORDER", ksph::approximator::MAX_ORDER)?;
    m.add("VERSION", env!("CARGO_PKG_VERSION"))?;
    let adaptive = match ksph::Support::adaptive() {
        ksph::Support::Adaptive { growth, max_factor } => (growth, max_factor),
        // `Support` may grow (it is non-exhaustive); `adaptive()` is documented as this variant.
        _ => (f64::NAN, f64::NAN),
    };
    m.add("ADAPTIVE_SUPPORT", adaptive)?;
    let codes: Vec<&str> = ksph::conventions::CODES.iter().map(|(n, _)| *n).collect();
    m.add("CONVENTIONS", codes)?;
    m.add_function(wrap_pyfunction!(h_factor, m)?)?;
    Ok(())
}
