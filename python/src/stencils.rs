//! `ksph._ksph.Stencils`: the library's `Stencils` (weights factored once per target), applied to
//! fields with the GIL released, and exported as the three CSR arrays of one derivative or of
//! the Laplacian (`Stencils::to_csr`), which the Python half hands to `scipy.sparse`.

use crate::arrays::field_slices;
use crate::errors::{input_error, value_error};
use crate::output::{Columns, derivative_names, status_code};
use crate::threads::Threads;
use ksph::{Column, MultiIndex, Quantity, Stencils};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::time::Instant;

#[pyclass(frozen, name = "Stencils", module = "ksph._ksph")]
pub struct NativeStencils {
    stencils: Stencils,
    dim: usize,
    threads: Threads,
}

impl NativeStencils {
    pub fn new(stencils: Stencils, dim: usize, threads: Threads) -> NativeStencils {
        NativeStencils { stencils, dim, threads }
    }
}

/// `value`, a derivative's letters or `laplacian` as a CSR column.
fn column(name: &str, dim: usize) -> PyResult<Column> {
    let bad = |why: String| value_error("derivative", format!("{name:?}: {why}"));
    match name.parse::<Quantity>().map_err(|e| bad(e.to_string()))? {
        Quantity::Laplacian => Ok(Column::Laplacian),
        Quantity::Derivative(a) => {
            // Letters naming an axis the particles do not have (z in 2-D).
            MultiIndex::from_letters(&a.letters(), dim).map_err(|e| bad(e.to_string()))?;
            Ok(Column::Derivative(a))
        }
        q => Err(bad(format!(
            "{} stands for several derivatives; name one (x, xy, …) or laplacian",
            q.name()
        ))),
    }
}

#[pymethods]
impl NativeStencils {
    fn __len__(&self) -> usize {
        self.stencils.len()
    }

    #[getter]
    fn n_particles(&self) -> usize {
        self.stencils.n_particles()
    }

    #[getter]
    fn dim(&self) -> usize {
        self.dim
    }

    #[getter]
    fn derivatives(&self) -> Vec<String> {
        derivative_names(self.stencils.derivatives())
    }

    #[getter]
    fn stored_weights(&self) -> usize {
        self.stencils.stored_weights()
    }

    /// Per target: status code, rcond (NaN for plain SPH) and neighbour count (0 for a failed
    /// target, whose weights are not kept).
    fn outcomes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let n = self.stencils.len();
        let d = PyDict::new(py);
        let outcomes: Vec<_> = (0..n).map(|t| self.stencils.outcome(t)).collect();
        let status: Vec<u8> = outcomes.iter().map(|o| status_code(o.status)).collect();
        let rcond: Vec<f64> = outcomes.iter().map(|o| o.rcond.unwrap_or(f64::NAN)).collect();
        let counts: Vec<i64> = (0..n)
            .map(|t| self.stencils.weights(t).map_or(0, |(nb, _)| nb.len() as i64))
            .collect();
        d.set_item("status", PyArray1::from_vec(py, status))?;
        d.set_item("rcond", PyArray1::from_vec(py, rcond))?;
        d.set_item("neighbors", PyArray1::from_vec(py, counts))?;
        Ok(d)
    }

    /// `D^α f` of every field at every target, as `Approximator.evaluate` returns it.
    fn apply<'py>(
        &self,
        py: Python<'py>,
        fields: Vec<PyReadonlyArray1<'py, f64>>,
        names: Vec<String>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let slices = field_slices(&fields, &names)?;
        let columns = py.detach(|| {
            self.threads.run(|| {
                let start = Instant::now();
                let eval = self.stencils.apply(&slices)?;
                Ok(Columns::new(eval, start.elapsed().as_secs_f64()))
            })
        });
        columns.map_err(|e| input_error(&e, &names))?.into_dict(py)
    }

    /// The neighbours of target `t` and its weights `(derivatives, neighbours)`, or `None` when
    /// the target failed.
    #[allow(clippy::type_complexity)]
    fn weights<'py>(
        &self,
        py: Python<'py>,
        t: usize,
    ) -> PyResult<Option<(Bound<'py, PyArray1<i64>>, Bound<'py, numpy::PyArray2<f64>>)>> {
        if t >= self.stencils.len() {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                "target {t} is out of range: there are {} targets",
                self.stencils.len()
            )));
        }
        let Some((nbrs, w)) = self.stencils.weights(t) else {
            return Ok(None);
        };
        let idx: Vec<i64> = nbrs.iter().map(|&j| i64::from(j)).collect();
        let rows = self.stencils.derivatives().len();
        let w = PyArray1::from_vec(py, w.to_vec()).reshape([rows, nbrs.len()])?;
        Ok(Some((PyArray1::from_vec(py, idx), w)))
    }

    /// The CSR arrays `(data, indices, indptr, (rows, columns))` of one derivative or the
    /// Laplacian. A failed target's row is empty, or with `nan_rows` holds one NaN (in column 0),
    /// so that its product with any field is NaN rather than a 0 that looks like a result.
    #[allow(clippy::type_complexity)]
    fn csr<'py>(
        &self,
        py: Python<'py>,
        derivative: &str,
        nan_rows: bool,
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<i64>>,
        Bound<'py, PyArray1<i64>>,
        (usize, usize),
    )> {
        let column = column(derivative, self.dim)?;
        let csr = py
            .detach(|| self.stencils.to_csr(column, self.dim))
            .map_err(|e| value_error("derivative", e))?;
        let shape = (csr.nrows(), csr.ncols());
        let (offsets, cols, vals) = csr.disassemble();
        let (data, indices, indptr) = if nan_rows && shape.1 > 0 {
            let mut data = Vec::with_capacity(vals.len());
            let mut indices = Vec::with_capacity(cols.len());
            let mut indptr = Vec::with_capacity(offsets.len());
            indptr.push(0i64);
            for t in 0..shape.0 {
                if self.stencils.outcome(t).status.is_ok() {
                    data.extend_from_slice(&vals[offsets[t]..offsets[t + 1]]);
                    indices.extend(cols[offsets[t]..offsets[t + 1]].iter().map(|&j| j as i64));
                } else {
                    data.push(f64::NAN);
                    indices.push(0);
                }
                indptr.push(indices.len() as i64);
            }
            (data, indices, indptr)
        } else {
            (
                vals,
                cols.into_iter().map(|j| j as i64).collect(),
                offsets.into_iter().map(|o| o as i64).collect(),
            )
        };
        Ok((
            PyArray1::from_vec(py, data),
            PyArray1::from_vec(py, indices),
            PyArray1::from_vec(py, indptr),
            shape,
        ))
    }
}
