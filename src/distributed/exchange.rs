//! The exchanges of the driver, each one `MPI_Alltoallv` of records: particles to the owners of
//! their blocks, targets to the owners of their cells' blocks, ghosts (whole cells) to every
//! rank whose blocks lie within reach of them, and results back to the rank that handed the
//! target in.

use super::decomposition::{BlockMap, Decomposition, block_is_quiet};
use super::types::{DistributedError, Share, Stats, agree};
use super::wire::{Layout, Outbox, Records};
use crate::error::Error;
use crate::eval::evaluation::Evaluation;
use crate::periodic::PeriodicBox;
use crate::solve::system::Outcome;
use crate::status::Status;
use mpi::traits::{Communicator, CommunicatorCollectives};
use std::time::Instant;

/// Sends every particle of `share` (global indices from `offset`; `keys[i]` its block's Morton
/// key) to the owner of its block; returns the particles this rank owns, in global index order.
pub(super) fn scatter_particles<C: Communicator>(
    comm: &C,
    share: &Share<'_>,
    d: &Decomposition,
    keys: &[u128],
    offset: u64,
    layout: Layout,
    stats: &mut Stats,
) -> Result<Records, DistributedError> {
    let dim = share.dim;
    let mut outbox = Outbox::new(comm.size() as usize, layout.stride());
    for (i, &key) in keys.iter().enumerate() {
        let out = &mut outbox.to[d.owner_of_key(key)];
        out.push(offset + i as u64);
        out.extend(share.coords[i * dim..(i + 1) * dim].iter().map(|v| v.to_bits()));
        out.push(share.volumes.map_or(1.0, |v| v[i]).to_bits());
        if layout.has_h {
            let h = share.smoothing_lengths.expect("checked: per-particle h needs them");
            out.push(h[i].to_bits());
        }
        out.extend(share.fields.iter().map(|f| f[i].to_bits()));
    }
    let words = agree(comm, outbox.exchange(comm, stats))?;
    let mut owned = Records { layout, words };
    owned.sort();
    Ok(owned)
}

/// The targets a rank evaluates, in global target order, and where each result goes back.
pub(super) struct OwnedTargets {
    pub dim: usize,
    /// Each target's global index: rank `r` handed in `offsets[r] .. offsets[r + 1]`.
    pub returns: Vec<u64>,
    /// Row-major, as handed in (the approximator wraps them into a periodic box itself).
    pub coords: Vec<f64>,
    pub offsets: Vec<u64>,
    /// How many this rank handed in (and gets results for).
    pub handed_in: usize,
    /// Whether the targets are the owned particles themselves (`evaluate_at_particles`).
    pub at_particles: bool,
}

impl OwnedTargets {
    pub fn len(&self) -> usize {
        self.returns.len()
    }

    /// Target `i` as handed in.
    pub fn point(&self, i: usize) -> [f64; 3] {
        let mut p = [0.0; 3];
        p[..self.dim].copy_from_slice(&self.coords[i * self.dim..(i + 1) * self.dim]);
        p
    }

    /// Where target `i`'s cell is: wrapped into the periodic box, as the single process wraps it.
    pub fn located(&self, i: usize, periodic: Option<&PeriodicBox>) -> [f64; 3] {
        let mut p = self.point(i);
        if let Some(b) = periodic {
            b.wrap_point(&mut p);
        }
        p
    }

    /// The owned particles as the targets (`evaluate_at_particles`): no exchange, the particles'
    /// own order and return addresses.
    pub fn of_particles(owned: &Records, offsets: Vec<u64>, handed_in: usize) -> OwnedTargets {
        let dim = owned.layout.dim;
        OwnedTargets {
            dim,
            returns: (0..owned.len()).map(|i| owned.index(i)).collect(),
            coords: (0..owned.len())
                .flat_map(|i| owned.position(i)[..dim].to_vec())
                .collect(),
            offsets,
            handed_in,
            at_particles: true,
        }
    }
}

/// Sends every target of `targets` (row-major, this rank's share of the targets) to the owner of
/// its cell's block, where the ghosts cover it; returns the targets this rank owns, in global
/// target order.
pub(super) fn scatter_targets<C: Communicator>(
    comm: &C,
    targets: &[f64],
    dim: usize,
    d: &Decomposition,
    periodic: Option<&PeriodicBox>,
    stats: &mut Stats,
) -> Result<OwnedTargets, DistributedError> {
    let ranks = comm.size() as usize;
    let me = comm.rank() as usize;
    let n = targets.len() / dim;
    let mut counts = vec![0u64; ranks];
    comm.all_gather_into(&(n as u64), &mut counts[..]);
    let mut offsets = vec![0u64; ranks + 1];
    for r in 0..ranks {
        offsets[r + 1] = offsets[r] + counts[r];
    }
    let t = Instant::now();
    let mut outbox = Outbox::new(ranks, 1 + dim);
    for (i, c) in targets.chunks_exact(dim).enumerate() {
        let mut p = [0.0; 3];
        p[..dim].copy_from_slice(c);
        if let Some(b) = periodic {
            b.wrap_point(&mut p);
        }
        let out = &mut outbox.to[d.owner_of_key(d.key_of(&p))];
        out.push(offsets[me] + i as u64);
        out.extend(c.iter().map(|v| v.to_bits()));
    }
    stats.decomposition += t.elapsed().as_secs_f64();
    let t = Instant::now();
    let words = agree(comm, outbox.exchange(comm, stats))?;
    stats.exchange += t.elapsed().as_secs_f64();
    let mut records: Vec<&[u64]> = words.chunks_exact(1 + dim).collect();
    records.sort_unstable_by_key(|r| r[0]);
    Ok(OwnedTargets {
        dim,
        returns: records.iter().map(|r| r[0]).collect(),
        coords: records
            .iter()
            .flat_map(|r| r[1..].iter().map(|&w| f64::from_bits(w)))
            .collect(),
        offsets,
        handed_in: n,
        at_particles: false,
    })
}

/// Sends copies of the owned particles whose cells lie within `cells[r]` cells of a block of
/// rank `r` to that rank (or every particle to every rank), and returns the ghosts received.
/// `cells` is one reach for every rank in the first exchange; the neighbour count's second
/// exchange widens it only for the ranks whose targets need it.
pub(super) fn ghost_exchange<C: Communicator>(
    comm: &C,
    d: &Decomposition,
    owned: &Records,
    cells: &[usize],
    everything: bool,
    stats: &mut Stats,
) -> Result<Records, DistributedError> {
    let t = Instant::now();
    let ranks = comm.size() as usize;
    let me = comm.rank() as usize;
    let layout = owned.layout;
    let mut outbox = Outbox::new(ranks, layout.stride());
    // A reach beyond the grid: that rank gets every particle, without looking at blocks.
    let boundless = |c: usize| everything || 2 * c + 1 >= usize::MAX / 8;
    let to_all: Vec<usize> = (0..ranks).filter(|&r| r != me && boundless(cells[r])).collect();
    let widest = (0..ranks)
        .filter(|&r| r != me && !boundless(cells[r]))
        .map(|r| cells[r])
        .max();
    let mut owner_cache: BlockMap<usize> = BlockMap::default();
    // Per block: whether every block near it is ours (then its particles send nothing).
    let mut quiet: BlockMap<bool> = BlockMap::default();
    // The blocks a cell's window can reach along each axis: `widest` cells are at most
    // ⌈widest / block⌉ blocks away, one more across a periodic face whose last block is partial.
    let span: [usize; 3] = std::array::from_fn(|a| {
        let n = d.grid.counts[a];
        let partial = d.grid.period()[a].is_some() && !n.is_multiple_of(d.block);
        widest.unwrap_or(0).div_ceil(d.block) + partial as usize
    });
    let mut axes: [Vec<usize>; 3] = Default::default();
    let mut dest: Vec<usize> = Vec::new();
    for i in 0..owned.len() {
        let p = owned.position(i);
        dest.clear();
        dest.extend_from_slice(&to_all);
        if let Some(w) = widest {
            let c = d.grid.cell_of(&p);
            let b = [c[0] / d.block, c[1] / d.block, c[2] / d.block];
            let is_quiet = *quiet
                .entry(b)
                .or_insert_with(|| block_is_quiet(d, b, span, me, &mut owner_cache));
            if !is_quiet {
                for (axis, out) in axes.iter_mut().enumerate() {
                    d.window_blocks(axis, c[axis], w, out);
                }
                for &bz in &axes[2] {
                    for &by in &axes[1] {
                        for &bx in &axes[0] {
                            let nb = [bx, by, bz];
                            let r = *owner_cache.entry(nb).or_insert_with(|| d.owner_of_block(nb));
                            if r != me && !dest.contains(&r) && (cells[r] == w || d.block_within(nb, c, cells[r])) {
                                dest.push(r);
                            }
                        }
                    }
                }
            }
        }
        for &r in &dest {
            outbox.to[r].extend_from_slice(owned.record(i));
        }
    }
    stats.decomposition += t.elapsed().as_secs_f64();
    let t = Instant::now();
    let words = agree(comm, outbox.exchange(comm, stats))?;
    stats.exchange += t.elapsed().as_secs_f64();
    Ok(Records { layout, words })
}

/// Particle `0` of the global order, sent to every rank that has targets but, after the ghost
/// exchange, no particle at all (its targets see none within reach: their cells and every cell
/// around them are empty). An approximator needs a particle; one that lies beyond every target's
/// reach changes none of their sums, provided the rank's cell list stores the whole grid (so that
/// the particle sits in its own cell, not clamped into one near the targets). Collective: an
/// empty exchange when no rank needs it. Returns whether this rank received it.
pub(super) fn lend_a_particle<C: Communicator>(
    comm: &C,
    owned: &Records,
    ghosts: &mut Records,
    needs: bool,
    stats: &mut Stats,
) -> Result<bool, DistributedError> {
    let ranks = comm.size() as usize;
    let mut flags = vec![0u8; ranks];
    comm.all_gather_into(&(needs as u8), &mut flags[..]);
    if flags.iter().all(|&f| f == 0) {
        return Ok(false);
    }
    let mut outbox = Outbox::new(ranks, owned.layout.stride());
    if owned.len() > 0 && owned.index(0) == 0 {
        for (r, _) in flags.iter().enumerate().filter(|&(_, &f)| f != 0) {
            outbox.to[r].extend_from_slice(owned.record(0));
        }
    }
    let words = agree(comm, outbox.exchange(comm, stats))?;
    ghosts.words.extend_from_slice(&words);
    Ok(needs)
}

/// Sends each owned target's results to the rank that handed it in and assembles this rank's
/// targets' results in its order.
pub(super) fn send_back<C: Communicator>(
    comm: &C,
    targets: &OwnedTargets,
    eval: &Evaluation,
    n_fields: usize,
    stats: &mut Stats,
) -> Result<Evaluation, Error> {
    let ranks = comm.size() as usize;
    let me = comm.rank() as usize;
    let (offsets, n) = (&targets.offsets, targets.handed_in);
    let width = n_fields * eval.derivatives.len();
    const HEAD: usize = 8;
    // Per target: the head, its values, its error estimates.
    let mut outbox = Outbox::new(ranks, HEAD + 2 * width);
    for (t, &g) in targets.returns.iter().enumerate() {
        let r = offsets.partition_point(|&o| o <= g) - 1;
        let o = &eval.outcomes[t];
        let status = Status::ALL.iter().position(|&s| s == o.status).expect("a status") as u64;
        let flags = status
            | (o.rcond.is_some() as u64) << 8
            | (o.lambda.is_some() as u64) << 9
            | (o.fit_ratio.is_some() as u64) << 10;
        let out = &mut outbox.to[r];
        out.extend([
            g - offsets[r],
            flags,
            o.rcond.unwrap_or(0.0).to_bits(),
            o.lambda.unwrap_or(0.0).to_bits(),
            eval.scales[t].to_bits(),
            eval.neighbours[t] as u64,
            eval.order_used(t) as u64,
            o.fit_ratio.unwrap_or(0.0).to_bits(),
        ]);
        out.extend(eval.values[t * width..(t + 1) * width].iter().map(|v| v.to_bits()));
        out.extend(eval.estimates[t * width..(t + 1) * width].iter().map(|v| v.to_bits()));
    }
    let words = outbox.exchange(comm, stats)?;
    let stride = HEAD + 2 * width;
    let mut values = vec![0.0; n * width];
    let mut estimates = vec![f64::NAN; n * width];
    let mut outcomes = vec![Outcome::blank(); n];
    let mut scales = vec![0.0; n];
    let mut neighbours = vec![0u32; n];
    let mut order_used = vec![eval.order; n];
    let mut seen = 0;
    for r in words.chunks_exact(stride) {
        let i = r[0] as usize;
        outcomes[i] = Outcome {
            status: Status::ALL[(r[1] & 0xff) as usize],
            rcond: (r[1] >> 8 & 1 == 1).then(|| f64::from_bits(r[2])),
            lambda: (r[1] >> 9 & 1 == 1).then(|| f64::from_bits(r[3])),
            fit_ratio: (r[1] >> 10 & 1 == 1).then(|| f64::from_bits(r[7])),
        };
        scales[i] = f64::from_bits(r[4]);
        neighbours[i] = r[5] as u32;
        order_used[i] = r[6] as u32;
        for (v, &w) in values[i * width..(i + 1) * width].iter_mut().zip(&r[HEAD..]) {
            *v = f64::from_bits(w);
        }
        for (v, &w) in estimates[i * width..(i + 1) * width].iter_mut().zip(&r[HEAD + width..]) {
            *v = f64::from_bits(w);
        }
        seen += 1;
    }
    debug_assert_eq!(seen, n, "rank {me}: every target's result comes back once");
    Ok(Evaluation::new(
        eval.derivatives.clone(),
        n_fields,
        (values, estimates),
        outcomes,
        scales,
        neighbours,
        eval.order,
    )
    .with_orders_used(order_used))
}
