//! HDF5 output: the run's attributes on the root group (kernel, order, method, smoothing, the
//! h convention, the source, the status counts and codes), the source's `/Header` and `/Units`
//! carried over, and one group with the target coordinates, one dataset per output column named
//! as in the CSV (with unit attributes derived from the field's and the coordinates'), `rcond`,
//! `status` and `order_used`. A grid's datasets have the grid's shape and the group has its
//! axes' cell centres and the slices as attributes.

use super::columns::derivative_units;
use super::results::{Results, status_code, status_legend};
use crate::input::snapshot::{AttrValue, Attrs};
use hdf5::Location;
use hdf5::types::VarLenUnicode;
use std::path::Path;

fn text(s: &str) -> hdf5::Result<VarLenUnicode> {
    s.parse::<VarLenUnicode>()
        .map_err(|e| hdf5::Error::from(e.to_string().as_str()))
}

fn set_text(at: &Location, name: &str, value: &str) -> hdf5::Result<()> {
    at.new_attr::<VarLenUnicode>().create(name)?.write_scalar(&text(value)?)
}

fn set_numbers(at: &Location, name: &str, values: &[f64]) -> hdf5::Result<()> {
    if values.len() == 1 {
        at.new_attr::<f64>().create(name)?.write_scalar(&values[0])
    } else {
        at.new_attr::<f64>().shape(values.len()).create(name)?.write_raw(values)
    }
}

fn set_attrs(at: &Location, attrs: &Attrs) -> hdf5::Result<()> {
    for (name, value) in attrs {
        match value {
            AttrValue::Float(v) => set_numbers(at, name, v)?,
            AttrValue::Int(v) if v.len() == 1 => at.new_attr::<i64>().create(name.as_str())?.write_scalar(&v[0])?,
            AttrValue::Int(v) => at
                .new_attr::<i64>()
                .shape(v.len())
                .create(name.as_str())?
                .write_raw(v)?,
            AttrValue::Text(t) => set_text(at, name, t)?,
        }
    }
    Ok(())
}

pub fn write(path: &Path, r: &Results) -> hdf5::Result<()> {
    let file = hdf5::File::create(path)?;
    for (key, value) in &r.info.pairs {
        set_text(&file, key, value)?;
    }
    set_text(&file, "status_codes", &status_legend())?;
    set_text(&file, "no_data", "NaN where status is not 0 (ok)")?;
    let s = r.snapshot;
    if !s.header.is_empty() {
        let header = file.create_group("Header")?;
        set_attrs(&header, &s.header)?;
    }
    if !s.units.is_empty() {
        let units = file.create_group("Units")?;
        set_attrs(&units, &s.units)?;
    }

    let group = file.create_group(&r.group_name())?;
    let shape = match r.grid {
        Some(g) => g.array_shape(),
        None => vec![r.evaluation.len()],
    };
    match r.grid {
        Some(g) => {
            for (a, centres) in g.axis_centres() {
                let name = ["x", "y", "z"][a];
                let d = group.new_dataset_builder().with_data(&centres).create(name)?;
                set_attrs(&d, &s.coordinate_units)?;
                set_text(&d, "Description", &format!("{name} of the grid's cell centres"))?;
            }
            for &(a, v) in &g.slices {
                set_numbers(&group, &format!("slice_{}", ["x", "y", "z"][a]), &[v])?;
            }
            set_text(
                &group,
                "points",
                "cell centres; datasets are C order, the last grid axis slowest",
            )?;
        }
        None => {
            let coords = ndarray::ArrayView2::from_shape((r.evaluation.len(), r.dim), r.targets)
                .map_err(|e| hdf5::Error::from(e.to_string().as_str()))?;
            let d = group.new_dataset_builder().with_data(coords).create("Coordinates")?;
            set_attrs(&d, &s.coordinate_units)?;
        }
    }
    fn view<'v>(shape: &[usize], values: &'v [f64]) -> hdf5::Result<ndarray::ArrayViewD<'v, f64>> {
        ndarray::ArrayViewD::from_shape(ndarray::IxDyn(shape), values)
            .map_err(|e| hdf5::Error::from(e.to_string().as_str()))
    }

    for column in r.data().chain(r.estimates()) {
        let d = group
            .new_dataset_builder()
            .with_data(view(&shape, &column.values)?)
            .create(column.name.as_str())?;
        let field = &s.fields[column.field];
        set_attrs(&d, &derivative_units(&field.units, &s.coordinate_units, column.degree))?;
        set_text(
            &d,
            "Description",
            &format!(
                "{} of {} ({}), by ksph",
                column_description(&column.name, &field.name),
                field.name,
                field.source
            ),
        )?;
    }
    let n = r.evaluation.len();
    let rcond: Vec<f64> = (0..n).map(|t| r.evaluation.rcond(t).unwrap_or(f64::NAN)).collect();
    group
        .new_dataset_builder()
        .with_data(view(&shape, &rcond)?)
        .create("rcond")?;
    let status: Vec<u8> = (0..n).map(|t| status_code(r.evaluation.status(t))).collect();
    let st = ndarray::ArrayD::from_shape_vec(ndarray::IxDyn(&shape), status)
        .map_err(|e| hdf5::Error::from(e.to_string().as_str()))?;
    let d = group.new_dataset_builder().with_data(&st).create("status")?;
    set_text(&d, "codes", &status_legend())?;
    if (0..n).any(|t| r.evaluation.lambda(t).is_some()) {
        let lambda: Vec<f64> = (0..n).map(|t| r.evaluation.lambda(t).unwrap_or(f64::NAN)).collect();
        group
            .new_dataset_builder()
            .with_data(view(&shape, &lambda)?)
            .create("lambda")?;
    }
    if let Some(ratio) = r.fit_ratios() {
        group
            .new_dataset_builder()
            .with_data(view(&shape, &ratio)?)
            .create("fit_ratio")?;
    }
    if r.extra.h_used {
        let h: Vec<f64> = (0..n).map(|t| r.evaluation.scale(t)).collect();
        group
            .new_dataset_builder()
            .with_data(view(&shape, &h)?)
            .create("h_used")?;
    }
    if r.extra.order_used {
        let used: Vec<u32> = (0..n).map(|t| r.evaluation.order_used(t)).collect();
        let used = ndarray::ArrayD::from_shape_vec(ndarray::IxDyn(&shape), used)
            .map_err(|e| hdf5::Error::from(e.to_string().as_str()))?;
        group.new_dataset_builder().with_data(&used).create("order_used")?;
    }
    // Flushed here, where a failure (a full disk) is reported: closing with `group` still open
    // leaves the flush to its drop, which would swallow the error.
    file.flush()?;
    drop(group);
    file.close()
}

/// `the value`, `∂/∂x`, `∂²/∂x∂y`, `∂²/∂x²`, `the Laplacian`: what a column holds.
fn column_description(column: &str, field: &str) -> String {
    if let Some(of) = column.strip_suffix(super::csv::ERR) {
        return format!("the error estimate (docs/method.md §12) of {}", column_description(of, field));
    }
    const SUPERSCRIPT: [&str; 10] = ["⁰", "¹", "²", "³", "⁴", "⁵", "⁶", "⁷", "⁸", "⁹"];
    let power = |k: usize| {
        if k == 1 {
            String::new()
        } else {
            k.to_string()
                .chars()
                .map(|d| SUPERSCRIPT[d as usize - '0' as usize])
                .collect()
        }
    };
    match column.strip_prefix(field).and_then(|s| s.strip_prefix('_')) {
        None => "the value".into(),
        Some("laplacian") => "the Laplacian".into(),
        Some(letters) => {
            let mut denominator = String::new();
            for axis in ['x', 'y', 'z'] {
                let k = letters.chars().filter(|&c| c == axis).count();
                if k > 0 {
                    denominator += &format!("∂{axis}{}", power(k));
                }
            }
            format!("the derivative ∂{}/{denominator}", power(letters.chars().count()))
        }
    }
}
