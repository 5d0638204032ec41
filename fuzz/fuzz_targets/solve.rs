//! Fuzz target: bytes → a hand-built (consistent) neighbourhood, a system spec and fields →
//! `system::solve` and `system::stencil`, generated and reference paths. Every outcome must be
//! finite, and zero when not ok.

#![no_main]

mod common;

use common::*;
use ksph::Neighbourhood;
use ksph::kernel::Kernel;
use ksph::system::{self, SystemSpec, Workspace};
use libfuzzer_sys::arbitrary::Unstructured;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut u = Unstructured::new(data);
    let dim = u.int_in_range(1usize..=3).unwrap_or(1);
    let kind = kernel(&mut u);
    let order = u
        .int_in_range(0u32..=4)
        .unwrap_or(0)
        .min(kind.smoothness().unwrap_or(4));
    let Ok(kernel) = Kernel::new(kind, dim, order) else {
        return;
    };
    let mut spec = SystemSpec::new(kernel, order);
    spec.method = method(&mut u);
    spec.backend = backend(&mut u);
    spec.rcond_min = if u.ratio(1u8, 8).unwrap_or(false) {
        float(&mut u)
    } else {
        1e-12
    };
    // A random subset of the rows, in any order (repeats allowed).
    if u.ratio(1u8, 4).unwrap_or(false) {
        let m = spec.unknowns();
        let k = u.int_in_range(0usize..=m).unwrap_or(0);
        spec.rows = (0..k).map(|_| u.choose_index(m).unwrap_or(0)).collect();
    }
    let n = u.int_in_range(0usize..=48).unwrap_or(0);
    let scale = if u.ratio(1u8, 8).unwrap_or(false) {
        float(&mut u)
    } else {
        1.0
    };
    let mut nb = Neighbourhood {
        dim,
        scale,
        ..Default::default()
    };
    let nasty = u.ratio(1u8, 3).unwrap_or(false);
    for j in 0..n {
        let mut o = [0.0; 3];
        for c in o.iter_mut().take(dim) {
            *c = if nasty {
                float(&mut u)
            } else {
                u.int_in_range(-2500i32..=2500).unwrap_or(0) as f64 / 1000.0
            };
        }
        nb.index.push((n - 1 - j) as u32);
        nb.offset.push(o);
        nb.h.push(if nasty { positive(&mut u) } else { 1.0 });
        nb.volume.push(positive(&mut u));
    }
    let fields: Vec<Vec<f64>> = (0..u.int_in_range(0usize..=2).unwrap_or(1))
        .map(|_| {
            (0..n)
                .map(|_| if nasty { float(&mut u) } else { positive(&mut u) - 1.0 })
                .collect()
        })
        .collect();
    let refs: Vec<&[f64]> = fields.iter().map(|f| f.as_slice()).collect();
    let mut out = vec![0.0; refs.len() * spec.rows.len()];
    let mut ws = Workspace::default();
    let o = system::solve(&nb, &spec, &refs, &mut ws, &mut out);
    assert!(o.rcond.is_none_or(|r| r.is_finite() && r >= 0.0), "{o:?}");
    check(o.status.is_ok(), &out, "solve");
    let mut w = Vec::new();
    let o = system::stencil(&nb, &spec, &mut ws, &mut w);
    assert!(o.rcond.is_none_or(|r| r.is_finite() && r >= 0.0), "{o:?}");
    check(o.status.is_ok(), &w, "stencil");
});
