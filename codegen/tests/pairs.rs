//! The (d, k) pair list is stated once, in ksph's `Cargo.toml` (read by
//! `ksph_codegen::features`); the places that must repeat it are held to it here: the command
//! line's features pass each pair and group through, and the library's `cfg!` table (which needs
//! one literal per feature) lists exactly the declared pairs.

use ksph_codegen::features::{MANIFEST, pair_features, table};
use std::path::Path;

fn read(rel: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn the_command_line_passes_every_pair_and_group_through() {
    let cli = table(&read("cli/Cargo.toml"));
    let library = table(MANIFEST);
    let groups = ["default", "full", "d1", "d2", "d3"];
    let mut checked = 0;
    for (name, _) in &library {
        if groups.contains(&name.as_str()) || ksph_codegen::features::pair(name).is_some() {
            let forwarded = cli.iter().find(|(n, _)| n == name).map(|(_, items)| items.clone());
            assert_eq!(
                forwarded,
                Some(vec![format!("ksph/{name}")]),
                "cli/Cargo.toml: feature {name} must be [\"ksph/{name}\"]"
            );
            checked += 1;
        }
    }
    assert!(checked > groups.len(), "only {checked} features checked");
    // And the command line has no pair the library lacks.
    for (name, _) in &cli {
        if ksph_codegen::features::pair(name).is_some() {
            assert!(
                library.iter().any(|(n, _)| n == name),
                "cli/Cargo.toml: {name} is not a ksph feature"
            );
        }
    }
}

#[test]
fn the_librarys_cfg_table_lists_exactly_the_declared_pairs() {
    let text = read("src/solve/generated/mod.rs");
    let listed: Vec<(usize, u32)> = text
        .lines()
        .filter_map(|l| {
            let l = l.trim();
            let name = l.split("cfg!(feature = \"").nth(1)?.split('"').next()?;
            let pair = ksph_codegen::features::pair(name)?;
            // The tuple beside the feature must be its pair.
            assert!(l.starts_with(&format!("(({}, {}), ", pair.0, pair.1)), "{l}");
            Some(pair)
        })
        .collect();
    assert_eq!(listed, pair_features(MANIFEST));
}
