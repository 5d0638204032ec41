//! `--periodic [AXES]`, `--box LO:HI` and `--no-periodic` of `ksph approx`: the periodic box,
//! from the flags or from a snapshot's header (SWIFT's `InitialConditions:periodic`, GADGET's
//! `PERIODIC`, with `BoxSize`), checked before any work, and the library's box errors turned back
//! into the flag, header or line and column they come from (docs/method.md §11).

use crate::failure::Failure;
use crate::flags::shared::{BoxArgs, KernelArgs};
use crate::input::csv_input::AXES;
use crate::input::snapshot::Snapshot;
use ksph::{Error, ParticleSet, PeriodicBox};

/// The periodic box of a run and where it came from, for messages and the output's attributes.
pub struct BoxChoice {
    pub periodic: PeriodicBox,
    /// `--box 0,0:1,1`, or `the header's periodic box (BoxSize 1, 0.8) of snap.hdf5`.
    pub source: String,
    /// The box's range per axis where it has one (every axis of `--box`, the header's `[0, L]`),
    /// so that `--grid` spans the box, not the particles' bounding box.
    pub extent: Vec<Option<(f64, f64)>>,
}

/// `--box LO:HI` as given, for messages.
fn box_flag(args: &BoxArgs) -> String {
    format!("--box {}", args.periodic_box.as_deref().unwrap_or_default())
}

/// The header's box as a source, for messages.
fn header_source(file: &Snapshot, size: &[f64]) -> String {
    let size: Vec<String> = size.iter().map(|v| v.to_string()).collect();
    format!(
        "the header's periodic box of {}, BoxSize {}; --no-periodic treats it as open",
        file.path.display(),
        size.join(", ")
    )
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

/// The box of the run: `--periodic` with `--box`, or `--periodic` alone on a snapshot whose header
/// gives `BoxSize` (origin 0), or, with no flag, the header's box where the header says it is
/// periodic; `None` with `--no-periodic`, for an open box, or when the header gives no size (the
/// note says so).
pub fn parse(args: &BoxArgs, input: &Snapshot) -> Result<Option<BoxChoice>, Failure> {
    let dim = input.dim;
    let file = input.path.display().to_string();
    let header_box = input.box_size.as_deref().filter(|b| b.len() == dim);
    if args.no_periodic {
        return Ok(None);
    }
    // Without `--periodic`, the header's word decides, for every axis.
    let from_header = args.periodic.is_none();
    if from_header && input.periodic != Some(true) {
        return Ok(None);
    }
    let periodic = match &args.periodic {
        Some(axes) => periodic_axes(axes, dim, &file)?,
        None => [0, 1, 2].map(|i| i < dim),
    };
    let Some(text) = &args.periodic_box else {
        let Some(size) = header_box else {
            if from_header {
                eprintln!(
                    "ksph: note: the header of {file} says the box is periodic but gives no {dim}-D BoxSize; \
                     the box is treated as open (give --periodic --box LO:HI to wrap it)"
                );
                return Ok(None);
            }
            return Err(Failure(format!(
                "--periodic needs the box: give its corners with --box LO:HI (e.g. --box {}:{}); {file} has no box",
                vec!["0"; dim].join(","),
                vec!["1"; dim].join(",")
            )));
        };
        let lengths: Vec<Option<f64>> = (0..dim).map(|i| periodic[i].then_some(size[i])).collect();
        let source = header_source(input, size);
        let periodic =
            PeriodicBox::with_open_axes(&vec![0.0; dim], &lengths).map_err(|e| Failure(format!("{source}: {e}")))?;
        let extent = size.iter().map(|&l| Some((0.0, l))).collect();
        return Ok(Some(BoxChoice {
            periodic,
            source,
            extent,
        }));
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
    let periodic = PeriodicBox::with_open_axes(&lo, &lengths).map_err(|e| Failure(format!("{flag}: {e}")))?;
    // An open axis of `--box` still bounds the grid when its range is not empty.
    let extent = (0..dim).map(|i| (hi[i] > lo[i]).then_some((lo[i], hi[i]))).collect();
    Ok(Some(BoxChoice {
        periodic,
        source: flag,
        extent,
    }))
}

/// The particle set in the box, if there is one; a particle outside it is reported at its line
/// and coordinate column.
pub fn apply(file: &Snapshot, set: ParticleSet, choice: Option<&BoxChoice>) -> Result<ParticleSet, Failure> {
    let Some(choice) = choice else { return Ok(set) };
    set.with_periodic_box(choice.periodic.clone()).map_err(|e| match &e {
        Error::OutsideBox { index, axis, .. } => {
            file.at_cell(*index, &axis.to_string(), format_args!("{e} ({})", choice.source))
        }
        _ => Failure(format!("{}: {e}", choice.source)),
    })
}

/// A support larger than half the box, with the flag or line that set the smoothing length;
/// `None` for any other error.
pub fn support_failure(
    kernel: &KernelArgs,
    args: &BoxArgs,
    file: &Snapshot,
    choice: Option<&BoxChoice>,
    e: &Error,
) -> Option<Failure> {
    let Error::SupportExceedsBox { item, .. } = e else {
        return None;
    };
    let source = choice.map_or_else(|| box_flag(args), |c| c.source.clone());
    Some(match (kernel.h, kernel.neighbours, item) {
        (Some(h), _, _) => Failure(format!("--h {h} {source}: {e}")),
        (_, Some(n), _) => Failure(format!("--neighbors {n} {source}: {e}")),
        (_, _, Some(("particle", j))) => file.at_cell(*j, "h", format_args!("{e} ({source})")),
        _ => Failure(format!("{source}: {e}")),
    })
}
