//! ksph's integration tests, one binary with a module per concern (nalgebra's habit: one test
//! binary keeps builds fast).

mod accuracy_helpers;
mod agreement;
mod audit;
mod cli;
mod common;
mod extremes;
mod fuzz;
mod kernels;
mod reproduction;
mod request;
mod sympy_values;
mod tradeoff;
