//! The generator's stages import one another in one direction only: `lib.rs` states the order on
//! its `//! stages:` line, and every `crate::` path in a stage's code (its `use` items and paths,
//! not its docs nor the code it emits) must name a stage before it. So no two stages import each
//! other, directly or not.

use std::path::Path;
use syn::visit::Visit;

fn src(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("src").join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The stage order stated in `lib.rs`.
fn order() -> Vec<String> {
    let lib = src("lib.rs");
    let line = lib
        .lines()
        .find_map(|l| l.strip_prefix("//! stages: "))
        .expect("lib.rs states the stage order on a `//! stages:` line");
    line.split(", ").map(str::to_string).collect()
}

/// The stages named by the `crate::…` paths and `use crate::…` items of a source file. Macro
/// arguments (the emitted `quote! { use crate::batch::Batch; … }`) and docs are not code of the
/// file and are not seen.
fn imports(text: &str) -> Vec<String> {
    struct Scan(Vec<String>);
    impl<'ast> Visit<'ast> for Scan {
        fn visit_use_tree(&mut self, t: &'ast syn::UseTree) {
            if let syn::UseTree::Path(p) = t
                && p.ident == "crate"
            {
                let mut firsts = Vec::new();
                first_segments(&p.tree, &mut firsts);
                self.0.extend(firsts);
                return;
            }
            syn::visit::visit_use_tree(self, t);
        }

        fn visit_path(&mut self, p: &'ast syn::Path) {
            let mut segs = p.segments.iter();
            if let (Some(first), Some(second)) = (segs.next(), segs.next())
                && first.ident == "crate"
            {
                self.0.push(second.ident.to_string());
            }
            syn::visit::visit_path(self, p);
        }
    }
    fn first_segments(t: &syn::UseTree, out: &mut Vec<String>) {
        match t {
            syn::UseTree::Path(p) => out.push(p.ident.to_string()),
            syn::UseTree::Name(n) => out.push(n.ident.to_string()),
            syn::UseTree::Rename(r) => out.push(r.ident.to_string()),
            syn::UseTree::Group(g) => g.items.iter().for_each(|t| first_segments(t, out)),
            syn::UseTree::Glob(_) => out.push("*".into()),
        }
    }
    let file = syn::parse_file(text).expect("the source parses");
    let mut scan = Scan(Vec::new());
    scan.visit_file(&file);
    scan.0
}

#[test]
fn every_module_is_a_stage() {
    let mut declared: Vec<String> = src("lib.rs")
        .lines()
        .filter_map(|l| l.strip_prefix("pub mod ")?.strip_suffix(';').map(str::to_string))
        .collect();
    let mut stages = order();
    declared.sort();
    stages.sort();
    assert_eq!(declared, stages, "lib.rs's modules and its stage order differ");
}

#[test]
fn stages_import_only_earlier_stages() {
    let order = order();
    for (i, stage) in order.iter().enumerate() {
        for name in imports(&src(&format!("{stage}.rs"))) {
            let j = order
                .iter()
                .position(|s| *s == name)
                .unwrap_or_else(|| panic!("{stage}.rs imports crate::{name}, which is not a stage"));
            assert!(
                j < i,
                "{stage}.rs imports crate::{name}, a later stage (order: {order:?})"
            );
        }
    }
}

#[test]
fn the_scan_sees_grouped_and_nested_imports() {
    let found = imports(
        "use crate::a::{self, B};\nuse crate::{b, c::D};\n/// [`crate::x`]\nfn f() { let v = crate::e::f(); quote! { use crate::y; } }",
    );
    assert_eq!(found, ["a", "b", "c", "e"]);
}
