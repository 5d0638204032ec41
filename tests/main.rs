//! ksph's integration tests, one binary with a module per concern (nalgebra's habit: one test
//! binary keeps builds fast). The command line's tests live with it, in `cli/tests/`.

mod agreement;
mod common;
mod estimate;
mod extremes;
mod fast_gauss;
mod folders;
mod fuzz;
mod isa;
mod kernels;
mod layers;
mod parameter;
mod periodic;
mod reproduction;
mod request;
mod sparse;
mod sympy_values;
mod trust;
mod vector;
