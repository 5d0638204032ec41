//! An `Evaluation` as NumPy arrays: every kept derivative of every field at every target, NaN
//! wherever the library has no number (a target that is not ok, a derivative above the order a
//! fallback solved at), and per target the status code, rcond (NaN for plain SPH), the
//! amplification indicator (NaN unless asked for), order used,
//! neighbour count and scaling length. The values are the evaluation's own storage and the
//! per-target arrays are filled with the GIL released; both are handed to NumPy without a copy.

use ksph::{Evaluation, Status};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::time::Instant;

/// The per-target arrays of one evaluation, in Rust memory.
pub struct Columns {
    targets: usize,
    fields: usize,
    derivatives: Vec<String>,
    /// `values[(t · fields + f) · derivatives + i]`.
    values: Vec<f64>,
    /// The error estimates, laid out like `values` (NaN where there is none).
    error_estimate: Vec<f64>,
    /// The fit ratio per target (NaN where there is none).
    fit_ratio: Vec<f64>,
    status: Vec<u8>,
    rcond: Vec<f64>,
    /// The amplification indicator `Λ̂` (NaN where it was not computed or no weights exist).
    lambda: Vec<f64>,
    order_used: Vec<i64>,
    neighbours: Vec<i64>,
    scale: Vec<f64>,
    /// Seconds spent in the library's own calls, `Approximator::new` + `evaluate` (for the
    /// overhead measurement of the benchmark).
    seconds: f64,
    /// Seconds spent copying the evaluation out (part of the binding's overhead).
    copy_seconds: f64,
    /// The threads of the pool the call ran on (for the tests of `threads=`).
    threads: usize,
}

/// The number of a status in `STATUS_NAMES` (`Status::ALL` order).
pub fn status_code(s: Status) -> u8 {
    Status::ALL.iter().position(|&a| a == s).unwrap_or(Status::ALL.len()) as u8
}

/// The name of a derivative as Python sees it: `value`, `x`, `xy`, …
pub fn derivative_names(eval_derivatives: &[ksph::MultiIndex]) -> Vec<String> {
    eval_derivatives.iter().map(|a| a.to_string()).collect()
}

impl Columns {
    /// Takes `eval`'s numbers (its own storage, NaN where it has none: no copy of the values)
    /// and copies out the per-target arrays.
    pub fn new(eval: Evaluation, seconds: f64) -> Columns {
        let (targets, fields) = (eval.len(), eval.n_fields());
        let start = Instant::now();
        let mut status = Vec::with_capacity(targets);
        let mut rcond = Vec::with_capacity(targets);
        let mut lambda = Vec::with_capacity(targets);
        let mut fit_ratio = Vec::with_capacity(targets);
        let mut order_used = Vec::with_capacity(targets);
        let mut neighbours = Vec::with_capacity(targets);
        let mut scale = Vec::with_capacity(targets);
        for t in 0..targets {
            status.push(status_code(eval.status(t)));
            rcond.push(eval.rcond(t).unwrap_or(f64::NAN));
            lambda.push(eval.lambda(t).unwrap_or(f64::NAN));
            fit_ratio.push(eval.fit_ratio(t).unwrap_or(f64::NAN));
            order_used.push(i64::from(eval.order_used(t)));
            neighbours.push(eval.neighbour_count(t) as i64);
            scale.push(eval.scale(t));
        }
        let derivatives = derivative_names(eval.derivatives());
        let error_estimate = eval.error_estimates();
        Columns {
            targets,
            fields,
            derivatives,
            values: eval.into_values(),
            error_estimate,
            fit_ratio,
            status,
            rcond,
            lambda,
            order_used,
            neighbours,
            scale,
            seconds,
            copy_seconds: 0.0,
            threads: rayon::current_num_threads(),
        }
        .copied_in(start)
    }

    fn copied_in(mut self, start: Instant) -> Columns {
        self.copy_seconds = start.elapsed().as_secs_f64();
        self
    }

    /// The arrays as a dict (`values` of shape `(targets, fields, derivatives)`).
    pub fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let d = PyDict::new(py);
        let shape = [self.targets, self.fields, self.derivatives.len()];
        d.set_item("values", PyArray1::from_vec(py, self.values).reshape(shape)?)?;
        d.set_item("status", PyArray1::from_vec(py, self.status))?;
        d.set_item("rcond", PyArray1::from_vec(py, self.rcond))?;
        d.set_item("error_estimate", PyArray1::from_vec(py, self.error_estimate).reshape(shape)?)?;
        d.set_item("amplification", PyArray1::from_vec(py, self.lambda))?;
        d.set_item("fit_ratio", PyArray1::from_vec(py, self.fit_ratio))?;
        d.set_item("order_used", PyArray1::from_vec(py, self.order_used))?;
        d.set_item("neighbors", PyArray1::from_vec(py, self.neighbours))?;
        d.set_item("scale", PyArray1::from_vec(py, self.scale))?;
        d.set_item("derivatives", self.derivatives)?;
        d.set_item("seconds", self.seconds)?;
        d.set_item("copy_seconds", self.copy_seconds)?;
        d.set_item("threads", self.threads)?;
        Ok(d)
    }
}
