//! No import loop inside any folder (ARCHITECTURE.md): in every module with files of its own
//! (`src/eval/`, `cli/src/output/`, a crate root …), the children — its files and sub-folders,
//! each sub-folder taken whole — and the module's own file import one another along a DAG.
//! `tests/layers.rs` orders the library's layers; this test orders the files inside each folder,
//! in the library, the command line and the Python bindings alike.
//!
//! What counts as an import: every `crate::…`, `super::…` and `self::…` path, and a bare path
//! whose first segment is a child module (`pipeline::evaluate` in `eval/mod.rs`), resolved
//! through the `pub use` re-exports to the module that defines the name. Re-exports themselves
//! and `mod` declarations are naming, not dependence, and unit tests (after `#[cfg(test)]`) may
//! use anything.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A module path from its crate's root (`["eval", "pipeline"]`; the root is `[]`).
type ModPath = Vec<String>;

struct Crate {
    /// Each module's file.
    files: BTreeMap<ModPath, PathBuf>,
    /// Each module's child modules (files of its own).
    children: BTreeMap<ModPath, BTreeSet<String>>,
    /// `pub use` re-exports: (module, name) → the path it stands for, from the crate root.
    aliases: BTreeMap<(ModPath, String), ModPath>,
}

fn ident_char(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The code of a file before its unit tests, without comments and string literals (doc links
/// and messages would otherwise count as imports).
fn code(text: &str) -> String {
    let body = text.split("#[cfg(test)]").next().unwrap();
    let mut out = String::with_capacity(body.len());
    for line in body.lines() {
        let line = match line.find("//") {
            Some(i) => &line[..i],
            None => line,
        };
        let mut in_string = false;
        let mut escaped = false;
        for c in line.chars() {
            if in_string {
                if escaped {
                    escaped = false;
                } else if c == '\\' {
                    escaped = true;
                } else if c == '"' {
                    in_string = false;
                }
            } else if c == '"' {
                in_string = true;
            } else {
                out.push(c);
            }
        }
        out.push('\n');
    }
    out
}

/// The child modules a file declares with `mod name;` (not inline `mod name { … }`).
fn declared(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in code.lines() {
        let line = line.trim();
        let Some(i) = line.find("mod ") else { continue };
        let before = line[..i].trim();
        if !(before.is_empty() || before.starts_with("pub") || before.starts_with("#[")) {
            continue;
        }
        let rest = &line[i + 4..];
        let name: String = rest.chars().take_while(|&c| ident_char(c)).collect();
        if !name.is_empty() && rest[name.len()..].trim_start().starts_with(';') {
            out.push(name);
        }
    }
    out
}

/// Expands a use tree (`a::{b, c::{d, e}}`) starting at `s` into its paths.
fn use_tree(s: &str) -> Vec<Vec<String>> {
    fn parse(s: &[char], i: &mut usize, prefix: &[String], out: &mut Vec<Vec<String>>) {
        let mut path = prefix.to_vec();
        loop {
            while *i < s.len() && s[*i].is_whitespace() {
                *i += 1;
            }
            if *i < s.len() && s[*i] == '{' {
                *i += 1;
                loop {
                    parse(s, i, &path, out);
                    while *i < s.len() && s[*i].is_whitespace() {
                        *i += 1;
                    }
                    if *i < s.len() && s[*i] == ',' {
                        *i += 1;
                        continue;
                    }
                    if *i < s.len() && s[*i] == '}' {
                        *i += 1;
                    }
                    return;
                }
            }
            let start = *i;
            while *i < s.len() && ident_char(s[*i]) {
                *i += 1;
            }
            let seg: String = s[start..*i].iter().collect();
            if seg.is_empty() {
                if path.len() > prefix.len() {
                    out.push(path);
                }
                return;
            }
            path.push(seg);
            if *i + 1 < s.len() && s[*i] == ':' && s[*i + 1] == ':' {
                *i += 2;
                continue;
            }
            out.push(path);
            return;
        }
    }
    let chars: Vec<char> = s.chars().take(2000).collect();
    let mut out = Vec::new();
    parse(&chars, &mut 0, &[], &mut out);
    out
}

/// Whether the path that follows `head` stands in a `pub use` (`pub(crate) use`, …): the last
/// `use ` of `head` is followed only by path characters and preceded by a visibility.
fn reexported(head: &str) -> bool {
    let Some(u) = head.rfind("use ") else { return false };
    let between = &head[u + 4..];
    if !between.chars().all(|c| ident_char(c) || ":{}, \n\t".contains(c)) {
        return false;
    }
    let before = head[..u].trim_end();
    before.ends_with("pub") || (before.ends_with(')') && before.rsplit("pub(").count() > 1)
}

/// Every path the code names: `crate::`, `super::`, `self::`, and bare paths starting with one
/// of `children`; each with whether it stands in a `pub use` (a re-export).
fn paths(code: &str, children: &BTreeSet<String>) -> Vec<(Vec<String>, bool)> {
    let mut out = Vec::new();
    for statement in code.split_inclusive(';') {
        let bytes: Vec<(usize, char)> = statement.char_indices().collect();
        for (k, &(at, c)) in bytes.iter().enumerate() {
            if !ident_char(c) {
                continue;
            }
            if k > 0 {
                let p = bytes[k - 1].1;
                if ident_char(p) || p == ':' || p == '.' || p == '\'' {
                    continue;
                }
            }
            let word: String = statement[at..].chars().take_while(|&c| ident_char(c)).collect();
            let after = &statement[at + word.len()..];
            if !after.starts_with("::") {
                continue;
            }
            if matches!(word.as_str(), "crate" | "super" | "self") || children.contains(&word) {
                let reexport = reexported(&statement[..at]);
                out.extend(use_tree(&statement[at..]).into_iter().map(|p| (p, reexport)));
            }
        }
    }
    out
}

fn read_crate(root: &Path, root_file: &str) -> Crate {
    let mut krate = Crate {
        files: BTreeMap::new(),
        children: BTreeMap::new(),
        aliases: BTreeMap::new(),
    };
    let mut stack = vec![(Vec::<String>::new(), root.join(root_file))];
    while let Some((module, file)) = stack.pop() {
        let text = std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let code = code(&text);
        // A module's children live in the folder named after it (`eval/`), or beside `mod.rs`.
        let dir = if module.is_empty() || file.file_name().is_some_and(|n| n == "mod.rs") {
            file.parent().unwrap().to_path_buf()
        } else {
            file.with_extension("")
        };
        let mut kids = BTreeSet::new();
        for name in declared(&code) {
            let flat = dir.join(format!("{name}.rs"));
            let nested = dir.join(&name).join("mod.rs");
            let child_file = if flat.exists() {
                flat
            } else if nested.exists() {
                nested
            } else {
                continue; // generated or feature-gated elsewhere
            };
            let mut child = module.clone();
            child.push(name.clone());
            kids.insert(name);
            stack.push((child, child_file));
        }
        krate.children.insert(module.clone(), kids);
        krate.files.insert(module, file);
    }
    for (module, file) in &krate.files {
        let code = code(&std::fs::read_to_string(file).unwrap());
        let kids = &krate.children[module];
        for (path, reexport) in paths(&code, kids) {
            if !reexport {
                continue;
            }
            if let (Some(name), Some(full)) = (path.last(), absolute(module, &path))
                && path.len() > 1
            {
                krate.aliases.insert((module.clone(), name.clone()), full);
            }
        }
    }
    krate
}

/// `path` as seen from `module`, from the crate root.
fn absolute(module: &ModPath, path: &[String]) -> Option<ModPath> {
    let mut base = module.clone();
    let mut rest = path;
    match path.first().map(String::as_str) {
        Some("crate") => {
            base.clear();
            rest = &path[1..];
        }
        Some("self") => rest = &path[1..],
        _ => {}
    }
    while rest.first().is_some_and(|s| s == "super") {
        base.pop()?;
        rest = &rest[1..];
    }
    base.extend(rest.iter().cloned());
    Some(base)
}

/// The deepest module of the crate that `path` (from the root) names, through re-exports.
fn resolve(krate: &Crate, path: &[String], depth: usize) -> ModPath {
    let mut at: ModPath = Vec::new();
    for (i, seg) in path.iter().enumerate() {
        if krate.children.get(&at).is_some_and(|k| k.contains(seg)) {
            at.push(seg.clone());
            continue;
        }
        if let Some(target) = krate.aliases.get(&(at.clone(), seg.clone()))
            && depth < 8
        {
            let mut full = target.clone();
            full.extend(path[i + 1..].iter().cloned());
            return resolve(krate, &full, depth + 1);
        }
        break;
    }
    at
}

/// The loops among the children of each folder of the crate, as `a -> b -> a`.
fn loops(krate: &Crate) -> Vec<String> {
    // Every (importing module, imported module) pair.
    let mut edges = BTreeSet::new();
    for (module, file) in &krate.files {
        let code = code(&std::fs::read_to_string(file).unwrap());
        for (path, reexport) in paths(&code, &krate.children[module]) {
            if reexport {
                continue;
            }
            if let Some(full) = absolute(module, &path) {
                let to = resolve(krate, &full, 0);
                if &to != module {
                    edges.insert((module.clone(), to));
                }
            }
        }
    }
    let mut found = Vec::new();
    for (folder, kids) in &krate.children {
        if kids.is_empty() {
            continue;
        }
        // The node of a module inside `folder`: its child of `folder`, or `folder` itself.
        let node = |m: &ModPath| -> Option<String> {
            if !m.starts_with(folder) {
                return None;
            }
            Some(m.get(folder.len()).cloned().unwrap_or_else(|| "(self)".to_string()))
        };
        let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for (from, to) in &edges {
            if let (Some(a), Some(b)) = (node(from), node(to))
                && a != b
            {
                graph.entry(a).or_default().insert(b);
            }
        }
        if let Some(cycle) = cycle(&graph) {
            let place = if folder.is_empty() {
                "the crate root".to_string()
            } else {
                folder.join("::")
            };
            found.push(format!("{place}: {}", cycle.join(" -> ")));
        }
    }
    found
}

/// One cycle of `graph`, if it has one.
fn cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(n.to_string(), 1);
        stack.push(n.to_string());
        for m in graph.get(n).into_iter().flatten() {
            match state.get(m.as_str()) {
                Some(1) => {
                    let start = stack.iter().position(|s| s == m).unwrap();
                    let mut c = stack[start..].to_vec();
                    c.push(m.clone());
                    return Some(c);
                }
                Some(_) => {}
                None => {
                    if let Some(c) = visit(m, graph, state, stack) {
                        return Some(c);
                    }
                }
            }
        }
        stack.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in graph.keys() {
        if !state.contains_key(n.as_str()) {
            let mut stack = Vec::new();
            if let Some(c) = visit(n, graph, &mut state, &mut stack) {
                return Some(c);
            }
        }
    }
    None
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn no_folder_of_the_library_the_cli_or_python_has_an_import_loop() {
    let mut all = Vec::new();
    for (dir, root) in [("src", "lib.rs"), ("cli/src", "main.rs"), ("python/src", "lib.rs")] {
        let krate = read_crate(&repo().join(dir), root);
        assert!(
            krate.files.len() >= 5,
            "{dir}: only {} modules found",
            krate.files.len()
        );
        all.extend(loops(&krate).into_iter().map(|l| format!("{dir}: {l}")));
    }
    assert!(all.is_empty(), "import loops inside folders:\n{}", all.join("\n"));
}

#[test]
fn the_loop_finder_sees_a_loop_through_a_reexport_and_a_bare_child_path() {
    let dir = std::env::temp_dir().join(format!("ksph-folders-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("eval")).unwrap();
    std::fs::write(dir.join("lib.rs"), "pub mod eval;\npub use eval::a::Thing;\n").unwrap();
    std::fs::write(dir.join("eval/mod.rs"), "pub mod a;\npub mod b;\npub use a::Thing;\n").unwrap();
    // a -> b by a bare path from b's parent, b -> a through the root's re-export.
    std::fs::write(dir.join("eval/a.rs"), "pub struct Thing;\nfn f() { super::b::g(); }\n").unwrap();
    std::fs::write(dir.join("eval/b.rs"), "use crate::Thing;\npub fn g() {}\n").unwrap();
    let krate = read_crate(&dir, "lib.rs");
    assert_eq!(loops(&krate), ["eval: a -> b -> a"]);
    // Without b's import, no loop; a string or a comment naming a path is not an import.
    std::fs::write(
        dir.join("eval/b.rs"),
        "// use crate::Thing;\npub fn g() { let _ = \"crate::Thing\"; }\n",
    )
    .unwrap();
    assert!(loops(&read_crate(&dir, "lib.rs")).is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_use_tree_parser_expands_nested_groups() {
    assert_eq!(
        use_tree("crate::{a, b::{c, d::E}, f};"),
        [
            vec!["crate", "a"],
            vec!["crate", "b", "c"],
            vec!["crate", "b", "d", "E"],
            vec!["crate", "f"],
        ]
    );
}
