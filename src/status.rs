//! Per-target outcome (docs/method.md §9): a target whose system cannot be trusted says why, and
//! carries no numbers that look valid.

use std::fmt;

/// Why a target has (or has no) result.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[non_exhaustive]
pub enum Status {
    /// Solved; every derivative is finite.
    Ok,
    /// Fewer neighbours inside the kernel support than the `M` unknowns.
    TooFewNeighbours,
    /// The reciprocal condition number of `Â` is below the threshold (or `Â` is singular).
    IllConditioned,
    /// The system was solved, but its weights amplify the data and the truncation error by more
    /// than the threshold on the amplification indicator `Λ̂` (docs/method.md §10): a stencil
    /// whose numbers cannot be trusted though the system is not singular.
    UnstableStencil,
    /// The result is not representable in `f64` (overflow), or an intermediate was not finite.
    NonFinite,
    /// A hand-built neighbourhood given to [`crate::solve::system`] was inconsistent (lengths, indices,
    /// dimension, non-finite or non-positive entries). Never produced by the `Approximator`,
    /// which validates its inputs.
    BadInput,
}

impl Status {
    pub const ALL: [Status; 6] = [
        Status::Ok,
        Status::TooFewNeighbours,
        Status::IllConditioned,
        Status::UnstableStencil,
        Status::NonFinite,
        Status::BadInput,
    ];

    /// The name written in the `status` column.
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::TooFewNeighbours => "too_few_neighbors",
            Status::IllConditioned => "ill_conditioned",
            Status::UnstableStencil => "unstable_stencil",
            Status::NonFinite => "non_finite",
            Status::BadInput => "bad_input",
        }
    }

    pub fn is_ok(self) -> bool {
        self == Status::Ok
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}
