//! What travels between ranks: records of `u64` words (an [`Outbox`] per exchange, one
//! `MPI_Alltoallv`), the particle record's [`Layout`] and a rank's [`Records`].

use super::types::Stats;
use crate::error::Error;
use mpi::datatype::{Partition, PartitionMut};
use mpi::traits::{Communicator, CommunicatorCollectives};

/// Records of `u64` words, one buffer per destination rank, exchanged in one `MPI_Alltoallv`.
pub(super) struct Outbox {
    pub stride: usize,
    pub to: Vec<Vec<u64>>,
}

impl Outbox {
    pub fn new(ranks: usize, stride: usize) -> Outbox {
        Outbox {
            stride,
            to: vec![Vec::new(); ranks],
        }
    }

    /// Sends everything, returns what arrived (in rank order) and adds to the byte counts.
    pub fn exchange<C: Communicator>(self, comm: &C, stats: &mut Stats) -> Result<Vec<u64>, Error> {
        let too_many = |n: usize| Error::Length {
            what: "one MPI message (at most 2^31 − 1 words)".into(),
            expected: i32::MAX as usize,
            found: n,
        };
        let counts: Vec<i32> = self
            .to
            .iter()
            .map(|v| i32::try_from(v.len()).map_err(|_| too_many(v.len())))
            .collect::<Result<_, _>>()?;
        let mut incoming = vec![0i32; counts.len()];
        comm.all_to_all_into(&counts[..], &mut incoming[..]);
        let displs = |c: &[i32]| -> Vec<i32> {
            c.iter()
                .scan(0i64, |at, &n| {
                    let d = *at;
                    *at += n as i64;
                    Some(d.min(i32::MAX as i64) as i32)
                })
                .collect()
        };
        let total_in: usize = incoming.iter().map(|&n| n as usize).sum();
        let total_out: usize = counts.iter().map(|&n| n as usize).sum();
        if total_in > i32::MAX as usize || total_out > i32::MAX as usize {
            return Err(too_many(total_in.max(total_out)));
        }
        let flat: Vec<u64> = self.to.concat();
        let mut received = vec![0u64; total_in];
        {
            let (sd, rd) = (displs(&counts), displs(&incoming));
            let send = Partition::new(&flat[..], &counts[..], &sd[..]);
            let mut recv = PartitionMut::new(&mut received[..], &incoming[..], &rd[..]);
            comm.all_to_all_varcount_into(&send, &mut recv);
        }
        let me = comm.rank() as usize;
        stats.bytes_sent += 8 * (total_out - counts[me] as usize) as u64;
        stats.bytes_received += 8 * (total_in - incoming[me] as usize) as u64;
        debug_assert!(received.len().is_multiple_of(self.stride));
        Ok(received)
    }
}

/// A particle as it travels: global index, coordinates, volume, smoothing length, fields.
#[derive(Clone, Copy)]
pub(super) struct Layout {
    pub dim: usize,
    pub has_h: bool,
    pub fields: usize,
}

impl Layout {
    pub fn stride(&self) -> usize {
        2 + self.dim + self.has_h as usize + self.fields
    }
}

/// Particles a rank holds, in records of [`Layout::stride`] words.
pub(super) struct Records {
    pub layout: Layout,
    pub words: Vec<u64>,
}

impl Records {
    pub fn len(&self) -> usize {
        self.words.len() / self.layout.stride()
    }

    pub fn record(&self, i: usize) -> &[u64] {
        let s = self.layout.stride();
        &self.words[i * s..(i + 1) * s]
    }

    pub fn index(&self, i: usize) -> u64 {
        self.record(i)[0]
    }

    pub fn position(&self, i: usize) -> [f64; 3] {
        let r = self.record(i);
        let mut p = [0.0; 3];
        for (a, slot) in p.iter_mut().enumerate().take(self.layout.dim) {
            *slot = f64::from_bits(r[1 + a]);
        }
        p
    }

    /// Keeps the particles whose position `keep` says yes to.
    pub fn retain(&mut self, keep: impl Fn(&[f64; 3]) -> bool) {
        let s = self.layout.stride();
        let mut out = Vec::with_capacity(self.words.len());
        for i in 0..self.len() {
            if keep(&self.position(i)) {
                out.extend_from_slice(&self.words[i * s..(i + 1) * s]);
            }
        }
        self.words = out;
    }

    /// Sorted by global index (records are moved whole).
    pub fn sort(&mut self) {
        let s = self.layout.stride();
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_unstable_by_key(|&i| self.words[i * s]);
        let mut out = Vec::with_capacity(self.words.len());
        for i in order {
            out.extend_from_slice(&self.words[i * s..(i + 1) * s]);
        }
        self.words = out;
    }
}
