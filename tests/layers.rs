//! The library's layers import one another in one direction only (ARCHITECTURE.md): every
//! `crate::…` path in a layer's code names itself or a layer before it in [`ORDER`], so no two
//! layers import each other, directly or not, and `error.rs` imports nothing.

use std::path::{Path, PathBuf};

/// The layers, lowest first: the foundation files, then one folder each.
const ORDER: [&str; 12] = [
    "error",
    "status",
    "multi_index",
    "simd",
    "kernel",
    "search",
    "solve",
    "fast_gauss",
    "eval",
    "audit",
    "conventions",
    "distributed",
];

/// The layer behind each name `lib.rs` re-exports at the root (`crate::Config`,
/// `crate::approximator`, …), so that a path through a re-export is checked too.
fn reexported(name: &str) -> Option<&'static str> {
    Some(match name {
        "Approximator" | "Config" | "Fallback" | "Evaluation" | "Column" | "Quantity" | "Request" | "Stencils"
        | "Vector" | "VectorColumn" | "approximator" | "evaluation" | "request" | "stencil" => "eval",
        "Kernel" | "KernelKind" => "kernel",
        "Neighbourhood" | "Smoothing" | "ParticleSet" | "PeriodicBox" | "neighbourhood" | "particles" | "periodic"
        | "neighbours" => "search",
        "Refinement" | "Backend" | "Method" | "is_generated" | "reference" | "refine" | "system" | "generated" => {
            "solve"
        }
        "scene" | "testing" => "audit",
        "Error" => "error",
        "Status" => "status",
        "MultiIndex" => "multi_index",
        _ => return None,
    })
}

/// Every `.rs` file under `dir`.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The code of a file without its comments (line comments and doc comments), where doc links
/// such as ``[`crate::Stencils`]`` would otherwise count as imports.
fn code(text: &str) -> String {
    text.lines()
        .map(|line| match line.find("//") {
            Some(i) => &line[..i],
            None => line,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The first segments after `crate::` in `code`, including those of grouped imports
/// (`use crate::{a, b::C}` gives `a` and `b`).
fn imported(code: &str) -> Vec<String> {
    let ident = |s: &str| -> String { s.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect() };
    let mut out = Vec::new();
    for (i, _) in code.match_indices("crate::") {
        let rest = &code[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            out.extend(
                group[..end]
                    .split(',')
                    .map(|s| ident(s.trim()))
                    .filter(|s| !s.is_empty()),
            );
        } else {
            out.push(ident(rest));
        }
    }
    out
}

#[test]
fn layers_import_only_layers_below_them() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let rank = |name: &str| ORDER.iter().position(|l| *l == name);
    let mut checked = 0;
    for file in files {
        let rel = file.strip_prefix(&src).unwrap();
        let first = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy()
            .into_owned();
        let layer = first.trim_end_matches(".rs");
        if layer == "lib" {
            continue; // the root re-exports every layer
        }
        let own = rank(layer).unwrap_or_else(|| panic!("{}: not in a layer of ORDER", rel.display()));
        let text = std::fs::read_to_string(&file).unwrap();
        // Unit tests may use any layer (they test this one through the API above it).
        let body = text.split("#[cfg(test)]").next().unwrap();
        for name in imported(&code(body)) {
            let target = match rank(&name).or_else(|| reexported(&name).and_then(rank)) {
                Some(r) => r,
                None => panic!(
                    "{}: crate::{name} is neither a layer nor a root re-export",
                    rel.display()
                ),
            };
            assert!(
                target <= own,
                "{} (layer {layer}) imports crate::{name}, a layer above it",
                rel.display()
            );
            if layer == "error" {
                panic!("{}: error.rs must import nothing from the crate", rel.display());
            }
        }
        checked += 1;
    }
    assert!(
        checked > 30,
        "only {checked} files checked: is src/ where the test expects it?"
    );
}

#[test]
fn the_scanner_sees_plain_and_grouped_imports() {
    let text = "use crate::solve::system::Outcome;\nuse crate::{eval, kernel::Kernel};\n// crate::audit in a comment\nlet x = crate::simd::LANES;";
    assert_eq!(imported(&code(text)), ["solve", "eval", "kernel", "simd"]);
}
