//! The output's columns as whole arrays (one per field and derivative, NaN where there is no
//! number), the form the array formats and the pictures take them in, and the unit attributes a
//! derivative column inherits from its field and the coordinates (docs/formats.md, "Units").

use crate::input::snapshot::{AttrValue, Attrs};
use ksph::{Column, Evaluation};

/// One output column: its name (`Density_x`), its derivative degree (0 for the value, 2 for the
/// Laplacian), and one value per target (NaN: not ok, or a part above the order used).
pub struct ColumnData {
    pub name: String,
    pub field: usize,
    pub degree: u32,
    pub values: Vec<f64>,
}

/// The derivative degree of a column (the Laplacian: 2).
pub fn degree(column: Column) -> u32 {
    match column {
        Column::Derivative(a) => a.degree(),
        _ => 2,
    }
}

pub fn column_data(evaluation: &Evaluation, dim: usize, field: usize, field_name: &str, column: Column) -> ColumnData {
    let degree = degree(column);
    let values = column.values(evaluation, dim, field);
    ColumnData {
        name: column.name(field_name),
        field,
        degree,
        values,
    }
}

/// Exponent attributes: a derivative of degree k subtracts k times the coordinates' exponent
/// (SWIFT's `U_L exponent`, …, `a-scale exponent`, `h-scale exponent`; GADGET-4's
/// `length_scaling`, `a_scaling`, …).
fn is_exponent(name: &str) -> bool {
    name.ends_with(" exponent") || (name.ends_with("_scaling") && name != "to_cgs")
}

/// Conversion factors: a derivative divides by the coordinates' factor to the power k (SWIFT's
/// `Conversion factor to …CGS…`, GADGET-4's `to_cgs`).
fn is_factor(name: &str) -> bool {
    name.starts_with("Conversion factor") || name == "to_cgs"
}

/// The unit attributes of a derivative of degree `degree` of a field with attributes `field`,
/// with respect to coordinates with attributes `coords`. Degree 0 keeps the field's unit
/// attributes as they are. Attributes that are not units are dropped (the output describes its
/// datasets itself), and so, for degree > 0, is a conversion factor that the coordinates lack;
/// an exponent they lack is 0 for them.
pub fn derivative_units(field: &Attrs, coords: &Attrs, degree: u32) -> Attrs {
    if degree == 0 {
        return field
            .iter()
            .filter(|(n, _)| is_exponent(n) || is_factor(n) || n == "Expression for physical CGS units")
            .cloned()
            .collect();
    }
    let k = degree as f64;
    let coordinate = |name: &str| coords.iter().find(|(n, _)| n == name).map(|(_, v)| v);
    let first = |v: &AttrValue| match v {
        AttrValue::Float(x) => x.first().copied(),
        AttrValue::Int(x) => x.first().map(|&i| i as f64),
        AttrValue::Text(_) => None,
    };
    let mut out = Vec::new();
    for (name, value) in field {
        let own = first(value);
        let of_coordinates = coordinate(name).and_then(first);
        match (own, of_coordinates) {
            // An exponent the coordinates do not list is 0 for them (GADGET-4 lists only some).
            (Some(f), c) if is_exponent(name) => {
                out.push((name.clone(), AttrValue::Float(vec![f - k * c.unwrap_or(0.0)])))
            }
            (Some(f), Some(c)) if is_factor(name) => {
                out.push((name.clone(), AttrValue::Float(vec![f / c.powi(degree as i32)])))
            }
            _ => {
                if name == "Expression for physical CGS units"
                    && let (AttrValue::Text(f), Some(AttrValue::Text(c))) = (value, coordinate(name))
                {
                    out.push((name.clone(), AttrValue::Text(format!("({f}) / ({c})^{degree}"))));
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn attrs(pairs: &[(&str, f64)]) -> Attrs {
        pairs
            .iter()
            .map(|(n, v)| (n.to_string(), AttrValue::Float(vec![*v])))
            .collect()
    }

    #[test]
    fn swift_density_gradient_units() {
        // Densities: U_M U_L^-3 a^-3, factor 6.8e-31; coordinates: U_L a, factor 3.1e24 (Mpc).
        let rho = attrs(&[
            ("U_M exponent", 1.0),
            ("U_L exponent", -3.0),
            ("a-scale exponent", -3.0),
            (
                "Conversion factor to CGS (not including cosmological corrections)",
                6.8e-31,
            ),
        ]);
        let x = attrs(&[
            ("U_M exponent", 0.0),
            ("U_L exponent", 1.0),
            ("a-scale exponent", 1.0),
            (
                "Conversion factor to CGS (not including cosmological corrections)",
                3.1e24,
            ),
        ]);
        let d = derivative_units(&rho, &x, 1);
        let get = |n: &str| match &d.iter().find(|(m, _)| m == n).unwrap().1 {
            AttrValue::Float(v) => v[0],
            _ => panic!(),
        };
        assert_eq!(get("U_L exponent"), -4.0);
        assert_eq!(get("U_M exponent"), 1.0);
        assert_eq!(get("a-scale exponent"), -4.0);
        assert_eq!(
            get("Conversion factor to CGS (not including cosmological corrections)"),
            6.8e-31 / 3.1e24
        );
        assert_eq!(derivative_units(&rho, &x, 0), rho);
        let mut with_other = rho.clone();
        with_other.push(("Description".into(), AttrValue::Text("density".into())));
        assert_eq!(derivative_units(&with_other, &x, 0), rho, "not a unit attribute");
    }
}
