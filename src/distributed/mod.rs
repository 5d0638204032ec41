//! `ksph::distributed` (feature `mpi`): the fields of particles held distributed over the ranks
//! of an MPI communicator, evaluated at the particles, bit for bit what one process holding every
//! particle computes (docs/distributed.md).
//!
//! Each rank hands in its share, the particles `offset_r .. offset_r + n_r` of the global order
//! (shares in rank order; a rank may hold none). Then:
//! 1. one global grid: the bounding box, the particle count and the largest smoothing length are
//!    agreed by reductions, so every rank lays out the grid the single-process run would
//!    (`cells.rs`: one origin, one cell size);
//! 2. blocks of `BLOCK^d` cells ordered along a Morton curve are split into ranges of about equal
//!    particle counts (weighted regular samples), and each particle goes to its block's owner;
//! 3. ghosts: every owned cell sends its whole particles to the owners of the cells within
//!    `reach` cells of it (whole cells, so each rank's cell list holds exactly the candidates the
//!    single-process one holds around its targets);
//! 4. each rank builds a [`ParticleSet`] of its owned and ghost particles in global index order,
//!    laid out in the global frame, and evaluates its owned particles with the unchanged
//!    [`Approximator`]: a target's result depends only on its neighbours and the order they are
//!    summed in, and both are the single-process ones;
//! 5. results go back to the rank that handed the particle in, in its share's order.
//!
//! The reach: fixed `h`, `R h` (two cells of the pipeline's grid); per-particle `h`, `R max h_j`
//! over all particles (a reduction); a neighbour count, the largest distance to a target's
//! `N+1`-th nearest particle among those a rank holds after a first exchange (an upper bound of
//! the true one), then a second exchange that widens the ghosts to it where needed. With
//! `Support::Adaptive`, times its largest factor.

use crate::approximator::{Approximator, Config, Support};
use crate::error::Error;
use crate::eval::evaluation::Evaluation;
use crate::kernel::Kernel;
use crate::neighbourhood::Smoothing;
use crate::particles::ParticleSet;
use crate::periodic::PeriodicBox;
use crate::search::cells::{Grid, REACH};
use crate::search::particles::Frame;
use crate::solve::system::{Method, Outcome};
use crate::status::Status;
use mpi::collective::SystemOperation;
use mpi::datatype::{Partition, PartitionMut};
use mpi::traits::{Communicator, CommunicatorCollectives};
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// A multiplicative hash for block coordinates (small integers, not chosen by an adversary):
/// the maps of blocks are looked up once per owned particle, where SipHash would cost more than
/// the rest of the lookup.
#[derive(Default)]
struct BlockHasher(u64);

impl Hasher for BlockHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(word));
        }
    }

    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }

    fn write_usize(&mut self, v: usize) {
        self.write_u64(v as u64);
    }
}

type BlockMap<V> = HashMap<[usize; 3], V, BuildHasherDefault<BlockHasher>>;
use std::time::Instant;

/// Cells per block side at most: the unit of ownership. Large enough that most blocks'
/// neighbours are owned by the same rank (their particles are then never looked at for ghosts),
/// small enough (8^3 cells, about a thousand particles in 3-D) to balance work finely; smaller
/// on small grids, so that every rank gets many blocks.
const BLOCK: usize = 8;

/// Blocks per rank at least, where the grid has that many cells.
const BLOCKS_PER_RANK: usize = 64;

/// Regular samples per rank for the splitters of the Morton order.
const SAMPLES: usize = 1024;

/// One rank's particles, a contiguous range of the global order (shares in rank order).
#[derive(Clone, Copy, Debug)]
pub struct Share<'a> {
    pub dim: usize,
    /// Row-major `n × dim`.
    pub coords: &'a [f64],
    /// `ΔΩ_j`; `None`: 1.
    pub volumes: Option<&'a [f64]>,
    /// Per-particle smoothing lengths, for [`Smoothing::PerParticle`].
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
    /// Moving particles to their owners, the ghost exchanges, and the results back.
    pub exchange: f64,
    /// The single-process evaluation of the owned targets.
    pub evaluate: f64,
    /// Particles this rank owns (its targets) and ghosts it holds.
    pub owned: usize,
    pub ghosts: usize,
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
fn agree<C: Communicator, T>(comm: &C, r: Result<T, Error>) -> Result<T, DistributedError> {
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

/// Records of `u64` words, one buffer per destination rank, exchanged in one `MPI_Alltoallv`.
struct Outbox {
    stride: usize,
    to: Vec<Vec<u64>>,
}

impl Outbox {
    fn new(ranks: usize, stride: usize) -> Outbox {
        Outbox {
            stride,
            to: vec![Vec::new(); ranks],
        }
    }

    /// Sends everything, returns what arrived (in rank order) and adds to the byte counts.
    fn exchange<C: Communicator>(self, comm: &C, stats: &mut Stats) -> Result<Vec<u64>, Error> {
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
struct Layout {
    dim: usize,
    has_h: bool,
    fields: usize,
}

impl Layout {
    fn stride(&self) -> usize {
        2 + self.dim + self.has_h as usize + self.fields
    }
}

/// Particles a rank holds, in records of [`Layout::stride`] words.
struct Records {
    layout: Layout,
    words: Vec<u64>,
}

impl Records {
    fn len(&self) -> usize {
        self.words.len() / self.layout.stride()
    }

    fn record(&self, i: usize) -> &[u64] {
        let s = self.layout.stride();
        &self.words[i * s..(i + 1) * s]
    }

    fn index(&self, i: usize) -> u64 {
        self.record(i)[0]
    }

    fn position(&self, i: usize) -> [f64; 3] {
        let r = self.record(i);
        let mut p = [0.0; 3];
        for (a, slot) in p.iter_mut().enumerate().take(self.layout.dim) {
            *slot = f64::from_bits(r[1 + a]);
        }
        p
    }

    /// Keeps the particles whose position `keep` says yes to.
    fn retain(&mut self, keep: impl Fn(&[f64; 3]) -> bool) {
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
    fn sort(&mut self) {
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

/// Interleaves the bits of `c` (a block's coordinates) into its Morton key.
fn morton(c: [u64; 3], dim: usize, bits: u32) -> u128 {
    let mut key = 0u128;
    for b in (0..bits).rev() {
        for &ci in c[..dim].iter().rev() {
            key = (key << 1) | ((ci >> b) & 1) as u128;
        }
    }
    key
}

/// The decomposition: the grid, its blocks, and the Morton splitters between ranks.
struct Decomposition {
    grid: Grid,
    dim: usize,
    /// Cells per block side.
    block: usize,
    bits: u32,
    /// Blocks per axis.
    blocks: [usize; 3],
    /// `splitters[r]` is the first key of rank `r + 1`.
    splitters: Vec<u128>,
}

impl Decomposition {
    fn block_of(&self, p: &[f64; 3]) -> [usize; 3] {
        let c = self.grid.cell_of(p);
        [c[0] / self.block, c[1] / self.block, c[2] / self.block]
    }

    fn key(&self, b: [usize; 3]) -> u128 {
        morton([b[0] as u64, b[1] as u64, b[2] as u64], self.dim, self.bits)
    }

    fn owner_of_block(&self, b: [usize; 3]) -> usize {
        let k = self.key(b);
        self.splitters.partition_point(|&s| s <= k)
    }

    /// Along `axis`, the blocks holding the cells within `reach` cells of cell `c` (wrapping
    /// along a periodic axis, clamped along an open one), appended to `out`.
    fn window_blocks(&self, axis: usize, c: usize, reach: usize, out: &mut Vec<usize>) {
        out.clear();
        let n = self.grid.counts[axis];
        if axis >= self.dim {
            out.push(0);
            return;
        }
        let periodic = self.grid.period()[axis].is_some();
        if 2 * reach + 1 >= n {
            out.extend(0..self.blocks[axis]);
            return;
        }
        let (lo, hi) = (c as isize - reach as isize, (c + reach) as isize);
        let block = self.block;
        let mut push = |cell: usize| {
            let b = cell / block;
            if !out.contains(&b) {
                out.push(b);
            }
        };
        if periodic {
            let n = n as isize;
            // The ends and every block boundary in between.
            let mut x = lo;
            while x <= hi {
                push(x.rem_euclid(n) as usize);
                let cell = x.rem_euclid(n);
                let next_boundary = (cell / block as isize + 1) * block as isize;
                let step = (next_boundary - cell).min(n - cell);
                x += step.max(1);
            }
        } else {
            let (lo, hi) = (lo.max(0) as usize, (hi as usize).min(n - 1));
            for b in lo / block..=hi / block {
                push(b * block);
            }
        }
    }
}

/// The support radius every target of the decomposition's grid must see around it, before the
/// neighbour count's second look.
struct Reach {
    /// The radius the grid is laid out for (cells of `radius / 2`).
    radius: f64,
    /// Whether the grid must be the fused pipeline's (fixed `h`): then it is exactly that grid.
    pipeline: bool,
    /// Ghost cells around each owned cell.
    cells: usize,
}

/// Evaluates every kept derivative of every field at the particles of every rank's share;
/// returns this share's results, in its order, and what this rank did. Collective: every rank of
/// `comm` calls it with the same `periodic` and `config`. A rank whose share or work fails
/// returns [`DistributedError::Here`], every other rank [`DistributedError::Elsewhere`].
pub fn evaluate_at_particles<C: CommunicatorCollectives>(
    comm: &C,
    share: &Share<'_>,
    periodic: Option<&PeriodicBox>,
    config: &Config,
) -> Result<(Evaluation, Stats), DistributedError> {
    let mut stats = Stats::default();
    let clock = Instant::now();
    let dim = share.dim;
    let ranks = comm.size() as usize;
    let me = comm.rank() as usize;
    let n = share.len();
    // The share is checked as one process would check it (its indices are share-local).
    let checked = check_share(share, periodic, config);
    let kernel = agree(comm, checked)?;
    // Shares: offsets of each rank's first particle.
    let mut counts = vec![0u64; ranks];
    comm.all_gather_into(&(n as u64), &mut counts[..]);
    let mut offsets = vec![0u64; ranks + 1];
    for r in 0..ranks {
        offsets[r + 1] = offsets[r] + counts[r];
    }
    let total = offsets[ranks] as usize;
    let offset = offsets[me];
    agree(
        comm,
        if total == 0 {
            Err(Error::EmptyParticleSet)
        } else {
            Ok(())
        },
    )?;
    // The global frame: bounding box and the largest smoothing length.
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in share.coords.chunks_exact(dim) {
        for i in 0..dim {
            lo[i] = lo[i].min(p[i]);
            hi[i] = hi[i].max(p[i]);
        }
    }
    let (mut glo, mut ghi) = ([0.0f64; 3], [0.0f64; 3]);
    comm.all_reduce_into(&lo[..], &mut glo[..], SystemOperation::min());
    comm.all_reduce_into(&hi[..], &mut ghi[..], SystemOperation::max());
    for i in dim..3 {
        (glo[i], ghi[i]) = (0.0, 0.0);
    }
    let h_max_local = share
        .smoothing_lengths
        .map_or(0.0, |h| h.iter().copied().fold(0.0, f64::max));
    let mut h_max = 0.0f64;
    comm.all_reduce_into(&h_max_local, &mut h_max, SystemOperation::max());
    let mut frame = Frame {
        lo: glo,
        hi: ghi,
        len: total,
        window: None,
    };
    let support = kernel.support_radius();
    let factor = match config.support {
        Support::Adaptive { max_factor, .. } if config.method == Method::Corrected => max_factor,
        _ => 1.0,
    };
    let reach = reach_for(config, support, h_max, factor, &frame, dim, periodic);
    let everything = matches!(config.smoothing, Smoothing::Adaptive { neighbours } if total <= neighbours + 1);
    let grid = layout(dim, &reach, &frame, periodic);
    let grid_cells: [usize; 3] = grid.counts;
    stats.grid_cells = grid.cells();
    let mut block = BLOCK;
    let blocks_of =
        |b: usize| -> [usize; 3] { std::array::from_fn(|i| if i < dim { grid_cells[i].div_ceil(b) } else { 1 }) };
    while block > 1 && blocks_of(block).iter().product::<usize>() < BLOCKS_PER_RANK * ranks {
        block /= 2;
    }
    let blocks = blocks_of(block);
    let bits = (0..dim)
        .map(|i| usize::BITS - (blocks[i].max(1) - 1).leading_zeros())
        .max()
        .unwrap_or(0);
    let mut decomposition = Decomposition {
        grid,
        dim,
        block,
        bits,
        blocks,
        splitters: Vec::new(),
    };
    // Each particle's block key, once: for the splitters and for its owner.
    let keys: Vec<u128> = share
        .coords
        .chunks_exact(dim)
        .map(|c| {
            let mut p = [0.0; 3];
            p[..dim].copy_from_slice(c);
            decomposition.key(decomposition.block_of(&p))
        })
        .collect();
    decomposition.splitters = splitters(comm, &keys, total);
    stats.decomposition += clock.elapsed().as_secs_f64();

    // Particles to their owners.
    let t = Instant::now();
    // The same record layout on every rank, from the configuration (a rank with no particles
    // has no smoothing lengths to show for it).
    let layout = Layout {
        dim,
        has_h: matches!(config.smoothing, Smoothing::PerParticle),
        fields: share.fields.len(),
    };
    let mut outbox = Outbox::new(ranks, layout.stride());
    for i in 0..n {
        let mut p = [0.0; 3];
        p[..dim].copy_from_slice(&share.coords[i * dim..(i + 1) * dim]);
        let owner = decomposition.splitters.partition_point(|&s| s <= keys[i]);
        let out = &mut outbox.to[owner];
        out.push(offset + i as u64);
        out.extend(p[..dim].iter().map(|v| v.to_bits()));
        out.push(share.volumes.map_or(1.0, |v| v[i]).to_bits());
        if layout.has_h {
            let h = share.smoothing_lengths.expect("checked: per-particle h needs them");
            out.push(h[i].to_bits());
        }
        out.extend(share.fields.iter().map(|f| f[i].to_bits()));
    }
    let words = agree(comm, outbox.exchange(comm, &mut stats))?;
    let mut owned = Records { layout, words };
    owned.sort();
    stats.owned = owned.len();
    stats.exchange += t.elapsed().as_secs_f64();

    // Ghosts, and for a neighbour count the second look.
    let mut ghosts = ghost_exchange(comm, &decomposition, &owned, reach.cells, everything, &mut stats)?;
    stats.ghost_exchanges = 1;
    if let Smoothing::Adaptive { neighbours } = config.smoothing
        && !everything
    {
        let t = Instant::now();
        let local = merged(&owned, &ghosts, periodic, None);
        let needed = match &local {
            _ if owned.len() == 0 => 0.0,
            Ok(Some((set, _))) => farthest_needed(set, &owned, neighbours, periodic) * factor,
            _ => f64::INFINITY,
        };
        let mut widest = 0.0f64;
        comm.all_reduce_into(&needed, &mut widest, SystemOperation::max());
        // The ghost cells cover `cells` widths around the target's own cell: at least
        // `cells · width` from the target (a safety cell for rounding at the faces).
        let width = decomposition.grid.min_width();
        stats.decomposition += t.elapsed().as_secs_f64();
        if widest > (reach.cells as f64 - 1.0) * width {
            let cells = if widest.is_finite() {
                ((widest / width).ceil() as usize).saturating_add(1)
            } else {
                usize::MAX / 4
            };
            ghosts = ghost_exchange(comm, &decomposition, &owned, cells, false, &mut stats)?;
            stats.ghost_exchanges = 2;
        }
    }
    // The fused pipeline's cell list stores only this rank's window of the whole grid: its
    // owned cells and `reach` cells around them (ghosts beyond it, sent for a neighbouring block,
    // are never read).
    if reach.pipeline && owned.len() > 0 {
        let window = window_of(&decomposition.grid, &owned, reach.cells);
        let stored = decomposition.grid.windowed(window.0, window.1);
        let cells: usize = window.1[..dim].iter().product();
        agree(
            comm,
            if cells > u32::MAX as usize / 2 {
                Err(Error::Length {
                    what: "one rank's window of the cell grid (at most 2^31 cells)".into(),
                    expected: u32::MAX as usize / 2,
                    found: cells,
                })
            } else {
                Ok(())
            },
        )?;
        ghosts.retain(|p| stored.stores(p));
        frame.window = Some(window);
        stats.stored_cells = cells;
    } else {
        agree(comm, Ok(()))?;
    }
    stats.ghosts = ghosts.len();

    // The unchanged single-process evaluation of the owned targets.
    let t = Instant::now();
    let local = agree(comm, merged(&owned, &ghosts, periodic, Some(frame)))?;
    let targets: Vec<f64> = (0..owned.len())
        .flat_map(|i| owned.position(i)[..dim].to_vec())
        .collect();
    let result = match &local {
        Some((set, fields)) => {
            let refs: Vec<&[f64]> = fields.iter().map(Vec::as_slice).collect();
            Approximator::new(set, config.clone()).and_then(|a| a.evaluate(&targets, &refs))
        }
        None => Ok(empty_evaluation(dim, config)),
    };
    let evaluation = agree(comm, result)?;
    stats.evaluate = t.elapsed().as_secs_f64();

    // Results back to the ranks the particles came from, in their order.
    let t = Instant::now();
    let back = send_back(comm, &owned, &evaluation, &offsets, n, &mut stats);
    let evaluation = agree(comm, back)?;
    stats.exchange += t.elapsed().as_secs_f64();
    Ok((evaluation, stats))
}

/// The share checked as one process would: its particle set and the configuration (errors name
/// share-local particle indices). Returns the kernel.
fn check_share(share: &Share<'_>, periodic: Option<&PeriodicBox>, config: &Config) -> Result<Kernel, Error> {
    let dim = share.dim;
    if !(1..=3).contains(&dim) {
        return Err(Error::Dimension { dim });
    }
    let kernel = Kernel::new(config.kernel, dim, config.order)?;
    if share.is_empty() {
        return Ok(kernel);
    }
    let mut set = ParticleSet::new(dim, share.coords)?;
    if let Some(v) = share.volumes {
        set = set.with_volumes(v.to_vec())?;
    }
    if let Some(h) = share.smoothing_lengths {
        set = set.with_smoothing_lengths(h.to_vec())?;
    }
    if let Some(b) = periodic {
        set = set.with_periodic_box(b.clone())?;
    }
    crate::eval::approximator::check_fields(share.fields, set.len())?;
    Approximator::new(&set, config.clone())?;
    Ok(kernel)
}

fn reach_for(
    config: &Config,
    support: f64,
    h_max: f64,
    factor: f64,
    frame: &Frame,
    dim: usize,
    periodic: Option<&PeriodicBox>,
) -> Reach {
    // A little over the radius: the k-d tree paths find neighbours by distance, and the ghost
    // cells must cover that distance whatever the rounding of the cell index.
    let margin = 1.0 + 1e-9;
    match config.smoothing {
        Smoothing::Fixed(h) => {
            let radius = support * h;
            // Where the fused pipeline's grid exists it is the decomposition's, so that ghost
            // cells are its cells, whole (the pipeline reads the `REACH` cells around a target's
            // and sums them in cell order); one more cell covers the k-d tree path's distance
            // test whatever the rounding of the cell index, and a grown support reaches
            // `factor` times as far.
            let pipeline = Grid::layout(dim, radius, frame.lo, frame.hi, frame.len, periodic).is_some();
            let pipeline_only = pipeline
                && config.method == Method::Corrected
                && config.refine != crate::Refinement::Data
                && config.backend == crate::Backend::Auto
                && crate::is_generated(dim, config.order);
            let cells = if factor > 1.0 {
                (REACH as f64 * factor * margin).ceil() as usize + 1
            } else if pipeline_only && config.fallback == crate::Fallback::None {
                REACH
            } else {
                REACH + 1
            };
            Reach {
                radius: if pipeline { radius } else { radius * margin },
                pipeline,
                cells,
            }
        }
        Smoothing::PerParticle => Reach {
            radius: support * h_max * margin,
            pipeline: false,
            cells: REACH + 1,
        },
        Smoothing::Adaptive { neighbours } => {
            // A first guess from the mean density (the second look corrects it): the radius of
            // a ball holding `N + 1` particles on average.
            let mut volume = 1.0;
            let mut extent = 0.0f64;
            for i in 0..dim {
                let l = periodic.and_then(|b| b.length(i)).unwrap_or(frame.hi[i] - frame.lo[i]);
                extent = extent.max(l);
                volume *= l;
            }
            let per = if volume > 0.0 {
                (volume / frame.len as f64 * (neighbours + 1) as f64).powf(1.0 / dim as f64)
            } else {
                extent / frame.len as f64 * (neighbours + 1) as f64
            };
            let radius = (per * factor).max(f64::MIN_POSITIVE.sqrt());
            Reach {
                radius,
                pipeline: false,
                cells: REACH + 1,
            }
        }
    }
}

/// The decomposition's grid: the pipeline's own for fixed `h` (so that ghost cells are its
/// cells), else the same layout, coarsened until it has few enough cells.
fn layout(dim: usize, reach: &Reach, frame: &Frame, periodic: Option<&PeriodicBox>) -> Grid {
    let mut radius = reach.radius;
    loop {
        if let Some(g) = Grid::layout(dim, radius, frame.lo, frame.hi, frame.len, periodic) {
            return g;
        }
        debug_assert!(!reach.pipeline || radius != reach.radius, "checked by reach_for");
        // Too many cells, or a period below four cells: wider cells (and, along a periodic
        // axis, at least one cell whatever the period).
        radius *= 2.0;
        if radius.is_infinite()
            || periodic.is_some_and(|b| (0..dim).any(|i| b.length(i).is_some_and(|l| radius > 2.0 * l)))
        {
            let open = |i| periodic.is_none_or(|b: &PeriodicBox| b.length(i).is_none());
            let lengths: Vec<f64> = (0..dim)
                .map(|i| if open(i) { frame.hi[i] - frame.lo[i] } else { 0.0 })
                .collect();
            // One cell along every axis holds everything.
            let big = lengths.iter().copied().fold(1.0, f64::max) * 4.0;
            return Grid::layout(dim, big, frame.lo, frame.hi, usize::MAX / 16, None).expect("one cell per axis");
        }
    }
}

/// The Morton keys splitting the particles into `ranks` ranges of about equal counts, from
/// regular samples of every rank's sorted keys, each weighted by the particles it stands for.
fn splitters<C: CommunicatorCollectives>(comm: &C, keys: &[u128], total: usize) -> Vec<u128> {
    let ranks = comm.size() as usize;
    let mut keys = keys.to_vec();
    keys.sort_unstable();
    let m = SAMPLES.min(keys.len());
    // (key high, key low, weight bits) per sample.
    let mut mine = Vec::with_capacity(3 * m);
    for s in 0..m {
        let (a, b) = (s * keys.len() / m, (s + 1) * keys.len() / m);
        let k = keys[a];
        mine.extend([(k >> 64) as u64, k as u64, (b - a) as u64]);
    }
    let mut lens = vec![0i32; ranks];
    comm.all_gather_into(&(mine.len() as i32), &mut lens[..]);
    let displs: Vec<i32> = lens
        .iter()
        .scan(0, |at, &n| {
            let d = *at;
            *at += n;
            Some(d)
        })
        .collect();
    let mut all = vec![0u64; lens.iter().map(|&n| n as usize).sum()];
    {
        let mut recv = PartitionMut::new(&mut all[..], &lens[..], &displs[..]);
        comm.all_gather_varcount_into(&mine[..], &mut recv);
    }
    let mut samples: Vec<(u128, u64)> = all
        .chunks_exact(3)
        .map(|s| (((s[0] as u128) << 64) | s[1] as u128, s[2]))
        .collect();
    samples.sort_unstable();
    let mut out = Vec::with_capacity(ranks - 1);
    let mut cumulative = 0u64;
    let mut next = 1;
    for &(k, w) in &samples {
        // The sample starting at `k` opens rank `next`'s range once the ranks before hold their
        // share (ranges never split a block: all its particles have one key).
        while next < ranks && cumulative >= (next * total / ranks) as u64 {
            out.push(k);
            next += 1;
        }
        cumulative += w;
    }
    while out.len() < ranks - 1 {
        out.push(u128::MAX);
    }
    // Equal keys would give a rank an empty range: harmless.
    out
}

/// Sends copies of the owned particles whose cells lie within `cells` cells of another rank's
/// block to that rank (or every particle to every rank), and returns the ghosts received.
fn ghost_exchange<C: Communicator>(
    comm: &C,
    d: &Decomposition,
    owned: &Records,
    cells: usize,
    everything: bool,
    stats: &mut Stats,
) -> Result<Records, DistributedError> {
    let t = Instant::now();
    let ranks = comm.size() as usize;
    let me = comm.rank() as usize;
    let layout = owned.layout;
    let mut outbox = Outbox::new(ranks, layout.stride());
    let mut owner_cache: BlockMap<usize> = BlockMap::default();
    // Per block: whether every block near it is ours (then its particles send nothing).
    let mut quiet: BlockMap<bool> = BlockMap::default();
    // The blocks a cell's window can reach along each axis: `cells` cells are at most
    // ⌈cells / block⌉ blocks away, one more across a periodic face whose last block is partial.
    let span: [usize; 3] = std::array::from_fn(|a| {
        let n = d.grid.counts[a];
        let partial = d.grid.period()[a].is_some() && !n.is_multiple_of(d.block);
        cells.div_ceil(d.block) + partial as usize
    });
    let mut axes: [Vec<usize>; 3] = Default::default();
    let mut dest: Vec<usize> = Vec::new();
    for i in 0..owned.len() {
        let p = owned.position(i);
        dest.clear();
        if everything || 2 * cells + 1 >= usize::MAX / 8 {
            dest.extend((0..ranks).filter(|&r| r != me));
        } else {
            let c = d.grid.cell_of(&p);
            let b = [c[0] / d.block, c[1] / d.block, c[2] / d.block];
            let is_quiet = *quiet
                .entry(b)
                .or_insert_with(|| block_is_quiet(d, b, span, me, &mut owner_cache));
            if is_quiet {
                continue;
            }
            for (axis, out) in axes.iter_mut().enumerate() {
                d.window_blocks(axis, c[axis], cells, out);
            }
            for &bz in &axes[2] {
                for &by in &axes[1] {
                    for &bx in &axes[0] {
                        let nb = [bx, by, bz];
                        let r = *owner_cache.entry(nb).or_insert_with(|| d.owner_of_block(nb));
                        if r != me && !dest.contains(&r) {
                            dest.push(r);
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

/// The cells of the whole grid a rank's cell list must store: the bounding box of its owned
/// particles' cells and `reach` cells around it, clamped along an open axis, the whole axis along
/// a periodic one when it would wrap onto itself. `(first, count)` per axis.
fn window_of(grid: &Grid, owned: &Records, reach: usize) -> ([usize; 3], [usize; 3]) {
    let dim = owned.layout.dim;
    let mut lo = [usize::MAX; 3];
    let mut hi = [0usize; 3];
    for i in 0..owned.len() {
        let c = grid.global_cell_of(&owned.position(i));
        for a in 0..dim {
            lo[a] = lo[a].min(c[a]);
            hi[a] = hi[a].max(c[a]);
        }
    }
    let mut base = [0usize; 3];
    let mut count = [1usize; 3];
    for a in 0..dim {
        let n = grid.counts[a];
        if grid.period()[a].is_some() {
            let span = hi[a] - lo[a] + 1 + 2 * reach;
            if span >= n {
                (base[a], count[a]) = (0, n);
            } else {
                (base[a], count[a]) = ((lo[a] + n - reach) % n, span);
            }
        } else {
            let first = lo[a].saturating_sub(reach);
            let last = (hi[a] + reach).min(n - 1);
            (base[a], count[a]) = (first, last - first + 1);
        }
    }
    (base, count)
}

/// Whether every block within `span[a]` blocks of `b` along each axis `a` (wrapping or clamping as
/// the grid does) is
/// owned by `me`.
fn block_is_quiet(d: &Decomposition, b: [usize; 3], span: [usize; 3], me: usize, cache: &mut BlockMap<usize>) -> bool {
    let range = |axis: usize| -> Vec<usize> {
        if axis >= d.dim {
            return vec![0];
        }
        let nb = d.blocks[axis] as isize;
        let periodic = d.grid.period()[axis].is_some();
        let mut v = Vec::new();
        for o in -(span[axis] as isize)..=span[axis] as isize {
            let x = b[axis] as isize + o;
            let x = if periodic {
                x.rem_euclid(nb)
            } else if (0..nb).contains(&x) {
                x
            } else {
                continue;
            };
            if !v.contains(&(x as usize)) {
                v.push(x as usize);
            }
        }
        v
    };
    let (xs, ys, zs) = (range(0), range(1), range(2));
    for &z in &zs {
        for &y in &ys {
            for &x in &xs {
                let nb = [x, y, z];
                if *cache.entry(nb).or_insert_with(|| d.owner_of_block(nb)) != me {
                    return false;
                }
            }
        }
    }
    true
}

/// A rank's particle set and its field values, one vector per field.
type Local = (ParticleSet, Vec<Vec<f64>>);

/// The owned and ghost particles as one set in global index order (`None` if there are none),
/// laid out in `frame` when given, and their field values in that order.
fn merged(
    owned: &Records,
    ghosts: &Records,
    periodic: Option<&PeriodicBox>,
    frame: Option<Frame>,
) -> Result<Option<Local>, Error> {
    let all = union(owned, ghosts);
    if all.is_empty() {
        return Ok(None);
    }
    let layout = owned.layout;
    let dim = layout.dim;
    let s = layout.stride();
    let coords: Vec<f64> = all
        .iter()
        .flat_map(|r| r[1..1 + dim].iter().map(|&w| f64::from_bits(w)))
        .collect();
    let mut set =
        ParticleSet::new(dim, &coords)?.with_volumes(all.iter().map(|r| f64::from_bits(r[1 + dim])).collect())?;
    if layout.has_h {
        set = set.with_smoothing_lengths(all.iter().map(|r| f64::from_bits(r[2 + dim])).collect())?;
    }
    debug_assert!(all.iter().all(|r| r.len() == s));
    if let Some(b) = periodic {
        set = set.with_periodic_box(b.clone())?;
    }
    if let Some(f) = frame {
        set = set.with_frame(f);
    }
    let first = 2 + dim + layout.has_h as usize;
    let fields = (0..layout.fields)
        .map(|f| all.iter().map(|r| f64::from_bits(r[first + f])).collect())
        .collect();
    Ok(Some((set, fields)))
}

/// The records of both, in global index order (disjoint: a rank never receives its own).
fn union<'a>(owned: &'a Records, ghosts: &'a Records) -> Vec<&'a [u64]> {
    let mut all: Vec<&[u64]> = (0..owned.len())
        .map(|i| owned.record(i))
        .chain((0..ghosts.len()).map(|i| ghosts.record(i)))
        .collect();
    all.sort_unstable_by_key(|r| r[0]);
    all
}

/// The largest distance from an owned target to its `neighbours + 1`-th nearest particle of
/// `set` (infinite when `set` has too few): at least the true one, since `set` is part of the
/// whole.
fn farthest_needed(set: &ParticleSet, owned: &Records, neighbours: usize, periodic: Option<&PeriodicBox>) -> f64 {
    use rayon::prelude::*;
    let wanted = neighbours + 1;
    if set.len() < wanted {
        return f64::INFINITY;
    }
    (0..owned.len())
        .into_par_iter()
        .map_init(
            || (Vec::new(), Vec::new()),
            |(scratch, near), i| {
                let mut x = owned.position(i);
                match periodic {
                    None => set.index().nearest(&x, wanted, near),
                    Some(b) => {
                        b.wrap_point(&mut x);
                        set.index()
                            .nearest_periodic(set.positions(), b, &x, wanted, scratch, near)
                    }
                }
                near.last().map_or(f64::INFINITY, |&(d2, _)| d2.sqrt())
            },
        )
        .reduce(|| 0.0, f64::max)
}

/// An evaluation of no targets, for a rank that owns none.
fn empty_evaluation(dim: usize, config: &Config) -> Evaluation {
    let kept = match &config.derivatives {
        Some(d) => d.clone(),
        None => crate::multi_index::up_to(dim, config.order),
    };
    Evaluation {
        derivatives: kept,
        n_fields: 0,
        values: Vec::new(),
        outcomes: Vec::new(),
        scales: Vec::new(),
        neighbours: Vec::new(),
        order: config.order,
        order_used: None,
    }
}

/// Sends each owned target's results to the rank whose share it came from and assembles this
/// rank's share's results in its order.
fn send_back<C: Communicator>(
    comm: &C,
    owned: &Records,
    eval: &Evaluation,
    offsets: &[u64],
    n: usize,
    stats: &mut Stats,
) -> Result<Evaluation, Error> {
    let ranks = comm.size() as usize;
    let me = comm.rank() as usize;
    let n_fields = owned.layout.fields;
    let width = n_fields * eval.derivatives.len();
    const HEAD: usize = 7;
    let mut outbox = Outbox::new(ranks, HEAD + width);
    for t in 0..owned.len() {
        let g = owned.index(t);
        let r = offsets.partition_point(|&o| o <= g) - 1;
        let o = &eval.outcomes[t];
        let status = Status::ALL.iter().position(|&s| s == o.status).expect("a status") as u64;
        let flags = status | (o.rcond.is_some() as u64) << 8 | (o.lambda.is_some() as u64) << 9;
        let out = &mut outbox.to[r];
        out.extend([
            g - offsets[r],
            flags,
            o.rcond.unwrap_or(0.0).to_bits(),
            o.lambda.unwrap_or(0.0).to_bits(),
            eval.scales[t].to_bits(),
            eval.neighbours[t] as u64,
            eval.order_used(t) as u64,
        ]);
        out.extend(eval.values[t * width..(t + 1) * width].iter().map(|v| v.to_bits()));
    }
    let words = outbox.exchange(comm, stats)?;
    let stride = HEAD + width;
    let mut values = vec![0.0; n * width];
    let mut outcomes = vec![
        Outcome {
            status: Status::Ok,
            rcond: None,
            lambda: None,
        };
        n
    ];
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
        };
        scales[i] = f64::from_bits(r[4]);
        neighbours[i] = r[5] as u32;
        order_used[i] = r[6] as u32;
        for (v, &w) in values[i * width..(i + 1) * width].iter_mut().zip(&r[HEAD..]) {
            *v = f64::from_bits(w);
        }
        seen += 1;
    }
    debug_assert_eq!(seen, n, "rank {me}: every particle's result comes back once");
    let lowered = order_used.iter().any(|&k| k < eval.order);
    Ok(Evaluation {
        derivatives: eval.derivatives.clone(),
        n_fields,
        values,
        outcomes,
        scales,
        neighbours,
        order: eval.order,
        order_used: lowered.then_some(order_used),
    })
}
