//! The input flags of `ksph approx` (`--format`, `--type`, `--fields`), flattened into its
//! arguments; `input::snapshot::format_of` chooses a reader from them and the file itself.

use clap::Args;

/// How to read the particle file.
#[derive(Args, Debug, Default, Clone)]
pub struct InputArgs {
    /// The particle file's format: auto (default: by content, whatever the extension says: HDF5
    /// by its signature and then SWIFT, GADGET or PySPH by its groups, .npz by its zip header,
    /// UTF-8 text as CSV), csv, npz, swift, gadget, pysph.
    #[arg(long, value_name = "FORMAT", value_parser = ["auto", "csv", "npz", "swift", "gadget", "pysph"])]
    pub format: Option<String>,
    /// The particle group of an HDF5 snapshot: PartType0 (gas; the default for SWIFT and
    /// GADGET), or a PySPH particle array's name (default: the only one, or `fluid`).
    #[arg(long = "type", value_name = "GROUP")]
    pub particle_type: Option<String>,
    /// The fields to evaluate, comma-separated: datasets of the snapshot's group (a dataset of
    /// n × c values, like Velocities, becomes the fields Velocities_x, …), arrays of a .npz, or
    /// columns of a CSV (default: every column or array that is not a coordinate, vol, m, rho
    /// or h; required for HDF5).
    #[arg(long, value_name = "LIST")]
    pub fields: Option<String>,
}

impl InputArgs {
    /// `--fields` as names (empty entries dropped, so `a,,b` is `a,b`).
    pub fn field_list(&self) -> Option<Vec<String>> {
        self.fields.as_ref().map(|list| {
            list.split(',')
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(str::to_string)
                .collect()
        })
    }
}
