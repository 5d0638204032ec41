//! The reproduction audit (`ksph::audit`, docs/method.md §3) as a Python dict: the verdict and
//! summary numbers, one entry per monomial, and per-target NumPy arrays.

use crate::output::status_code;
use ksph::audit::Audit;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

fn array<'py, T: numpy::Element>(py: Python<'py>, v: Vec<T>) -> Bound<'py, PyArray1<T>> {
    PyArray1::from_vec(py, v)
}

pub fn to_dict<'py>(py: Python<'py>, a: &Audit) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let dim = a.dim;
    let verdict = a.verdict();
    d.set_item("verdict", verdict.name())?;
    d.set_item("passed", verdict.passed())?;
    d.set_item("passed_everywhere", verdict.passed_everywhere())?;
    d.set_item("dim", dim)?;
    d.set_item("kernel", a.kernel.name())?;
    d.set_item("order", a.order)?;
    d.set_item("degree", a.degree)?;
    d.set_item("unknowns", a.unknowns)?;
    d.set_item("mu2", a.mu2)?;
    d.set_item("constant", a.constant)?;
    let derivatives: Vec<String> = a.derivatives.iter().map(|m| m.to_string()).collect();
    d.set_item("derivatives", derivatives.clone())?;
    d.set_item("checked_targets", a.checked_targets())?;
    d.set_item("unchecked_targets", a.unchecked_targets())?;
    d.set_item("failed_targets", a.failed_targets())?;
    d.set_item("max_scaled_error", a.max_scaled_error())?;
    d.set_item("max_observed_constant", a.max_observed_constant())?;
    let counts = PyDict::new(py);
    for (s, n) in a.status_counts() {
        counts.set_item(s.name(), n)?;
    }
    d.set_item("status_counts", counts)?;

    let monomials = PyList::empty(py);
    for m in &a.per_monomial {
        let entry = PyDict::new(py);
        entry.set_item("monomial", m.monomial.to_string())?;
        entry.set_item("degree", m.monomial.degree())?;
        entry.set_item("reproduced", m.reproduced)?;
        let errors = PyDict::new(py);
        for (name, e) in derivatives.iter().zip(&m.errors) {
            errors.set_item(name, *e)?;
        }
        entry.set_item("errors", errors)?;
        entry.set_item("max_error", m.max())?;
        entry.set_item("worst_target", m.worst_target)?;
        monomials.append(entry)?;
    }
    d.set_item("per_monomial", monomials)?;

    let t = &a.targets;
    let n = t.len();
    let targets = PyDict::new(py);
    let position: Vec<f64> = t.iter().flat_map(|r| r.position[..dim].to_vec()).collect();
    targets.set_item("position", array(py, position).reshape([n, dim])?)?;
    targets.set_item("status", array(py, t.iter().map(|r| status_code(r.status)).collect()))?;
    targets.set_item("rcond", array(py, t.iter().map(|r| r.rcond).collect()))?;
    targets.set_item("neighbors", array(py, t.iter().map(|r| r.neighbours as i64).collect()))?;
    targets.set_item("scale", array(py, t.iter().map(|r| r.scale).collect()))?;
    targets.set_item(
        "max_scaled_error",
        array(py, t.iter().map(|r| r.max_scaled_error).collect()),
    )?;
    targets.set_item("tolerance", array(py, t.iter().map(|r| r.tolerance).collect()))?;
    targets.set_item(
        "observed_constant",
        array(py, t.iter().map(|r| r.observed_constant()).collect()),
    )?;
    targets.set_item("paths_agree", array(py, t.iter().map(|r| r.paths_agree).collect()))?;
    targets.set_item("failed", array(py, t.iter().map(|r| r.failed()).collect()))?;
    let moments = PyDict::new(py);
    moments.set_item("zeroth", array(py, t.iter().map(|r| r.moments.zeroth).collect()))?;
    let first: Vec<f64> = t.iter().flat_map(|r| r.moments.first[..dim].to_vec()).collect();
    moments.set_item("first", array(py, first).reshape([n, dim])?)?;
    let second: Vec<f64> = t
        .iter()
        .flat_map(|r| {
            r.moments.second[..dim]
                .iter()
                .flat_map(|row| row[..dim].to_vec())
                .collect::<Vec<_>>()
        })
        .collect();
    moments.set_item("second", array(py, second).reshape([n, dim, dim])?)?;
    moments.set_item(
        "second_defect",
        array(py, t.iter().map(|r| r.moments.second_defect(a.mu2, dim)).collect()),
    )?;
    targets.set_item("moments", moments)?;
    d.set_item("targets", targets)?;
    Ok(d)
}
