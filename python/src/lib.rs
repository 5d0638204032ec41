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
    Ok(())
}
