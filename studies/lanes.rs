//! How many lanes of the fused pipeline do useful work, per scene (issue 24's first point;
//! docs/performance.md, "Where the cycles go").
//!
//! `cargo run --release -p ksph-studies --example lanes [-- KERNEL H_OVER_DX]` (default
//! Gaussian, h = 1.3 Δx, the scenes of benches/peers: Halton points, 2-D 256², 3-D 32³, targets
//! at the particles). For each scene it prints, per target, the candidates of its group (the
//! particles of the 3^d cells of side ≥ R h around its cell) and those strictly inside the
//! support, with the fraction of lanes doing useful work in each pass: the 2-D accumulation
//! screens every candidate lane; the 3-D path first compacts (a pass over every candidate lane),
//! then accumulates over the compacted lanes only. The order k does not change these counts.

use ksph::diagnostics::lane_use;
use ksph::scene::{Layout, layout};
use ksph::{KernelKind, ParticleSet};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let kind: KernelKind = args.first().map_or("gaussian", |s| s.as_str()).parse().expect("KERNEL");
    let hdx: f64 = args.get(1).map_or(1.3, |s| s.parse().expect("H_OVER_DX"));
    println!(
        "kernel {kind:?}, h = {hdx} Δx, {} lanes per vector",
        ksph::diagnostics::LANES
    );
    println!("| scene | candidates / target | inside / target | useful lanes: screened candidates | compacted |");
    println!("|---|---|---|---|---|");
    for (dim, n) in [(2usize, 65536usize), (3, 32768)] {
        let (pts, dx) = layout(Layout::Halton, dim, n, 0);
        let coords: Vec<f64> = pts.iter().flat_map(|p| p[..dim].to_vec()).collect();
        let particles = ParticleSet::new(dim, &coords)
            .and_then(|p| p.with_volumes(vec![1.0 / n as f64; n]))
            .expect("the scene's particles");
        let radius = kind.support_radius() * hdx * dx;
        let u = lane_use(&particles, radius, &pts).expect("the pipeline's cell list");
        let per = |v: u64| v as f64 / n as f64;
        println!(
            "| {dim}-D, {n} | {:.1} ({:.1} lanes) | {:.1} ({:.1} lanes) | {:.1} % | {:.1} % |",
            per(u.candidates),
            per(u.candidate_lanes),
            per(u.inside),
            per(u.inside_lanes),
            100.0 * u.inside as f64 / u.candidate_lanes as f64,
            100.0 * u.inside as f64 / u.inside_lanes as f64,
        );
    }
}
