//! SWIFT snapshots (docs/formats.md, SWIFT's documentation "Snapshots" and src/kernel_hydro.h):
//! `/Header` (`BoxSize` of three sides, `Dimension`, `Time`, `Code` = "SWIFT"), `/Units`,
//! `/Parameters` (`InitialConditions:periodic`), and per particle type `/PartTypeN` with
//! `Coordinates` (always n × 3), `Masses`, `Densities` and `SmoothingLengths`, which SWIFT
//! defines as twice the kernel's standard deviation (Dehnen & Aly 2012), not its support.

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
    let header = group_attributes(&h5.file, "Header");
    let stated = match numbers(&header, "Dimension").as_deref() {
        None => None,
        Some([d]) if [1.0, 2.0, 3.0].contains(d) => Some(*d as usize),
        Some(d) => {
            return Err(Failure(format!(
                "{}, /Header attribute Dimension: {d:?} is not 1, 2 or 3",
                path.display()
            )));
        }
    };
    // Without the header's Dimension, a constant z (and y) means a lower-dimensional run.
    let group_name = particle_type.unwrap_or("PartType0");
    let (mut s, group) = h5.positions(
        path,
        Format::Swift,
        group_name,
        stated,
        "/Header has no Dimension attribute",
    )?;
    let (n, dim) = (s.len(), s.dim);

    let masses = h5.read_vector_of(&group, "Masses", "masses", n)?;
    let densities = h5.read_vector_of(&group, "Densities", "densities", n)?;
    let (m, rho) = (
        format!("dataset /{group_name}/Masses"),
        format!("dataset /{group_name}/Densities"),
    );
    s.volumes = Some(super::checks::volumes_from(
        path,
        h5.first_row(),
        Masses::PerParticle(&masses),
        &m,
        &densities,
        &rho,
    )?);
    drop((masses, densities));

    if H5::has(&group, "SmoothingLengths") {
        let what = format!("dataset /{group_name}/SmoothingLengths");
        let values = h5.read_vector_of(&group, "SmoothingLengths", "smoothing lengths", n)?;
        super::checks::check_smoothing_lengths(path, h5.first_row(), &values, &what)?;
        s.smoothing = Some(SmoothingLengths {
            values,
            convention: HConvention::TwiceSigma,
            source: what,
        });
    }
    h5.read_fields(&mut s, &group, fields)?;

    s.box_size = numbers(&header, "BoxSize").map(|b| b.iter().copied().take(dim).collect());
    let parameters = group_attributes(&h5.file, "Parameters");
    s.periodic = numbers(&parameters, "InitialConditions:periodic").and_then(|p| p.first().map(|&v| v != 0.0));
    s.time = numbers(&header, "Time").and_then(|t| t.first().copied());
    s.units = group_attributes(&h5.file, "Units");
    s.header = header;
    s.first_row = h5.first_row();
    Ok(s)
}
