//! The (d, k) pairs as ksph's `Cargo.toml` declares them: the one place the pair list is
//! stated. A feature `d{d}k{k} = []` per pair that can be generated, and groups (`default`,
//! `full`, `d1` …) that list pairs or other groups. The generator's default pairs are what
//! `default` selects; `codegen/tests/pairs.rs` holds the command line's pass-through features and
//! the library's `cfg!` table to the same list.

/// ksph's manifest, read when the generator is compiled.
pub const MANIFEST: &str = include_str!("../../Cargo.toml");

/// The `[features]` table of `manifest`: each feature and what it enables, in order.
pub fn table(manifest: &str) -> Vec<(String, Vec<String>)> {
    let mut out = Vec::new();
    let mut inside = false;
    for line in manifest.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.starts_with('[') {
            inside = line == "[features]";
            continue;
        }
        let Some((name, value)) = line.split_once('=') else {
            continue;
        };
        if !inside {
            continue;
        }
        let items = value
            .trim()
            .trim_start_matches('[')
            .trim_end_matches(']')
            .split(',')
            .map(|s| s.trim().trim_matches('"').to_string())
            .filter(|s| !s.is_empty())
            .collect();
        out.push((name.trim().to_string(), items));
    }
    out
}

/// The pair a feature name stands for (`d2k3` is `(2, 3)`).
pub fn pair(name: &str) -> Option<(usize, u32)> {
    let (d, k) = name.strip_prefix('d')?.split_once('k')?;
    Some((d.parse().ok()?, k.parse().ok()?))
}

/// Every pair with a feature of its own, in the manifest's order.
pub fn pair_features(manifest: &str) -> Vec<(usize, u32)> {
    table(manifest).iter().filter_map(|(name, _)| pair(name)).collect()
}

/// The pairs `feature` selects, through its groups, sorted by (d, k).
pub fn pairs_of(manifest: &str, feature: &str) -> Vec<(usize, u32)> {
    let table = table(manifest);
    let mut out = Vec::new();
    let mut todo = vec![feature.to_string()];
    let mut seen = Vec::new();
    while let Some(f) = todo.pop() {
        if seen.contains(&f) {
            continue;
        }
        if let Some(p) = pair(&f) {
            out.push(p);
        } else if let Some((_, items)) = table.iter().find(|(name, _)| *name == f) {
            todo.extend(
                items
                    .iter()
                    .filter(|i| !i.contains('/') && !i.starts_with("dep:"))
                    .cloned(),
            );
        }
        seen.push(f);
    }
    out.sort_unstable();
    out.dedup();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_expand_to_their_pairs() {
        let manifest = "[package]\nname = \"x\"\n[features]\n# a comment = [\"d9k9\"]\ndefault = [\"d1\", \"d2k0\", \"dep:y\"]\nd1 = [\"d1k0\", \"d1k1\"]\nd1k0 = []\nd1k1 = []\nd2k0 = []\n[dependencies]\nd3k3 = \"1\"\n";
        assert_eq!(pairs_of(manifest, "default"), [(1, 0), (1, 1), (2, 0)]);
        assert_eq!(pair_features(manifest), [(1, 0), (1, 1), (2, 0)]);
        assert_eq!(pair("d2k10"), Some((2, 10)));
        assert_eq!(pair("default"), None);
    }

    #[test]
    fn ksph_declares_pairs_and_a_default() {
        assert!(pair_features(MANIFEST).len() >= 3);
        assert!(!pairs_of(MANIFEST, "default").is_empty());
    }
}
