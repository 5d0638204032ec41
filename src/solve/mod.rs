//! The per-target solve: assembly of the scaled moment system `Â ĉ = b̂` for one neighbourhood
//! and its solution, on two paths that must agree — the generated straight-line code of
//! `generated/` (one module per (d, k) pair, written by `ksph-codegen` at build time, run on the
//! processor's vector lanes) and the general nalgebra [`reference`](mod@reference) path, which serves every other
//! pair and is the oracle in the tests. [`system`] is the public per-target entry point and
//! chooses the path; [`refine`] is the optional refinement step; [`lu`] the pivoted LU for
//! every size.
//!
//! Imports the foundation, the SIMD layer and neighbour search, never evaluation or audit.
//!
//! Inside, the files import one way: `system.rs` (validation, choice of path, the public
//! re-exports) → `fast.rs` (→ `post.rs`, the pass after the solve, → `batch.rs`, `generated/`) and `reference.rs` → the shared
//! `spec.rs` (what to compute, the outcome), `conditioning.rs` (scaling, the finite check,
//! refinement steps), `workspace.rs`, `refine.rs`, `lu.rs`. The reference path, the oracle,
//! imports nothing of the generated path it checks.

pub(crate) mod batch;
pub(crate) mod conditioning;
pub(crate) mod fast;
pub(crate) mod generated;
pub(crate) mod post;
pub mod lu;
pub mod reference;
pub mod refine;
pub(crate) mod spec;
pub mod system;
pub(crate) mod workspace;

#[cfg(test)]
mod tests {
    use std::collections::{BTreeMap, BTreeSet};

    /// The files of `solve/` and the ones each imports through `crate::solve::…` (comments
    /// dropped, grouped imports split).
    fn graph() -> BTreeMap<String, BTreeSet<String>> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/solve");
        let mut files: Vec<(String, std::path::PathBuf)> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter_map(|p| {
                let name = p.file_stem()?.to_str()?.to_string();
                match p.extension() {
                    Some(e) if e == "rs" && name != "mod" => Some((name, p)),
                    None if p.is_dir() => Some((name.clone(), p.join("mod.rs"))),
                    _ => None,
                }
            })
            .collect();
        files.sort();
        let ident = |s: &str| -> String {
            s.trim()
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect()
        };
        files
            .into_iter()
            .map(|(name, path)| {
                let text = std::fs::read_to_string(&path).unwrap();
                let code: String = text
                    .lines()
                    .map(|l| l.find("//").map_or(l, |i| &l[..i]))
                    .collect::<Vec<_>>()
                    .join("\n");
                let mut to = BTreeSet::new();
                for (i, _) in code.match_indices("crate::solve::") {
                    let rest = &code[i + "crate::solve::".len()..];
                    if let Some(group) = rest.strip_prefix('{') {
                        let end = group.find('}').unwrap_or(group.len());
                        to.extend(group[..end].split(',').map(ident));
                    } else {
                        to.insert(ident(rest));
                    }
                }
                to.retain(|t| !t.is_empty() && *t != name && t != "self");
                (name, to)
            })
            .collect()
    }

    fn reachable(g: &BTreeMap<String, BTreeSet<String>>, from: &str) -> BTreeSet<String> {
        let mut seen = BTreeSet::new();
        let mut todo = vec![from.to_string()];
        while let Some(f) = todo.pop() {
            for t in g.get(&f).into_iter().flatten() {
                if seen.insert(t.clone()) {
                    todo.push(t.clone());
                }
            }
        }
        seen
    }

    /// `system.rs` → {`fast.rs`, `reference.rs`} → the shared files, with no circle; the
    /// oracle reaches nothing of the generated path.
    #[test]
    fn solve_imports_one_way() {
        let g = graph();
        for f in g.keys() {
            assert!(!reachable(&g, f).contains(f), "{f} imports itself through {:?}", g[f]);
        }
        let oracle = reachable(&g, "reference");
        for fast in ["fast", "batch", "generated", "system", "workspace"] {
            assert!(!oracle.contains(fast), "reference.rs reaches {fast}: {oracle:?}");
        }
        for shared in ["spec", "conditioning", "workspace"] {
            let r = reachable(&g, shared);
            assert!(
                !r.contains("system") && !r.contains("fast") && !r.contains("reference"),
                "{shared}: {r:?}"
            );
        }
        assert!(g["system"].contains("fast") && g["system"].contains("reference"));
    }
}
