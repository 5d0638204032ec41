//! The library's errors as Python exceptions that name the argument they are about. The
//! library's message is complete (`coordinate y of particle 3 is nan, …`) and
//! `Error::parameter` says what it is about; [`ARGUMENTS`] gives that parameter's Python name,
//! the prefix of the message (`positions: …`, `rcond_min: …`). A field's error names the field
//! by its Python name (`fields['rho']`) instead of the library's number.

use ksph::{Error, Param};
use pyo3::PyErr;
use pyo3::exceptions::PyValueError;

/// The one table from the library's parameters to the arguments of `ksph.Approximator` and its
/// methods. Parameters the package does not take (the backend, the box, …) are named `ksph`.
const ARGUMENTS: &[(Param, &str)] = &[
    (Param::Kernel, "kernel"),
    (Param::Order, "order"),
    (Param::SmoothingLength, "h"),
    (Param::Neighbours, "neighbors"),
    (Param::Method, "method"),
    (Param::RcondMin, "rcond_min"),
    (Param::LambdaMax, "lambda_max"),
    (Param::Amplification, "amplification"),
    (Param::FitRatioMax, "fit_ratio_max"),
    (Param::Derivatives, "derivs"),
    (Param::Refine, "refine"),
    (Param::Fallback, "fallback"),
    (Param::Positions, "positions"),
    (Param::Volumes, "volumes"),
    (Param::SmoothingLengths, "smoothing_lengths"),
    (Param::Fields, "fields"),
    (Param::Targets, "targets"),
];

/// The Python argument `param` is, `ksph` for those the package does not take.
fn argument(param: Option<Param>) -> &'static str {
    ARGUMENTS
        .iter()
        .find(|(p, _)| Some(*p) == param)
        .map_or("ksph", |&(_, name)| name)
}

/// `ValueError("{argument}: {message}")`.
pub fn value_error(argument: &str, e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("{argument}: {e}"))
}

/// Any error of the library, prefixed by the argument it is about.
pub fn error(e: &Error) -> PyErr {
    value_error(argument(e.parameter()), e)
}

/// An error of an evaluation, where the fields are named `field_names` (`fields['rho']`,
/// `fields[:, 2]`; `fields` for one array).
pub fn input_error(e: &Error, field_names: &[String]) -> PyErr {
    match e {
        Error::NonFinite { what, index, value, .. } if e.parameter() == Some(Param::Fields) => {
            match field_number(what, "the value of field ") {
                Some(f) => value_error(
                    &field_name(field_names, f),
                    format!("the value at particle {index} is {value}, which is not finite"),
                ),
                None => error(e),
            }
        }
        Error::Length { what, expected, found } if e.parameter() == Some(Param::Fields) => {
            match field_number(what, "field ") {
                Some(f) => value_error(
                    &field_name(field_names, f),
                    format!("{found} values, expected one per particle ({expected})"),
                ),
                None => error(e),
            }
        }
        _ => error(e),
    }
}

fn field_number(what: &str, prefix: &str) -> Option<usize> {
    what.strip_prefix(prefix)?.parse().ok()
}

fn field_name(names: &[String], f: usize) -> String {
    names.get(f).cloned().unwrap_or_else(|| format!("fields[{f}]"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_names_each_parameter_once() {
        for (i, (p, _)) in ARGUMENTS.iter().enumerate() {
            assert!(Param::ALL.contains(p));
            assert!(ARGUMENTS[i + 1..].iter().all(|(q, _)| q != p), "{p:?} twice");
        }
    }
}
