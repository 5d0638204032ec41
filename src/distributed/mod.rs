//! `ksph::distributed` (feature `mpi`): the fields of particles held distributed over the ranks
//! of an MPI communicator, evaluated at the particles ([`evaluate_at_particles`]) or at targets
//! held distributed too ([`evaluate_at`]), bit for bit what one process holding every particle
//! computes (docs/distributed.md).
//!
//! Each rank hands in its share, the particles `offset_r .. offset_r + n_r` of the global order
//! (shares in rank order; a rank may hold none), and for [`evaluate_at`] its share of the
//! targets. Then:
//! 1. one global grid: the bounding box, the particle count and the largest smoothing length are
//!    agreed by reductions, so every rank lays out the grid the single-process run would
//!    (`cells.rs`: one origin, one cell size; targets do not enter it, as they do not in one
//!    process);
//! 2. blocks of `BLOCK^d` cells ordered along a Morton curve are split into ranges of about equal
//!    particle counts (weighted regular samples), and each particle goes to its block's owner;
//!    so does each target, by its cell (clamped into the grid, wrapped into a periodic box, as
//!    one process places it), so that all targets of a cell are evaluated together;
//! 3. ghosts: every owned cell sends its whole particles to the owners of the cells within
//!    `reach` cells of it (whole cells, so each rank's cell list holds exactly the candidates the
//!    single-process one holds around the cells it owns, with or without particles);
//! 4. each rank builds a [`ParticleSet`](crate::particles::ParticleSet) of its owned and ghost
//!    particles in global index order, laid out in the global frame, and evaluates its targets
//!    with the unchanged [`Approximator`]: a target's result depends only on its neighbours and
//!    the order they are summed in, and both are the single-process ones;
//! 5. results go back to the rank that handed the target in, in its order.
//!
//! The files, each importing only those listed after it: this one (the API and the driver's
//! phases), `exchange.rs` (the exchanges: particles and targets to owners, ghosts, results
//! back), `local.rs` (a rank's particle set), `decomposition.rs` (grid, blocks, Morton keys,
//! splitters, windows), `reach.rs` (how far the ghosts reach), `wire.rs` (records and
//! `MPI_Alltoallv`), `types.rs` (the public types and the agreement on failures).
//!
//! The reach: fixed `h`, `R h` (two cells of the pipeline's grid); per-particle `h`, `R max h_j`
//! over all particles (a reduction); a neighbour count, the largest distance to a target's
//! `N+1`-th nearest particle among those a rank holds after a first exchange (an upper bound of
//! the true one), then a second exchange that widens the ghosts to it where needed. With
//! `Support::Adaptive`, times its largest factor.

mod decomposition;
mod exchange;
mod local;
mod reach;
mod types;
mod wire;

pub use types::{DistributedError, Share, Stats};

use crate::approximator::{Approximator, Config};
use crate::error::Error;
use crate::eval::evaluation::Evaluation;
use crate::kernel::Kernel;
use crate::neighbourhood::Smoothing;
use crate::particles::ParticleSet;
use crate::periodic::PeriodicBox;
use crate::search::particles::Frame;
use decomposition::{Decomposition, Window, layout, splitters, window_of};
use exchange::{OwnedTargets, ghost_exchange, lend_a_particle, scatter_particles, scatter_targets, send_back};
use local::{empty_evaluation, farthest_needed, merged};
use mpi::collective::SystemOperation;
use mpi::traits::{Communicator, CommunicatorCollectives};
use reach::{Reach, reach_for, support_factor};
use std::time::Instant;
use types::agree;
use wire::{Layout, Records};

/// Evaluates every kept derivative of every field at the particles of every rank's share;
/// returns this share's results, in its order, and what this rank did. Collective: every rank of
/// `comm` calls it with the same `periodic` and `config`. A rank whose share or work fails
/// returns [`DistributedError::Here`], every other rank [`DistributedError::Elsewhere`].
///
/// The same as [`evaluate_at`] with each rank's particles as its targets, without moving them
/// twice.
pub fn evaluate_at_particles<C: CommunicatorCollectives>(
    comm: &C,
    share: &Share<'_>,
    periodic: Option<&PeriodicBox>,
    config: &Config,
) -> Result<(Evaluation, Stats), DistributedError> {
    run(comm, share, Wanted::Particles, periodic, config)
}

/// Evaluates every kept derivative of every field at `targets` (row-major `m × dim`, this rank's
/// share of the targets; any rank may hand in none), from the particles of every rank's share.
/// Returns the results at this rank's targets, in their order: bit for bit what
/// [`Approximator::evaluate`] computes at them in one process holding every particle (the shares
/// in rank order) with the same `periodic` and `config`. Collective, like
/// [`evaluate_at_particles`]; errors about a target name its index among this rank's.
///
/// The grid is the particles' (their bounding box, as in one process): a target outside it is
/// evaluated in the grid's cell nearest to it, as one process evaluates it, and one in a periodic
/// box at its image in the box.
pub fn evaluate_at<C: CommunicatorCollectives>(
    comm: &C,
    share: &Share<'_>,
    targets: &[f64],
    periodic: Option<&PeriodicBox>,
    config: &Config,
) -> Result<(Evaluation, Stats), DistributedError> {
    run(comm, share, Wanted::Points(targets), periodic, config)
}

/// Where the results are wanted.
#[derive(Clone, Copy)]
enum Wanted<'a> {
    /// At the particles of every share.
    Particles,
    /// At this rank's targets, row-major.
    Points(&'a [f64]),
}

/// What every rank agrees on before the decomposition.
struct Global {
    /// Each rank's first particle in the global order, and the total at the end.
    offsets: Vec<u64>,
    /// The bounding box and count of all particles: the single-process grid's frame.
    frame: Frame,
    /// The largest per-particle smoothing length of all particles (0 without them).
    h_max: f64,
}

/// The driver: each phase one function, every collective in the same order on every rank.
fn run<C: CommunicatorCollectives>(
    comm: &C,
    share: &Share<'_>,
    wanted: Wanted<'_>,
    periodic: Option<&PeriodicBox>,
    config: &Config,
) -> Result<(Evaluation, Stats), DistributedError> {
    let mut stats = Stats::default();
    let clock = Instant::now();
    let dim = share.dim;
    // The share (and the targets) checked as one process would check them (share-local indices).
    let kernel = agree(comm, check(share, wanted, periodic, config))?;
    let global = agree_on_frame(comm, share)?;
    let reach = reach_for(
        config,
        kernel.support_radius(),
        global.h_max,
        &global.frame,
        dim,
        periodic,
    );
    let total = global.frame.len;
    let everything = matches!(config.smoothing, Smoothing::Adaptive { neighbours } if total <= neighbours + 1);
    let (decomposition, keys) = decompose(comm, share, &reach, &global.frame, periodic, &mut stats);
    stats.decomposition += clock.elapsed().as_secs_f64();

    // Particles (and targets) to their owners.
    let t = Instant::now();
    // The same record layout on every rank, from the configuration (a rank with no particles
    // has no smoothing lengths to show for it).
    let layout = Layout {
        dim,
        has_h: matches!(config.smoothing, Smoothing::PerParticle),
        fields: share.fields.len(),
    };
    let me = comm.rank() as usize;
    let owned = scatter_particles(
        comm,
        share,
        &decomposition,
        &keys,
        global.offsets[me],
        layout,
        &mut stats,
    )?;
    stats.owned = owned.len();
    stats.exchange += t.elapsed().as_secs_f64();
    let targets = match wanted {
        Wanted::Particles => OwnedTargets::of_particles(&owned, global.offsets, share.len()),
        Wanted::Points(points) => {
            let t = Instant::now();
            let targets = scatter_targets(comm, points, dim, &decomposition, periodic, &mut stats)?;
            stats.exchange += t.elapsed().as_secs_f64();
            targets
        }
    };
    stats.targets = targets.len();

    let mut ghosts = gather_ghosts(
        comm,
        &decomposition,
        &owned,
        &targets,
        &reach,
        everything,
        periodic,
        config,
        &mut stats,
    )?;
    // A rank with targets and no particle near any of them still needs a particle set.
    let lent = match wanted {
        Wanted::Particles => false,
        Wanted::Points(_) => {
            let needs = targets.len() > 0 && owned.len() + ghosts.len() == 0;
            lend_a_particle(comm, &owned, &mut ghosts, needs, &mut stats)?
        }
    };
    let mut frame = global.frame;
    frame.window = store_window(
        comm,
        &decomposition,
        &owned,
        &mut ghosts,
        &targets,
        &reach,
        lent,
        periodic,
        &mut stats,
    )?;
    stats.ghosts = ghosts.len();

    let evaluation = evaluate_owned(comm, &owned, &ghosts, &targets, frame, periodic, config, &mut stats)?;

    // Results back to the ranks the targets came from, in their order.
    let t = Instant::now();
    let back = send_back(comm, &targets, &evaluation, layout.fields, &mut stats);
    let evaluation = agree(comm, back)?;
    stats.exchange += t.elapsed().as_secs_f64();
    Ok((evaluation, stats))
}

/// The share checked as one process would: its particle set, the configuration and the targets
/// (errors name share-local particle and target indices). Returns the kernel.
fn check(
    share: &Share<'_>,
    wanted: Wanted<'_>,
    periodic: Option<&PeriodicBox>,
    config: &Config,
) -> Result<Kernel, Error> {
    let dim = share.dim;
    if !(1..=3).contains(&dim) {
        return Err(Error::Dimension { dim });
    }
    let kernel = Kernel::new(config.kernel, dim, config.order)?;
    if let Wanted::Points(targets) = wanted {
        // `Approximator::evaluate`'s checks of its targets, in its order.
        if !targets.len().is_multiple_of(dim) {
            return Err(Error::TargetDimension {
                expected: dim,
                found: targets.len() % dim,
            });
        }
        crate::search::particles::points(dim, targets, "target")?;
    }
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

/// The shares' offsets, the global bounding box and the largest smoothing length (reductions);
/// an error everywhere if there is no particle at all.
fn agree_on_frame<C: CommunicatorCollectives>(comm: &C, share: &Share<'_>) -> Result<Global, DistributedError> {
    let dim = share.dim;
    let ranks = comm.size() as usize;
    let mut counts = vec![0u64; ranks];
    comm.all_gather_into(&(share.len() as u64), &mut counts[..]);
    let mut offsets = vec![0u64; ranks + 1];
    for r in 0..ranks {
        offsets[r + 1] = offsets[r] + counts[r];
    }
    let total = offsets[ranks] as usize;
    agree(
        comm,
        if total == 0 {
            Err(Error::EmptyParticleSet)
        } else {
            Ok(())
        },
    )?;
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
    let frame = Frame {
        lo: glo,
        hi: ghi,
        len: total,
        window: None,
    };
    Ok(Global { offsets, frame, h_max })
}

/// The global grid, its blocks and the splitters between ranks; with each particle's block key
/// (computed once: for the splitters and for its owner).
fn decompose<C: CommunicatorCollectives>(
    comm: &C,
    share: &Share<'_>,
    reach: &Reach,
    frame: &Frame,
    periodic: Option<&PeriodicBox>,
    stats: &mut Stats,
) -> (Decomposition, Vec<u128>) {
    let dim = share.dim;
    let grid = layout(dim, reach, frame, periodic);
    stats.grid_cells = grid.cells();
    let mut decomposition = Decomposition::new(grid, dim, comm.size() as usize);
    let keys: Vec<u128> = share
        .coords
        .chunks_exact(dim)
        .map(|c| {
            let mut p = [0.0; 3];
            p[..dim].copy_from_slice(c);
            decomposition.key_of(&p)
        })
        .collect();
    decomposition.splitters = splitters(comm, &keys, frame.len);
    (decomposition, keys)
}

/// The ghosts of the first exchange, and for a neighbour count the second look: if a target's
/// `N + 1`-th nearest particle (an upper bound from what the rank holds) lies beyond the ghost
/// cells anywhere, a second exchange widens them to it.
#[allow(clippy::too_many_arguments)]
fn gather_ghosts<C: CommunicatorCollectives>(
    comm: &C,
    decomposition: &Decomposition,
    owned: &Records,
    targets: &OwnedTargets,
    reach: &Reach,
    everything: bool,
    periodic: Option<&PeriodicBox>,
    config: &Config,
    stats: &mut Stats,
) -> Result<Records, DistributedError> {
    let mut ghosts = ghost_exchange(comm, decomposition, owned, reach.cells, everything, stats)?;
    stats.ghost_exchanges = 1;
    let Smoothing::Adaptive { neighbours } = config.smoothing else {
        return Ok(ghosts);
    };
    if everything {
        return Ok(ghosts);
    }
    let t = Instant::now();
    let local = merged(owned, &ghosts, periodic, None);
    let needed = match &local {
        _ if targets.len() == 0 => 0.0,
        Ok(Some((set, _))) => {
            let points: Vec<[f64; 3]> = (0..targets.len()).map(|i| targets.point(i)).collect();
            farthest_needed(set, &points, neighbours, periodic) * support_factor(config)
        }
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
        ghosts = ghost_exchange(comm, decomposition, owned, cells, false, stats)?;
        stats.ghost_exchanges = 2;
    }
    Ok(ghosts)
}

/// The fused pipeline's cell list stores only this rank's window of the whole grid: the cells of
/// its owned particles and targets and `reach` cells around them (ghosts beyond it, sent for a
/// neighbouring block, are never read, and are dropped). The whole grid for a rank that was lent
/// a particle (it must sit in its own cell). Collective (an agreement on the window's size).
#[allow(clippy::too_many_arguments)]
fn store_window<C: Communicator>(
    comm: &C,
    decomposition: &Decomposition,
    owned: &Records,
    ghosts: &mut Records,
    targets: &OwnedTargets,
    reach: &Reach,
    lent: bool,
    periodic: Option<&PeriodicBox>,
    stats: &mut Stats,
) -> Result<Option<Window>, DistributedError> {
    if !reach.pipeline || lent || owned.len() + targets.len() == 0 {
        agree(comm, Ok(()))?;
        return Ok(None);
    }
    let grid = &decomposition.grid;
    let points = (0..owned.len())
        .map(|i| owned.position(i))
        .chain((0..targets.len()).map(|i| targets.located(i, periodic)));
    let window = window_of(grid, points, reach.cells);
    let stored = grid.windowed(window.0, window.1);
    let cells: usize = window.1[..grid.dim].iter().product();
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
    stats.stored_cells = cells;
    Ok(Some(window))
}

/// The unchanged single-process evaluation of this rank's targets on its particle set.
#[allow(clippy::too_many_arguments)]
fn evaluate_owned<C: Communicator>(
    comm: &C,
    owned: &Records,
    ghosts: &Records,
    targets: &OwnedTargets,
    frame: Frame,
    periodic: Option<&PeriodicBox>,
    config: &Config,
    stats: &mut Stats,
) -> Result<Evaluation, DistributedError> {
    let t = Instant::now();
    let local = agree(comm, merged(owned, ghosts, periodic, Some(frame)))?;
    let result = match &local {
        Some((set, fields)) => {
            let refs: Vec<&[f64]> = fields.iter().map(Vec::as_slice).collect();
            Approximator::new(set, config.clone()).and_then(|a| a.evaluate(&targets.coords, &refs))
        }
        None => {
            debug_assert_eq!(
                targets.len(),
                0,
                "a rank with targets holds particles (lent one if need be)"
            );
            Ok(empty_evaluation(owned.layout.dim, config))
        }
    };
    let evaluation = agree(comm, result)?;
    stats.evaluate = t.elapsed().as_secs_f64();
    Ok(evaluation)
}
