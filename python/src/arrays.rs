//! The data of the NumPy arrays the Python half hands over (always C-contiguous float64), shared
//! by the approximator and the stencils.

use crate::errors::value_error;
use numpy::{PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::PyResult;
use pyo3::exceptions::PyTypeError;

/// A C-contiguous array's data (the Python half always hands such arrays over).
pub fn contiguous<'a, D: numpy::ndarray::Dimension>(
    name: &str,
    a: &'a numpy::PyReadonlyArray<'_, f64, D>,
) -> PyResult<&'a [f64]> {
    a.as_slice()
        .map_err(|_| PyTypeError::new_err(format!("{name}: expected a C-contiguous float64 array")))
}

/// The fields' data, one slice per field.
pub fn field_slices<'a>(fields: &'a [PyReadonlyArray1<'_, f64>], names: &[String]) -> PyResult<Vec<&'a [f64]>> {
    fields
        .iter()
        .enumerate()
        .map(|(f, a)| contiguous(names.get(f).map_or("fields", String::as_str), a))
        .collect()
}

/// A target array's data, checked to be `(t, dim)`.
pub fn target_slice<'a>(targets: &'a Option<PyReadonlyArray2<'_, f64>>, dim: usize) -> PyResult<Option<&'a [f64]>> {
    match targets {
        None => Ok(None),
        Some(t) => {
            if t.shape()[1] != dim {
                return Err(value_error(
                    "targets",
                    format!("expected shape (t, {dim}) for {dim}-D particles, got {:?}", t.shape()),
                ));
            }
            contiguous("targets", t).map(Some)
        }
    }
}
