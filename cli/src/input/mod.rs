//! Everything read: particle files (`csv_input`, `snapshot`: CSV, .npz, HDF5), targets (a file
//! or a `grid`), and what the flags mean against the file (`periodic`: the box, `vectors`: the
//! vector fields), each checked with the file, line or dataset named.

pub mod csv_input;
pub mod grid;
pub mod periodic;
pub mod snapshot;
pub mod vectors;
