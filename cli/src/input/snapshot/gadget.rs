//! GADGET HDF5 snapshots (GADGET-2's user guide §6 and GADGET-4's documentation, docs/formats.md):
//! `/Header` (`BoxSize`, one side for a cubic box; `MassTable`, one mass per particle type, used
//! where a type has no `Masses` dataset; `Time`), `/Config` (GADGET-4: one attribute per compile
//! option, `PERIODIC`, `TWODIMS`, `ONEDIMS`), `/Parameters` (the unit system), and per type
//! `/PartTypeN` with `Coordinates`, `Masses`, `Density` and `SmoothingLength`, which in GADGET is
//! the kernel's support radius.

use super::hdf5::{H5, attributes, group_attributes, numbers};
use super::model::{Attrs, Format, HConvention, Masses, Part, SmoothingLengths, Snapshot};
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
    let config = h5.file.group("Config").ok().map(|g| attributes(&g));
    let has_option = |name: &str| config.as_ref().is_some_and(|c| c.iter().any(|(n, _)| n == name));
    // GADGET-4 records its compile options in /Config; GADGET-2 does not, and stores three
    // coordinates per particle whatever the dimension, so there a constant z (and y) means a
    // lower-dimensional run, and a note says so.
    let configured = if has_option("ONEDIMS") {
        Some(1)
    } else if has_option("TWODIMS") {
        Some(2)
    } else if config.is_some() {
        Some(3)
    } else {
        None
    };
    let group_name = particle_type.unwrap_or("PartType0");
    let (mut s, group) = h5.positions(
        path,
        Format::Gadget,
        group_name,
        configured,
        "the file has no /Config group with TWODIMS or ONEDIMS (GADGET-2 does not record them)",
    )?;
    let (n, dim) = (s.len(), s.dim);

    let densities = h5.read_vector_of(&group, "Density", "densities", n)?;
    let rho = format!("dataset /{group_name}/Density");
    let volumes = if H5::has(&group, "Masses") {
        let masses = h5.read_vector_of(&group, "Masses", "masses", n)?;
        let m = format!("dataset /{group_name}/Masses");
        super::checks::volumes_from(path, h5.first_row(), Masses::PerParticle(&masses), &m, &densities, &rho)?
    } else {
        let mass = table_mass(&h5, &header, group_name)?;
        let m = format!("/Header attribute MassTable[{}]", type_index(group_name).unwrap_or(0));
        super::checks::volumes_from(path, h5.first_row(), Masses::One(mass), &m, &densities, &rho)?
    };
    s.volumes = Some(volumes);
    drop(densities);

    if H5::has(&group, "SmoothingLength") {
        let what = format!("dataset /{group_name}/SmoothingLength");
        let values = h5.read_vector_of(&group, "SmoothingLength", "smoothing lengths", n)?;
        super::checks::check_smoothing_lengths(path, h5.first_row(), &values, &what)?;
        s.smoothing = Some(SmoothingLengths {
            values,
            convention: HConvention::Support,
            source: what,
        });
    }
    h5.read_fields(&mut s, &group, fields)?;

    s.box_size = numbers(&header, "BoxSize").map(|b| match b.as_slice() {
        [side] => vec![*side; dim],
        sides => sides.iter().copied().take(dim).collect(),
    });
    // GADGET-4 lists its compile options in /Config; GADGET-2 files do not say.
    s.periodic = config.as_ref().map(|_| has_option("PERIODIC"));
    s.time = numbers(&header, "Time").and_then(|t| t.first().copied());
    s.units = unit_attributes(&h5);
    s.header = header;
    s.first_row = h5.first_row();
    Ok(s)
}

/// `PartType4` → 4.
fn type_index(group: &str) -> Option<usize> {
    group.strip_prefix("PartType")?.parse().ok()
}

/// The mass that `/Header`'s `MassTable` gives every particle of the type (GADGET writes no
/// `Masses` dataset for a type whose particles share one mass).
fn table_mass(h5: &H5, header: &Attrs, group: &str) -> Result<f64, Failure> {
    let file = h5.path.display();
    let Some(index) = type_index(group) else {
        return Err(Failure(format!(
            "{file}: the group /{group} has no dataset \"Masses\", and it is not a PartTypeN group whose \
             mass /Header's MassTable could give"
        )));
    };
    let table = numbers(header, "MassTable").ok_or_else(|| {
        Failure(format!(
            "{file}: the group /{group} has no dataset \"Masses\" and /Header has no attribute MassTable"
        ))
    })?;
    match table.get(index) {
        Some(&m) if m.is_finite() && m > 0.0 => Ok(m),
        Some(&m) => Err(Failure(format!(
            "{file}, /Header attribute MassTable[{index}]: the mass {m} is not a finite number > 0, and the \
             group /{group} has no dataset \"Masses\""
        ))),
        None => Err(Failure(format!(
            "{file}, /Header attribute MassTable: {} entries, none for particle type {index}",
            table.len()
        ))),
    }
}

/// The unit system: GADGET-4 writes it in `/Parameters` (and some codes in `/Header`) as
/// `UnitLength_in_cm`, `UnitMass_in_g`, `UnitVelocity_in_cm_per_s`, ….
fn unit_attributes(h5: &H5) -> Attrs {
    let mut units: Attrs = Vec::new();
    for group in ["Units", "Parameters", "Header"] {
        for (name, value) in group_attributes(&h5.file, group) {
            if name.starts_with("Unit") && !units.iter().any(|(n, _)| n == &name) {
                units.push((name, value));
            }
        }
    }
    units
}
