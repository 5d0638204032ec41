//! PySPH's HDF5 output (`pysph/solver/utils.py`, `dump` with `.hdf5`; docs/formats.md): one group
//! per particle array under `/particles/NAME/arrays` with one dataset per property (`x`, `y`,
//! `z`, `u`, `v`, `w`, `m`, `rho`, `h`, `p`, …), and the solver's state (`t`, `dt`, `count`) as
//! attributes of `/solver_data`. PySPH's `h` is ksph's `h` (its kernels are written in `q = r/h`
//! with the same supports as ksph's: 2 for the cubic spline and Wendland kernels, 3 for the
//! quintic spline). The file does not store the dimension: a coordinate array that is the same
//! for every particle (`z` = 0 in a 2-D run) is taken as absent. Nor does it store the domain, so
//! the box and its periodicity are unknown.

use super::checks::quoted;
use super::hdf5::{H5, group_attributes, numbers};
use super::model::{Format, HConvention, Masses, Part, SmoothingLengths, Snapshot};
use crate::failure::Failure;
use std::path::Path;

pub fn read(
    path: &Path,
    part: Part,
    particle_type: Option<&str>,
    fields: Option<&[String]>,
) -> Result<Snapshot, Failure> {
    let h5 = H5::open(path, part)?;
    let particles = h5.group("particles")?;
    let names = particles.member_names().unwrap_or_default();
    let name = match particle_type {
        Some(t) => t.to_string(),
        None if names.len() == 1 => names[0].clone(),
        None if names.iter().any(|n| n == "fluid") => "fluid".into(),
        None => {
            return Err(Failure(format!(
                "{}: give the particle array with --type (the file has {})",
                path.display(),
                quoted(&names)
            )));
        }
    };
    let group_path = format!("particles/{name}/arrays");
    let group = h5.group(&group_path)?;
    let arrays = format!("/particles/{name}/arrays");

    // The coordinates: x, then y and z while they vary.
    let x = h5.read_vector(&h5.dataset(&group, "x")?, "x coordinates")?;
    let n = x.len();
    let mut axes = vec![x];
    for axis in ["y", "z"] {
        if !H5::has(&group, axis) {
            break;
        }
        let v = h5.read_vector_of(&group, axis, &format!("{axis} coordinates"), n)?;
        if v.iter().all(|&c| c == v[0]) {
            break;
        }
        axes.push(v);
    }
    let dim = axes.len();
    let mut s = Snapshot::new(path, Format::Pysph, dim);
    s.group = Some(name.clone());
    s.empty_hint = format!("the particle array {name} has no particles");
    s.coords = (0..n).flat_map(|r| axes.iter().map(move |a| a[r])).collect();
    super::checks::check_finite(
        path,
        h5.first_row(),
        &s.coords,
        dim,
        &format!("the coordinates {arrays}/x…"),
    )?;
    drop(axes);

    let m = h5.read_vector_of(&group, "m", "masses", n)?;
    let rho = h5.read_vector_of(&group, "rho", "densities", n)?;
    s.volumes = Some(super::checks::volumes_from(
        path,
        h5.first_row(),
        Masses::PerParticle(&m),
        &format!("dataset {arrays}/m"),
        &rho,
        &format!("dataset {arrays}/rho"),
    )?);
    drop((m, rho));
    if H5::has(&group, "h") {
        let what = format!("dataset {arrays}/h");
        let values = h5.read_vector_of(&group, "h", "smoothing lengths", n)?;
        super::checks::check_smoothing_lengths(path, h5.first_row(), &values, &what)?;
        s.smoothing = Some(SmoothingLengths {
            values,
            convention: HConvention::Ksph,
            source: what,
        });
    }
    h5.read_fields(&mut s, &group, fields)?;
    let solver = group_attributes(&h5.file, "solver_data");
    s.time = numbers(&solver, "t").and_then(|t| t.first().copied());
    s.header = solver;
    s.first_row = h5.first_row();
    Ok(s)
}
