//! One module per subcommand: each takes its parsed flags, reads through `input`, runs the
//! library, and writes through `output`.

pub mod approx;
pub mod audit;
pub mod demo;
pub mod tradeoff;
