//! The library's errors as Python exceptions that name the argument they are about. The
//! library's own message already names the row (`coordinate y of particle 3 is nan, …`); the
//! prefix adds which argument the row is in (`positions: …`, `fields['rho']: …`).

use ksph::Error;
use pyo3::PyErr;
use pyo3::exceptions::PyValueError;

/// `ValueError("{argument}: {message}")`.
pub fn value_error(argument: &str, e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("{argument}: {e}"))
}

/// An error of `Approximator::new` (or of the request), with the argument it comes from.
pub fn config_error(e: &Error) -> PyErr {
    let argument = match e {
        Error::UnknownKernel { .. } => "kernel",
        Error::OrderAboveSmoothness { .. } => "order, kernel",
        Error::OrderTooHigh { .. } => "order",
        Error::TooFewNeighboursRequested { .. } => "neighbors",
        Error::BadSmoothingLength { .. } => "h",
        Error::MissingSmoothingLengths => "smoothing_lengths",
        Error::BadThreshold { .. } => "rcond_min",
        Error::BadLambdaThreshold { .. } => "lambda_max",
        Error::BadDerivative { .. } | Error::UnknownQuantity { .. } | Error::OrderBelowRequest { .. } => "derivs",
        _ => "ksph",
    };
    value_error(argument, e)
}

/// An error about the fields or the targets of an evaluation: a field's error names it by its
/// Python name (`fields['rho']`, `fields[:, 2]`) instead of the library's number.
pub fn input_error(e: &Error, field_names: &[String]) -> PyErr {
    match e {
        Error::NonFinite {
            what,
            item: "particle",
            index,
            value,
        } => {
            if let Some(f) = field_number(what, "the value of field ") {
                let name = field_name(field_names, f);
                return value_error(
                    &name,
                    format!("the value at particle {index} is {value}, which is not finite"),
                );
            }
            value_error("fields", e)
        }
        Error::Length { what, expected, found } => match field_number(what, "field ") {
            Some(f) => value_error(
                &field_name(field_names, f),
                format!("{found} values, expected one per particle ({expected})"),
            ),
            None => value_error("fields", e),
        },
        Error::NonFinite { item: "target", .. } | Error::TargetDimension { .. } => value_error("targets", e),
        _ => value_error("ksph", e),
    }
}

fn field_number(what: &str, prefix: &str) -> Option<usize> {
    what.strip_prefix(prefix)?.parse().ok()
}

fn field_name(names: &[String], f: usize) -> String {
    names.get(f).cloned().unwrap_or_else(|| format!("fields[{f}]"))
}
