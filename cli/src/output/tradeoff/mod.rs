//! The files and tables of `ksph tradeoff`: text tables on stdout, `--out` as CSV or JSON,
//! `--plot` as SVG, all of the measurements in `crate::tradeoff_model`.

pub mod csv;
pub mod json;
pub mod svg;
pub mod tables;
