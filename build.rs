//! Runs ksph-codegen into `OUT_DIR`: one module per generated (d, k) pair and `pairs.rs`, the
//! dispatch table (see `src/solve/generated/mod.rs`).
//!
//! Which pairs are generated is chosen by the cargo features `d{d}k{k}` (see `Cargo.toml`);
//! cargo passes each enabled feature as `CARGO_FEATURE_D{d}K{k}`, and reruns this script when the
//! selection changes.

use std::path::Path;

fn main() {
    // The generator is a path dependency: cargo rebuilds this script when it changes, and the
    // script itself only needs rerunning when it or its inputs change.
    println!("cargo::rerun-if-changed=build.rs");
    println!("cargo::rerun-if-changed=codegen/src");
    println!("cargo::rerun-if-changed=Cargo.toml");
    let out = std::env::var("OUT_DIR").expect("cargo sets OUT_DIR");
    let enabled = |name: &str| std::env::var_os(format!("CARGO_FEATURE_{}", name.to_uppercase())).is_some();
    // The pairs are the manifest's (`ksph_codegen::features`, the one list); each enabled one
    // reaches this script as `CARGO_FEATURE_D{d}K{k}`.
    let manifest = ksph_codegen::features::MANIFEST;
    let pairs: Vec<(usize, u32)> = ksph_codegen::features::pair_features(manifest)
        .into_iter()
        .filter(|&(d, k)| enabled(&format!("d{d}k{k}")))
        .collect();
    // The `default` feature must select what the manifest's `default` lists (as the generator
    // reads it): a cheap check that the generator's reading of `Cargo.toml` is cargo's.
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
    // What `default` selects, for the library's test that the default build generates it.
    let default = format!("&{:?}\n", ksph_codegen::default_pairs());
    write_if_changed(&Path::new(&out).join("default_pairs.rs"), &default);
    let files = ksph_codegen::generate(&pairs).unwrap_or_else(|e| panic!("ksph-codegen: {e}"));
    for f in files {
        write_if_changed(&Path::new(&out).join(&f.name), &f.text);
    }
}

/// Writes only on change, so that an unchanged generator does not force a recompile.
fn write_if_changed(path: &Path, text: &str) {
    if std::fs::read_to_string(path).ok().as_deref() != Some(text) {
        std::fs::write(path, text).unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
    }
}
