//! `--vector [NAME=]U,V[,W]` of `ksph approx`: columns of the particle file grouped into a vector
//! field (docs/method.md §11), whose operators `--derivs` asks for (divergence, curl,
//! gradient-tensor, strain-rate). Checked against the file's fields before any work; every
//! message names the flag as given.

use crate::failure::Failure;
use crate::flags::shared::VectorArgs;
use crate::input::csv_input::AXES;
use crate::input::snapshot::Snapshot;
use ksph::Vector;

/// The vectors the flags name, their components as indices into the file's fields.
pub fn parse(args: &VectorArgs, file: &Snapshot) -> Result<Vec<Vector>, Failure> {
    let path = file.path.display();
    let mut vectors: Vec<Vector> = Vec::new();
    for text in &args.vectors {
        let flag = format!("--vector {text}");
        let (name, list) = match text.split_once('=') {
            Some((name, list)) => (Some(name.trim()), list),
            None => (None, text.as_str()),
        };
        let names: Vec<&str> = list.split(',').map(str::trim).collect();
        if names.len() != file.dim {
            return Err(Failure(format!(
                "{flag}: {} component{}, but {path} is {}-D ({}): give one column per axis, in axis order",
                names.len(),
                if names.len() == 1 { "" } else { "s" },
                file.dim,
                AXES[..file.dim].join(", ")
            )));
        }
        let mut components = Vec::with_capacity(names.len());
        for (axis, component) in names.iter().enumerate() {
            let Some(i) = file.field_names().iter().position(|f| f == component) else {
                return Err(Failure(format!(
                    "{flag}: {path} has no field column {component:?} for the component along {} \
                     (its fields are {})",
                    AXES[axis],
                    quoted(&file.field_names())
                )));
            };
            if let Some(first) = components.iter().position(|&c| c == i) {
                return Err(Failure(format!(
                    "{flag}: the column {component:?} is the component along {} and along {}",
                    AXES[first], AXES[axis]
                )));
            }
            components.push(i);
        }
        let name = match name {
            Some("") => {
                return Err(Failure(format!(
                    "{flag}: the name before '=' is empty (give NAME=U,V or leave out NAME=)"
                )));
            }
            Some(name) => name.to_string(),
            None => names.concat(),
        };
        if vectors.iter().any(|v| v.name() == name) {
            return Err(Failure(format!("{flag}: a vector named {name:?} was given before")));
        }
        vectors.push(Vector::new(name, &components));
    }
    Ok(vectors)
}

fn quoted(names: &[String]) -> String {
    if names.is_empty() {
        return "none".into();
    }
    names.iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(", ")
}
