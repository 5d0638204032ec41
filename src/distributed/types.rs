//! The public types of a distributed evaluation: a rank's [`Share`] of the particles, its
//! [`Stats`], the [`DistributedError`] every rank returns when one fails, and [`agree`], the one
//! collective that makes every rank see the same failure.

use crate::error::Error;
use mpi::collective::SystemOperation;
use mpi::traits::{Communicator, CommunicatorCollectives};

/// One rank's particles, a contiguous range of the global order (shares in rank order).
#[derive(Clone, Copy, Debug)]
pub struct Share<'a> {
    pub dim: usize,
    /// Row-major `n × dim`.
    pub coords: &'a [f64],
    /// `ΔΩ_j`; `None`: 1.
    pub volumes: Option<&'a [f64]>,
    /// Per-particle smoothing lengths, for [`Smoothing::PerParticle`](crate::neighbourhood::Smoothing::PerParticle).
    pub smoothing_lengths: Option<&'a [f64]>,
    /// Field values, one slice of `n` per field.
    pub fields: &'a [&'a [f64]],
}

impl Share<'_> {
    pub fn len(&self) -> usize {
        self.coords.len() / self.dim.max(1)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Why a distributed evaluation failed: here (this rank's error), or on another rank (which
/// returns the error itself). Every rank returns one, so none is left waiting.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DistributedError {
    #[error("{0}")]
    Here(Error),
    #[error("rank {rank} failed")]
    Elsewhere { rank: usize },
}

/// What one rank did: wall times in seconds and the exchange volume.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    /// Agreeing on the grid, splitting the Morton order, finding the owners and the ghosts.
    pub decomposition: f64,
    /// Moving particles (and targets) to their owners, the ghost exchanges, and the results back.
    pub exchange: f64,
    /// The single-process evaluation of the owned targets.
    pub evaluate: f64,
    /// Particles this rank owns and ghosts it holds.
    pub owned: usize,
    pub ghosts: usize,
    /// Targets this rank evaluated (its owned particles for
    /// [`evaluate_at_particles`](super::evaluate_at_particles); the targets in its blocks for
    /// [`evaluate_at`](super::evaluate_at)).
    pub targets: usize,
    /// Cells of the grid this rank's cell list stores (its window; 0 on the k-d tree paths) and
    /// of the whole grid.
    pub stored_cells: usize,
    pub grid_cells: usize,
    /// Ghost exchanges (2 when a neighbour count needed a wider reach than the first).
    pub ghost_exchanges: usize,
    /// Bytes this rank sent and received in all exchanges.
    pub bytes_sent: u64,
    pub bytes_received: u64,
}

/// Makes the ranks agree: if any failed, every rank returns an error (the lowest failing
/// rank's number on the others).
pub(super) fn agree<C: Communicator, T>(comm: &C, r: Result<T, Error>) -> Result<T, DistributedError> {
    let size = comm.size();
    let mine = if r.is_err() { comm.rank() } else { size };
    let mut first = size;
    comm.all_reduce_into(&mine, &mut first, SystemOperation::min());
    match r {
        Err(e) => Err(DistributedError::Here(e)),
        Ok(_) if first < size => Err(DistributedError::Elsewhere { rank: first as usize }),
        Ok(v) => Ok(v),
    }
}
