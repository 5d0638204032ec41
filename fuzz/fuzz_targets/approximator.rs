//! Fuzz target: bytes → particles, volumes, smoothing lengths, a configuration, targets and a
//! field → `ParticleSet`, `Approximator::new`, `evaluate`, `stencils`, `Stencils::apply`. Each call
//! returns a typed error or finite numbers (none on failed targets); nothing panics.

#![no_main]

mod common;

use common::*;
use ksph::{Approximator, Config, ParticleSet, Smoothing};
use libfuzzer_sys::arbitrary::Unstructured;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut u = Unstructured::new(data);
    let dim = u.int_in_range(0usize..=4).unwrap_or(1);
    let n = u.int_in_range(0usize..=40).unwrap_or(0);
    let nasty = u.ratio(1u8, 3).unwrap_or(false);
    let coord = |u: &mut Unstructured| {
        if nasty {
            float(u)
        } else {
            u.int_in_range(0i32..=1000).unwrap_or(0) as f64 / 1000.0
        }
    };
    let coords: Vec<f64> = (0..n * dim.max(1)).map(|_| coord(&mut u)).collect();
    let Ok(mut particles) = ParticleSet::new(dim, &coords) else {
        return;
    };
    if u.ratio(1u8, 2).unwrap_or(false) {
        let v: Vec<f64> = (0..particles.len()).map(|_| positive(&mut u)).collect();
        let Ok(p) = particles.with_volumes(v) else { return };
        particles = p;
    }
    if u.ratio(1u8, 4).unwrap_or(false) {
        let h: Vec<f64> = (0..particles.len()).map(|_| positive(&mut u)).collect();
        let Ok(p) = particles.with_smoothing_lengths(h) else {
            return;
        };
        particles = p;
    }
    let smoothing = match u.int_in_range(0u8..=3).unwrap_or(0) {
        0 | 1 => Smoothing::Fixed(if nasty { float(&mut u) } else { positive(&mut u) / 4.0 }),
        2 => Smoothing::PerParticle,
        // Bounded: huge counts are a known bug (tests/fuzz.rs, adaptive_with_huge_neighbour_counts).
        _ => Smoothing::Adaptive {
            neighbours: u.int_in_range(0usize..=4096).unwrap_or(0),
        },
    };
    let order = u.int_in_range(0u32..=6).unwrap_or(0);
    let config = Config::new(kernel(&mut u), order, smoothing)
        .method(method(&mut u))
        .backend(backend(&mut u))
        .rcond_min(if u.ratio(1u8, 8).unwrap_or(false) {
            float(&mut u)
        } else {
            1e-12
        });
    let Ok(approx) = Approximator::new(&particles, config) else {
        return;
    };
    let targets: Vec<f64> = (0..u.int_in_range(0usize..=8).unwrap_or(0) * dim)
        .map(|_| coord(&mut u))
        .collect();
    let field: Vec<f64> = (0..particles.len())
        .map(|_| if nasty { float(&mut u) } else { positive(&mut u) })
        .collect();
    let Ok(eval) = approx.evaluate(&targets, &[&field]) else {
        return;
    };
    for t in 0..eval.len() {
        assert!(eval.rcond(t).is_none_or(|r| r.is_finite() && r >= 0.0));
        match eval.row(t, 0) {
            Some(row) => check(eval.status(t).is_ok(), row, "evaluate"),
            None => assert!(!eval.status(t).is_ok()),
        }
    }
    let st = approx
        .stencils(&targets)
        .expect("the targets were accepted by evaluate");
    for t in 0..st.len() {
        if let Some((_, w)) = st.weights(t) {
            check(st.outcome(t).status.is_ok(), w, "stencils");
        }
    }
    let applied = st.apply(&[&field]).expect("the field was accepted by evaluate");
    for t in 0..applied.len() {
        if let Some(row) = applied.row(t, 0) {
            check(true, row, "apply");
        }
    }
});
