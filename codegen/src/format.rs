//! Validation and formatting of emitted token streams: the last step before text.
//!
//! It exists so that every generated file goes through the same check (the tokens parse as a Rust
//! file) and the same layout (`prettyplease`, a blank line between items, comment markers turned
//! into `//` lines). It imports only [`crate::tokens`], for the comment marker.

use crate::tokens::COMMENT_MARKER;
use proc_macro2::TokenStream;

/// Parses the tokens as a whole Rust file: the generator's validation step.
pub fn parse(tokens: TokenStream) -> Result<syn::File, String> {
    syn::parse2(tokens).map_err(|e| format!("the generator emitted invalid Rust: {e}"))
}

/// Formats a parsed file with `prettyplease`, puts a blank line before each item at the top
/// level and inside `impl` and `mod` blocks, and turns the `__comment("…");` markers into `//`
/// comments. Fails if a marker is left (one outside statement position) or the text does not
/// parse back.
pub fn format(file: &syn::File) -> Result<String, String> {
    let text = indent_pattern_continuations(&join_comment_markers(&prettyplease::unparse(file)));
    let marker_call = format!("{COMMENT_MARKER}(\"");
    let mut out = String::with_capacity(text.len());
    let mut previous = "";
    for line in text.lines() {
        let trimmed = line.trim_start();
        let indent = &line[..line.len() - trimmed.len()];
        if starts_item(line, previous) {
            out.push('\n');
        }
        previous = line;
        match trimmed
            .strip_prefix(marker_call.as_str())
            .and_then(|rest| rest.strip_suffix("\");"))
        {
            Some(body) => {
                out.push_str(indent);
                out.push_str("// ");
                out.push_str(&body.replace("\\\"", "\""));
            }
            None => out.push_str(line),
        }
        out.push('\n');
    }
    // The final text must still parse, and no marker may be left: the generated files do not
    // define the marker function.
    syn::parse_file(&out).map_err(|e| format!("formatted output does not parse: {e}"))?;
    if out.contains(COMMENT_MARKER) {
        return Err(format!(
            "a `{COMMENT_MARKER}` marker outside statement position was left in the output"
        ));
    }
    Ok(out)
}

/// [`parse`] then [`format()`].
pub fn format_file(tokens: TokenStream) -> Result<String, String> {
    format(&parse(tokens)?)
}

/// Whether `line` starts an item (or its doc and attributes) that needs a blank line before it:
/// at the top level, or one level into an `impl` or `mod` block (statements of a function body
/// never start with these words), unless it follows the block's opening, its own attributes, or
/// an item of the same one-line kind (`use` after `use`, `const` after `const` in an `impl`).
fn starts_item(line: &str, previous: &str) -> bool {
    const ITEM_STARTS: [&str; 9] = ["///", "#[", "pub ", "fn ", "impl", "use ", "const ", "struct ", "mod "];
    let (depth, rest) = match line.strip_prefix("    ") {
        Some(rest) if !rest.starts_with(' ') => (1, rest),
        _ if !line.starts_with(' ') => (0, line),
        _ => return false,
    };
    if !ITEM_STARTS.iter().any(|s| rest.starts_with(s)) {
        return false;
    }
    let prev = previous.trim_start();
    let opens_block = previous.ends_with('{');
    let follows_its_attributes = prev.starts_with("///") || prev.starts_with("#[");
    let same_one_line_kind = ["use ", "const "]
        .iter()
        .any(|k| rest.starts_with(k) && prev.starts_with(k) && (depth == 1 || *k == "use "));
    !previous.is_empty() && !opens_block && !follows_its_attributes && !same_one_line_kind
}

/// prettyplease breaks a long array pattern (`let [p_xx, …,` then `p_yyyy] = …;`) without
/// indenting its continuation lines; indent them one level.
fn indent_pattern_continuations(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut continuing = false;
    for line in text.lines() {
        if continuing {
            out.push_str("    ");
            continuing = !line.ends_with(';');
        } else {
            continuing = line.trim_start().starts_with("let [") && !line.ends_with(';');
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

/// prettyplease breaks a long `__comment("…");` over three lines; put it back on one.
fn join_comment_markers(text: &str) -> String {
    let open = format!("{COMMENT_MARKER}(");
    let mut out = String::with_capacity(text.len());
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        if line.trim_start() == open {
            let indent = &line[..line.len() - line.trim_start().len()];
            let body = lines.next().unwrap_or_default().trim().trim_end_matches(',');
            let close = lines.next().unwrap_or_default();
            debug_assert_eq!(close.trim(), ");");
            out.push_str(indent);
            out.push_str(&open);
            out.push_str(body);
            out.push_str(");");
        } else {
            out.push_str(line);
        }
        out.push('\n');
    }
    out
}
