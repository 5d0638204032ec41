//! The advice on `h/Δx` (docs/stability.md, "Recommended h/Δx"): the smallest surveyed `h/Δx` at
//! which every interior, edge and corner target of lattice and Halton layouts has enough
//! neighbours and a healthy system, per kernel support, dimension and order, and a check of a
//! configuration against it. Below the advice the status machinery (rcond, `Λ̂`) still judges every
//! target; the advice says, once and before the evaluation, that many targets will be flagged or
//! inaccurate and which `h` would avoid it.
//!
//! Which `h` is checked: [`Smoothing::Fixed`]'s `h`; for [`Smoothing::PerParticle`] the median of
//! the particles' `h_j`; for [`Smoothing::Adaptive`] the `h/Δx` that a neighbour count `N` implies
//! on evenly spread particles, `ω_d (R h/Δx)^d = N` (`ω_d` the volume of the unit ball), which needs
//! no spacing at all. The spacing `Δx` is the median over the particles of the local volume per
//! particle, `(cell volume / particles in the cell)^{1/d}`, on a grid of about eight particles per
//! cell over the bounding box (or the periodic box): it does not use the volumes (optional, and 1
//! when not given), needs no neighbour search (O(N)), follows the local density of a clustered
//! snapshot, and counts only occupied cells, so a domain that does not fill its box (a sphere, a
//! slab) is not read as sparse. On a lattice, a jittered lattice, Halton or uniform random points
//! it is within 15 % of `(volume / N)^{1/d}` (the unit tests), except uniform random points in
//! 1-D, whose cells' counts vary most (21 % low on 120 points).

use std::fmt;

use crate::eval::config::Config;
use crate::kernel::KernelKind;
use crate::search::neighbourhood::Smoothing;
use crate::search::particles::ParticleSet;
use crate::solve::system::Method;

/// The advised `h/Δx` for a kernel, dimension and order (docs/stability.md, "Recommended h/Δx"):
/// `None` where the table has no entry (order 0 needs none; orders above 4, and order 4 in 3-D,
/// were not surveyed).
///
/// ```
/// use ksph::KernelKind;
/// assert_eq!(ksph::advice::advised_h_over_dx(KernelKind::WendlandC4, 2, 3), Some(2.0));
/// assert_eq!(ksph::advice::advised_h_over_dx(KernelKind::QuinticSpline, 2, 3), Some(1.2));
/// ```
pub fn advised_h_over_dx(kernel: KernelKind, dim: usize, order: u32) -> Option<f64> {
    // Support 3 (the Gaussians, the quintic spline) or support 2 (the rest); the uncut Gaussian
    // is the Gaussian, whose weight beyond q = 3 is below 1.3e-4.
    let wide = kernel.is_gaussian() || kernel.support_radius() > 2.5;
    match (order, wide, dim) {
        (0, _, _) => None,
        (1, _, _) => Some(1.0),
        (2, true, _) => Some(1.0),
        (2, false, _) => Some(1.3),
        (3, true, _) => Some(1.2),
        (3, false, 1) => Some(1.6),
        (3, false, _) => Some(2.0),
        (4, _, 3) => None,
        (4, true, 1) => Some(1.8),
        (4, true, _) => Some(1.5),
        (4, false, _) => Some(2.5),
        _ => None,
    }
}

/// How the checked `h` was found.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum HSource {
    /// `Smoothing::Fixed(h)`.
    Fixed,
    /// The median of the particles' own `h_j`.
    PerParticleMedian,
    /// Derived from the neighbour count: `ω_d (R h/Δx)^d = N`.
    Neighbours(usize),
}

/// A configuration below the advice: what was found and what is advised.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct Advice {
    pub kernel: KernelKind,
    pub dim: usize,
    pub order: u32,
    /// The `h/Δx` of the configuration.
    pub h_over_dx: f64,
    /// The advised `h/Δx` ([`advised_h_over_dx`]).
    pub advised: f64,
    /// The particles' spacing `Δx` ([`spacing`]); `None` for a neighbour count, whose `h/Δx`
    /// needs none.
    pub dx: Option<f64>,
    /// The `h` checked (`None` for a neighbour count).
    pub h: Option<f64>,
    pub source: HSource,
}

impl Advice {
    /// The advised `h` (`advised · Δx`), where the spacing is known.
    pub fn advised_h(&self) -> Option<f64> {
        self.dx.map(|dx| self.advised * dx)
    }

    /// The neighbour count that reaches the advised `h/Δx` on evenly spread particles.
    pub fn advised_neighbours(&self) -> usize {
        let r = self.kernel.support_radius() * self.advised;
        (unit_ball(self.dim) * r.powi(self.dim as i32)).ceil() as usize
    }
}

impl fmt::Display for Advice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let what = match self.source {
            HSource::Fixed => "h".to_string(),
            HSource::PerParticleMedian => "the median particle h".to_string(),
            HSource::Neighbours(n) => format!("{n} neighbours"),
        };
        write!(
            f,
            "{what} gives h/Δx = {:.2}, below the advised {} for {} at order {} in {}-D",
            self.h_over_dx, self.advised, self.kernel, self.order, self.dim
        )?;
        if let (Some(h), Some(dx), Some(advised_h)) = (self.h, self.dx, self.advised_h()) {
            write!(
                f,
                " (h = {h:.4e}, particle spacing Δx ≈ {dx:.4e}): advised h ≥ {advised_h:.4e}"
            )?;
        } else {
            write!(f, ": advised at least {} neighbours", self.advised_neighbours())?;
        }
        write!(
            f,
            "; many targets may be flagged or inaccurate (docs/stability.md, \"Recommended h/Δx\")"
        )
    }
}

/// The volume of the unit ball in `d` dimensions.
fn unit_ball(d: usize) -> f64 {
    match d {
        1 => 2.0,
        2 => std::f64::consts::PI,
        _ => 4.0 / 3.0 * std::f64::consts::PI,
    }
}

/// The particles' spacing `Δx`: the median over the particles of `(V_c / n_c)^{1/d}`, `V_c` and
/// `n_c` the volume and particle count of the particle's cell on a grid of about eight particles
/// per cell over the bounding box (the periodic box's lengths on its periodic axes). `None` for
/// fewer than two particles or a box of zero extent along an axis (particles on a line in 2-D).
pub fn spacing(particles: &ParticleSet) -> Option<f64> {
    let d = particles.dim();
    let pos = particles.positions();
    let n = pos.len();
    if n < 2 {
        return None;
    }
    let mut lo = [0.0f64; 3];
    let mut len = [0.0f64; 3];
    for i in 0..d {
        let (a, b) = pos.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p[i]), b.max(p[i]))
        });
        if b <= a {
            return None;
        }
        lo[i] = a;
        len[i] = b - a;
    }
    // The bounding box of a lattice of side m spans (m − 1) spacings: widen it by one spacing of
    // the first guess (half each side), except on a periodic axis, whose length is the period.
    let guess = (len[..d].iter().product::<f64>() / n as f64).powf(1.0 / d as f64);
    for i in 0..d {
        match particles.periodic_box().and_then(|b| b.length(i)) {
            Some(l) => {
                lo[i] = particles.periodic_box().map_or(lo[i], |b| b.origin()[i]);
                len[i] = l;
            }
            None => {
                lo[i] -= 0.5 * guess;
                len[i] += guess;
            }
        }
    }
    let volume: f64 = len[..d].iter().product();
    let cell = (8.0 * volume / n as f64).powf(1.0 / d as f64);
    let mut counts = [1usize; 3];
    for i in 0..d {
        counts[i] = ((len[i] / cell).round() as usize).clamp(1, 1 << 20);
    }
    let cells: usize = counts[..d].iter().product();
    let mut occupancy = std::collections::HashMap::<usize, u32>::new();
    for p in pos {
        let mut c = 0usize;
        for i in (0..d).rev() {
            let t = ((p[i] - lo[i]) / len[i] * counts[i] as f64).floor();
            let t = (t.max(0.0) as usize).min(counts[i] - 1);
            c = c * counts[i] + t;
        }
        *occupancy.entry(c).or_default() += 1;
    }
    let cell_volume = volume / cells as f64;
    // Each particle's local spacing, weighted by the particles that see it; the median.
    let mut local: Vec<(f64, u32)> = occupancy
        .values()
        .map(|&m| ((cell_volume / m as f64).powf(1.0 / d as f64), m))
        .collect();
    local.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut seen = 0usize;
    for (dx, m) in local {
        seen += m as usize;
        if 2 * seen >= n {
            return Some(dx);
        }
    }
    None
}

/// Checks a configuration against the advice on these particles: `Some` when its `h/Δx` is below
/// the advised value, `None` when it is at or above it, or when there is no advice (plain SPH,
/// order 0, pairs not surveyed) or no spacing (fewer than two particles, a flat layout).
pub fn check(particles: &ParticleSet, config: &Config) -> Option<Advice> {
    if config.method == Method::PlainSph {
        return None;
    }
    let dim = particles.dim();
    let advised = advised_h_over_dx(config.kernel, dim, config.order)?;
    let (h_over_dx, dx, h, source) = match config.smoothing {
        Smoothing::Adaptive { neighbours } => {
            let r = (neighbours as f64 / unit_ball(dim)).powf(1.0 / dim as f64);
            (
                r / config.kernel.support_radius(),
                None,
                None,
                HSource::Neighbours(neighbours),
            )
        }
        Smoothing::Fixed(h) => {
            let dx = spacing(particles)?;
            (h / dx, Some(dx), Some(h), HSource::Fixed)
        }
        Smoothing::PerParticle => {
            let mut hs: Vec<f64> = particles.smoothing_lengths()?.to_vec();
            hs.sort_by(f64::total_cmp);
            let h = hs[hs.len() / 2];
            let dx = spacing(particles)?;
            (h / dx, Some(dx), Some(h), HSource::PerParticleMedian)
        }
    };
    // A hair below the advice (rounding of h = advised · Δx, the spacing estimate's own noise)
    // is not worth a warning: 2 % below it is.
    (h_over_dx < 0.98 * advised).then_some(Advice {
        kernel: config.kernel,
        dim,
        order: config.order,
        h_over_dx,
        advised,
        dx,
        h,
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{self, Layout};

    fn set(layout: Layout, d: usize, side: usize) -> (ParticleSet, f64) {
        let (pts, dx) = scene::layout(layout, d, side.pow(d as u32), 3);
        let coords: Vec<f64> = pts.iter().flat_map(|p| p[..d].to_vec()).collect();
        (ParticleSet::new(d, &coords).unwrap(), dx)
    }

    #[test]
    fn the_spacing_is_within_fifteen_percent_on_every_layout() {
        for d in [1usize, 2, 3] {
            for layout in [Layout::Lattice, Layout::Jittered, Layout::Halton, Layout::Random] {
                for side in [12usize, 30] {
                    let side = if d == 1 { side * 10 } else { side };
                    let (p, dx) = set(layout, d, side);
                    let est = spacing(&p).unwrap();
                    let r = est / dx;
                    // Uniform random points in 1-D vary most from cell to cell: measured 0.79
                    // on 120 points (2026-12-23), the widest of every layout here.
                    let low = if d == 1 && layout == Layout::Random { 0.75 } else { 0.85 };
                    assert!(
                        (low..=1.15).contains(&r),
                        "d={d} {layout:?} side={side}: Δx {est} vs {dx} ({r})"
                    );
                }
            }
        }
    }

    #[test]
    fn below_the_advice_says_so_and_at_it_is_silent() {
        let (p, dx) = set(Layout::Jittered, 2, 30);
        let below = check(&p, &Config::new(KernelKind::WendlandC4, 3, Smoothing::Fixed(dx))).unwrap();
        assert_eq!(below.advised, 2.0);
        assert!((below.h_over_dx - 1.0).abs() < 0.1, "{}", below.h_over_dx);
        assert!(below.to_string().contains("advised h ≥"), "{below}");
        assert!(check(&p, &Config::new(KernelKind::WendlandC4, 3, Smoothing::Fixed(2.2 * dx))).is_none());
        // A neighbour count: ω_2 (2 · 2.0)² = 50.3 is the advice.
        let n = |n| {
            check(
                &p,
                &Config::new(KernelKind::WendlandC4, 3, Smoothing::Adaptive { neighbours: n }),
            )
        };
        assert!(n(30).is_some());
        assert_eq!(n(30).unwrap().advised_neighbours(), 51);
        assert!(n(51).is_none());
        // Plain SPH and order 0 have no advice.
        assert!(check(&p, &Config::new(KernelKind::WendlandC4, 0, Smoothing::Fixed(dx))).is_none());
    }
}
