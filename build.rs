//! Runs ksph-codegen into `OUT_DIR`: one module per generated (d, k) pair and `pairs.rs`, the
//! dispatch table (see `src/generated/mod.rs`).

use std::path::Path;

fn main() {
    // The generator is a path dependency: cargo rebuilds this script when it changes, and the
    // script itself only needs rerunning when it or its inputs change.
    println!("cargo::rerun-if-changed=build.rs");
    println!("cargo::rerun-if-changed=codegen/src");
    let out = std::env::var("OUT_DIR").expect("cargo sets OUT_DIR");
    let pairs = ksph_codegen::default_pairs();
    let files = ksph_codegen::generate(&pairs).unwrap_or_else(|e| panic!("ksph-codegen: {e}"));
    for f in files {
        let path = Path::new(&out).join(&f.name);
        // Write only on change, so that an unchanged generator does not force a recompile.
        if std::fs::read_to_string(&path).ok().as_deref() != Some(f.text.as_str()) {
            std::fs::write(&path, f.text).unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
        }
    }
}
