//! Auditing a particle layout: does it reproduce polynomials to the order asked for, target by
//! target, and where does plain SPH lose consistency?
//!
//! `cargo run --release -p ksph --example audit_layout`
//!
//! A 40 × 40 lattice with a ragged hole in the middle (particles removed), Wendland C4 at
//! h = 2 Δx, order 2. The audit runs every monomial of degree ≤ 2 through the solve and the
//! stencils and compares the scaled reproduction error with the bound `C ε κ₁(Â)`; it also
//! reports the rcond distribution and the moment defects of the uncorrected kernel. The
//! `ksph audit` command prints the same with maps.

use ksph::audit::{AuditOptions, audit};
use ksph::{Approximator, Config, KernelKind, ParticleSet, Smoothing};

fn main() -> Result<(), ksph::Error> {
    let n = 40;
    let dx = 1.0 / (n - 1) as f64;
    let coords: Vec<f64> = (0..n * n)
        .map(|i| [(i % n) as f64 * dx, (i / n) as f64 * dx])
        .filter(|p| ((p[0] - 0.5).powi(2) + (p[1] - 0.45).powi(2)).sqrt() > 0.12 + 0.03 * (9.0 * p[0]).sin())
        .flatten()
        .collect();
    let count = coords.len() / 2;
    let particles = ParticleSet::new(2, &coords)?.with_volumes(vec![dx * dx; count])?;
    let config = Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(2.0 * dx));
    let approx = Approximator::new(&particles, config)?;
    let report = audit(&approx, &coords, &AuditOptions::default())?;

    println!("{count} particles (a lattice with a hole), Wendland C4, h = 2 Δx, order 2");
    for (status, c) in report.status_counts().into_iter().filter(|&(_, c)| c > 0) {
        println!("  {c:5} targets {status}");
    }
    if let Some(r) = report.rcond() {
        println!("  rcond: min {:.2e}, median {:.2e}", r.min, r.median);
    }
    for t in report.worst_conditioned(3) {
        let x = &coords[2 * t..2 * t + 2];
        println!("  worst conditioned: target {t} at ({:.3}, {:.3})", x[0], x[1]);
    }
    if let Some(d) = report.zeroth_moment_defects() {
        println!(
            "  uncorrected kernel, |Σ K ΔΩ − 1|: median {:.2e}, max {:.2e}",
            d.median, d.max
        );
    }
    println!(
        "  largest scaled reproduction error {:.2e}, {} target(s) above the bound: {}",
        report.max_scaled_error(),
        report.failed_targets(),
        if report.passed() {
            "reproduces polynomials of degree ≤ 2"
        } else {
            "FAILS"
        }
    );
    Ok(())
}
