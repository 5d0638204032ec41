//! ksph's integration tests, one binary with a module per concern (nalgebra's habit: one test
//! binary keeps builds fast).

mod agreement;
mod cli;
mod common;
mod kernels;
mod reproduction;
