//! `ksph approx`: the thin layer between files and the library. It checks the flags (`checks`),
//! reads the files (`input`: CSV, .npz, HDF5), builds a `ParticleSet`, a `Config` and an
//! `Approximator` (whose errors get the flag or file they come from), evaluates at the targets (a
//! file, a grid, or the particles), writes (`output`), and sums the statuses up on stderr. The
//! sequence is `driver`'s, run by one process (`local`) or by every rank under mpirun (`mpi`).

mod checks;
mod driver;
mod local;
#[cfg(feature = "mpi")]
mod mpi;

use crate::failure::Failure;
use crate::flags::ApproxArgs;
use std::process::ExitCode;

pub fn run(args: &ApproxArgs) -> Result<ExitCode, Failure> {
    // Under `mpirun` (a build with the feature `mpi`): every rank runs its share, and rank 0
    // alone reports a failure.
    #[cfg(feature = "mpi")]
    if mpi::launched() {
        return Ok(mpi::run(args));
    }
    driver::drive(args, &local::Local)
}
