//! The decomposition: one global grid (the single-process run's), its blocks of up to `BLOCK^d`
//! cells ordered along a Morton curve, the splitters that cut the curve into one range per rank,
//! and the geometry of ownership (which blocks a cell's window touches, a rank's window of
//! cells).

use super::reach::Reach;
use crate::periodic::PeriodicBox;
use crate::search::cells::Grid;
use crate::search::particles::Frame;
use mpi::datatype::PartitionMut;
use mpi::traits::CommunicatorCollectives;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// A multiplicative hash for block coordinates (small integers, not chosen by an adversary):
/// the maps of blocks are looked up once per owned particle, where SipHash would cost more than
/// the rest of the lookup.
#[derive(Default)]
pub(super) struct BlockHasher(u64);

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

pub(super) type BlockMap<V> = HashMap<[usize; 3], V, BuildHasherDefault<BlockHasher>>;

/// Cells per block side at most: the unit of ownership. Large enough that most blocks'
/// neighbours are owned by the same rank (their particles are then never looked at for ghosts),
/// small enough (8^3 cells, about a thousand particles in 3-D) to balance work finely; smaller
/// on small grids, so that every rank gets many blocks.
const BLOCK: usize = 8;

/// Blocks per rank at least, where the grid has that many cells.
const BLOCKS_PER_RANK: usize = 64;

/// Regular samples per rank for the splitters of the Morton order.
const SAMPLES: usize = 1024;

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
pub(super) struct Decomposition {
    pub grid: Grid,
    pub dim: usize,
    /// Cells per block side.
    pub block: usize,
    bits: u32,
    /// Blocks per axis.
    pub blocks: [usize; 3],
    /// `splitters[r]` is the first key of rank `r + 1`.
    pub splitters: Vec<u128>,
}

impl Decomposition {
    /// The blocks of `grid` for `ranks` ranks (splitters still to be found): `BLOCK` cells per
    /// side, halved until every rank can get `BLOCKS_PER_RANK` blocks.
    pub fn new(grid: Grid, dim: usize, ranks: usize) -> Decomposition {
        let grid_cells = grid.counts;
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
        Decomposition {
            grid,
            dim,
            block,
            bits,
            blocks,
            splitters: Vec::new(),
        }
    }

    /// The Morton key of the block holding `p` (clamped into the grid, as a target's cell is).
    pub fn key_of(&self, p: &[f64; 3]) -> u128 {
        self.key(self.block_of(p))
    }

    /// The rank whose range holds `key`.
    pub fn owner_of_key(&self, key: u128) -> usize {
        self.splitters.partition_point(|&s| s <= key)
    }

    fn block_of(&self, p: &[f64; 3]) -> [usize; 3] {
        let c = self.grid.cell_of(p);
        [c[0] / self.block, c[1] / self.block, c[2] / self.block]
    }

    fn key(&self, b: [usize; 3]) -> u128 {
        morton([b[0] as u64, b[1] as u64, b[2] as u64], self.dim, self.bits)
    }

    pub fn owner_of_block(&self, b: [usize; 3]) -> usize {
        self.owner_of_key(self.key(b))
    }

    /// Along `axis`, the blocks holding the cells within `reach` cells of cell `c` (wrapping
    /// along a periodic axis, clamped along an open one), appended to `out`.
    pub fn window_blocks(&self, axis: usize, c: usize, reach: usize, out: &mut Vec<usize>) {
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

/// The decomposition's grid: the pipeline's own for fixed `h` (so that ghost cells are its
/// cells), else the same layout, coarsened until it has few enough cells.
pub(super) fn layout(dim: usize, reach: &Reach, frame: &Frame, periodic: Option<&PeriodicBox>) -> Grid {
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
pub(super) fn splitters<C: CommunicatorCollectives>(comm: &C, keys: &[u128], total: usize) -> Vec<u128> {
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

/// A window of the grid: its first cell and its cell count along each axis (`Grid::windowed`).
pub(super) type Window = ([usize; 3], [usize; 3]);

/// The cells of the whole grid a rank's cell list must store: the bounding box of the cells of
/// `points` (its owned particles and targets) and `reach` cells around it, clamped along an open
/// axis, the whole axis along a periodic one when it would wrap onto itself. `(first, count)` per
/// axis.
pub(super) fn window_of(grid: &Grid, points: impl Iterator<Item = [f64; 3]>, reach: usize) -> Window {
    let dim = grid.dim;
    let mut lo = [usize::MAX; 3];
    let mut hi = [0usize; 3];
    for p in points {
        let c = grid.global_cell_of(&p);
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
pub(super) fn block_is_quiet(
    d: &Decomposition,
    b: [usize; 3],
    span: [usize; 3],
    me: usize,
    cache: &mut BlockMap<usize>,
) -> bool {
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
