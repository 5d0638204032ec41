//! `--periodic [AXES]` and `--box LO:HI` of `ksph approx`: the periodic box of a CSV particle
//! file (which has no box of its own), checked before any work, and the library's box errors
//! turned back into the flag or the file's line and column they come from (docs/method.md §11).

use super::csv_input::AXES;
use super::snapshot::Snapshot;
use super::{ApproxArgs, Failure};
use ksph::{Error, ParticleSet, PeriodicBox};

/// `--box LO:HI` as given, for messages.
fn box_flag(args: &ApproxArgs) -> String {
    format!("--box {}", args.periodic_box.as_deref().unwrap_or_default())
}

/// The periodic axes `--periodic` names (`all`, its value when given alone, is every axis).
fn periodic_axes(text: &str, dim: usize, file: &str) -> Result<[bool; 3], Failure> {
    let mut axes = [false; 3];
    if text == "all" {
        axes[..dim].fill(true);
        return Ok(axes);
    }
    for name in text.split(',').map(str::trim) {
        let Some(i) = AXES.iter().position(|a| *a == name) else {
            return Err(Failure(format!(
                "--periodic {text}: unknown axis {name:?} (give the periodic axes among {}, or \
                 --periodic alone for every axis)",
                AXES[..dim].join(", ")
            )));
        };
        if i >= dim {
            return Err(Failure(format!(
                "--periodic {text}: {file} is {dim}-D (axes {}), it has no axis {name}",
                AXES[..dim].join(", ")
            )));
        }
        axes[i] = true;
    }
    Ok(axes)
}

/// One corner of `--box`: `dim` finite numbers.
fn corner(text: &str, which: &str, dim: usize, flag: &str, file: &str) -> Result<Vec<f64>, Failure> {
    let values: Vec<&str> = text.split(',').map(str::trim).collect();
    if values.len() != dim {
        return Err(Failure(format!(
            "{flag}: the {which} corner has {} coordinate{}, but {file} is {dim}-D ({}): give LO:HI \
             with {dim} each, e.g. --box {}:{}",
            values.len(),
            if values.len() == 1 { "" } else { "s" },
            AXES[..dim].join(", "),
            vec!["0"; dim].join(","),
            vec!["1"; dim].join(",")
        )));
    }
    values
        .iter()
        .map(|v| match v.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(Failure(format!(
                "{flag}: {v:?} in the {which} corner is not a finite number"
            ))),
        })
        .collect()
}

/// The box `--periodic` and `--box` ask for, or `None` without `--periodic`.
pub fn parse(args: &ApproxArgs, dim: usize) -> Result<Option<PeriodicBox>, Failure> {
    let Some(axes) = &args.periodic else {
        return Ok(None);
    };
    let file = args.particles.display().to_string();
    let periodic = periodic_axes(axes, dim, &file)?;
    let Some(text) = &args.periodic_box else {
        return Err(Failure(format!(
            "--periodic needs the box: give its corners with --box LO:HI (e.g. --box {}:{}); {file} has no box",
            vec!["0"; dim].join(","),
            vec!["1"; dim].join(",")
        )));
    };
    let flag = box_flag(args);
    let Some((lo, hi)) = text.split_once(':') else {
        return Err(Failure(format!(
            "{flag}: give the lower and upper corners as LO:HI, e.g. --box {}:{}",
            vec!["0"; dim].join(","),
            vec!["1"; dim].join(",")
        )));
    };
    let lo = corner(lo, "lower", dim, &flag, &file)?;
    let hi = corner(hi, "upper", dim, &flag, &file)?;
    let mut lengths = Vec::with_capacity(dim);
    for i in 0..dim {
        if !periodic[i] {
            lengths.push(None);
            continue;
        }
        if hi[i] <= lo[i] {
            return Err(Failure(format!(
                "{flag}: the upper corner is not above the lower one along {} ({} ≤ {})",
                AXES[i], hi[i], lo[i]
            )));
        }
        lengths.push(Some(hi[i] - lo[i]));
    }
    PeriodicBox::with_open_axes(&lo, &lengths)
        .map(Some)
        .map_err(|e| Failure(format!("{flag}: {e}")))
}

/// The particle set in the box, if there is one; a particle outside it is reported at its line
/// and coordinate column.
pub fn apply(
    args: &ApproxArgs,
    file: &Snapshot,
    set: ParticleSet,
    periodic: Option<PeriodicBox>,
) -> Result<ParticleSet, Failure> {
    let Some(b) = periodic else { return Ok(set) };
    set.with_periodic_box(b).map_err(|e| match &e {
        Error::OutsideBox { index, axis, .. } => {
            file.at_cell(*index, &axis.to_string(), format_args!("{e} ({})", box_flag(args)))
        }
        _ => Failure(format!("{}: {e}", box_flag(args))),
    })
}

/// A support larger than half the box, with the flag or line that set the smoothing length;
/// `None` for any other error.
pub fn support_failure(args: &ApproxArgs, file: &Snapshot, e: &Error) -> Option<Failure> {
    let Error::SupportExceedsBox { item, .. } = e else {
        return None;
    };
    let flag = box_flag(args);
    Some(match (args.h, args.neighbours, item) {
        (Some(h), _, _) => Failure(format!("--h {h} {flag}: {e}")),
        (_, Some(n), _) => Failure(format!("--neighbors {n} {flag}: {e}")),
        (_, _, Some(("particle", j))) => file.at_cell(*j, "h", format_args!("{e} ({flag})")),
        _ => Failure(format!("{flag}: {e}")),
    })
}
