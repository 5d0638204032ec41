//! The `ksph` command-line tool. It exists so that the library can be used on CSV files without
//! writing Rust: `ksph approx` evaluates fields and their derivatives, `ksph demo` (also `ksph`
//! alone) shows the method on a built-in scene, `ksph tradeoff` measures what each order and
//! kernel costs and buys, `ksph audit` checks a layout's polynomial reproduction. Everything
//! lives in [`cli`]; this file only hands over the exit status.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
