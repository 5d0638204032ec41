//! A rank's local problem: its owned and ghost particles as one [`ParticleSet`] in global index
//! order, laid out in the global frame, and what it needs to know of it (how far a target's
//! `N + 1`-th nearest particle is; an evaluation of no targets).

use super::wire::Records;
use crate::approximator::Config;
use crate::error::Error;
use crate::eval::evaluation::Evaluation;
use crate::particles::ParticleSet;
use crate::periodic::PeriodicBox;
use crate::search::particles::Frame;

/// A rank's particle set and its field values, one vector per field.
pub(super) type Local = (ParticleSet, Vec<Vec<f64>>);

/// The owned and ghost particles as one set in global index order (`None` if there are none),
/// laid out in `frame` when given, and their field values in that order.
pub(super) fn merged(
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

/// The largest distance from a target (`targets`, as handed in: wrapped here in a periodic box)
/// to its `neighbours + 1`-th nearest particle of `set` (infinite when `set` has too few): at
/// least the true one, since `set` is part of the whole.
pub(super) fn farthest_needed(
    set: &ParticleSet,
    targets: &[[f64; 3]],
    neighbours: usize,
    periodic: Option<&PeriodicBox>,
) -> f64 {
    use rayon::prelude::*;
    let wanted = neighbours + 1;
    if set.len() < wanted {
        return f64::INFINITY;
    }
    targets
        .par_iter()
        .map_init(
            || (Vec::new(), Vec::new()),
            |(scratch, near), &x| {
                let mut x = x;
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
pub(super) fn empty_evaluation(dim: usize, config: &Config) -> Evaluation {
    let kept = match &config.derivatives {
        Some(d) => d.clone(),
        None => crate::multi_index::up_to(dim, config.order),
    };
    Evaluation::new(
        kept,
        0,
        (Vec::new(), Vec::new()),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        config.order,
    )
}
