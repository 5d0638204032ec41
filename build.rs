//! Runs ksph-codegen into `OUT_DIR`: one module per generated (d, k) pair and `pairs.rs`, the
//! dispatch table (see `src/solve/generated/mod.rs`).
//!
//! Which pairs are generated is chosen by the cargo features `d{d}k{k}` (see `Cargo.toml`);
//! cargo passes each enabled feature as `CARGO_FEATURE_D{d}K{k}`, and reruns this script when the
//! selection changes.

use std::path::Path;

/// The largest order with a pair feature (`d1k4`, `d2k4`, `d3k4`); `Cargo.toml` declares one
/// feature per `d ∈ 1..=3`, `k ∈ 0..=MAX_FEATURE_ORDER`.
const MAX_FEATURE_ORDER: u32 = 4;

fn main() {
    // The generator is a path dependency: cargo rebuilds this script when it changes, and the
    // script itself only needs rerunning when it or its inputs change.
    println!("cargo::rerun-if-changed=build.rs");
    println!("cargo::rerun-if-changed=codegen/src");
    let out = std::env::var("OUT_DIR").expect("cargo sets OUT_DIR");
    let enabled = |name: &str| std::env::var_os(format!("CARGO_FEATURE_{}", name.to_uppercase())).is_some();
    let pairs: Vec<(usize, u32)> = (1..=3)
        .flat_map(|d| (0..=MAX_FEATURE_ORDER).map(move |k| (d, k)))
        .filter(|&(d, k)| enabled(&format!("d{d}k{k}")))
        .collect();
    // The `default` feature must select at least the generator's default pairs (what builds
    // generated before the pairs were features): a cheap check that `Cargo.toml` and
    // `ksph_codegen::default_pairs` agree.
    if enabled("default") {
        for p in ksph_codegen::default_pairs() {
            assert!(
                pairs.contains(&p),
                "the `default` feature lacks d{}k{} (ksph_codegen::default_pairs)",
                p.0,
                p.1
            );
        }
    }
    let files = ksph_codegen::generate(&pairs).unwrap_or_else(|e| panic!("ksph-codegen: {e}"));
    for f in files {
        let path = Path::new(&out).join(&f.name);
        // Write only on change, so that an unchanged generator does not force a recompile.
        if std::fs::read_to_string(&path).ok().as_deref() != Some(f.text.as_str()) {
            std::fs::write(&path, f.text).unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
        }
    }
}
