//! Stencils: factor each target's system once, then apply the weights to many fields — here a
//! time series of 50 snapshots of a travelling wave on the same particles.
//!
//! `cargo run --release -p ksph --example stencils_many_fields`
//!
//! Building the stencils costs about as much as one evaluation; every further field costs only
//! a sparse product (one multiply-add per neighbour and kept derivative). The example prints
//! both times and checks the Laplacian of every snapshot against the exact one.

use ksph::scene::{Layout, layout};
use ksph::{Approximator, Config, KernelKind, MultiIndex, ParticleSet, Smoothing};
use std::time::Instant;

fn main() -> Result<(), ksph::Error> {
    let (pts, dx) = layout(Layout::Halton, 2, 20_000, 0);
    let coords: Vec<f64> = pts.iter().flat_map(|p| [p[0], p[1]]).collect();
    let n = pts.len();
    let particles = ParticleSet::new(2, &coords)?.with_volumes(vec![1.0 / n as f64; n])?;
    let (xx, yy) = (MultiIndex([2, 0, 0]), MultiIndex([0, 2, 0]));
    // Only the Laplacian's rows: order 2, two kept derivatives.
    let config = Config::new(KernelKind::Gaussian, 2, Smoothing::Fixed(1.3 * dx)).derivatives(vec![xx, yy]);
    let approx = Approximator::new(&particles, config)?;

    let t = Instant::now();
    let stencils = approx.stencils_at_particles()?;
    let build = t.elapsed();

    // f(x, y, t) = sin(4x − t) cos(3y): its Laplacian is −25 f.
    let snapshots: Vec<Vec<f64>> = (0..50)
        .map(|s| {
            pts.iter()
                .map(|p| (4.0 * p[0] - 0.1 * s as f64).sin() * (3.0 * p[1]).cos())
                .collect()
        })
        .collect();
    let fields: Vec<&[f64]> = snapshots.iter().map(|f| f.as_slice()).collect();
    let t = Instant::now();
    let eval = stencils.apply(&fields)?;
    let apply = t.elapsed();

    let mut worst = 0.0f64;
    for (s, f) in snapshots.iter().enumerate() {
        for (i, p) in pts.iter().enumerate() {
            // Interior targets only: the boundary band has its own (larger, still consistent) error.
            if p[0].min(p[1]).min(1.0 - p[0]).min(1.0 - p[1]) < 4.0 * dx {
                continue;
            }
            if let Some(d) = eval.row(i, s) {
                worst = worst.max((d[0] + d[1] + 25.0 * f[i]).abs());
            }
        }
    }
    println!(
        "{n} particles: stencils built in {:.1} ms ({} weights), applied to {} fields in {:.1} ms \
         ({:.2} ms per field); largest interior Laplacian error {worst:.2e} (|Δf| ≤ 25)",
        build.as_secs_f64() * 1e3,
        stencils.stored_weights(),
        fields.len(),
        apply.as_secs_f64() * 1e3,
        apply.as_secs_f64() * 1e3 / fields.len() as f64
    );
    Ok(())
}
