//! Validation and formatting of emitted token streams.

use proc_macro2::TokenStream;

/// Parses the tokens as a whole Rust file (the generator's validation step), formats them with
/// `prettyplease`, and turns the `__comment("…");` markers into `//` comments.
pub fn format_file(tokens: TokenStream) -> Result<String, String> {
    let file: syn::File = syn::parse2(tokens).map_err(|e| format!("the generator emitted invalid Rust: {e}"))?;
    let text = join_comment_markers(&prettyplease::unparse(&file));
    let mut out = String::with_capacity(text.len());
    let mut previous = "";
    for line in text.lines() {
        let trimmed = line.trim_start();
        // prettyplease puts no blank line between items; put one before each top-level item.
        const ITEM_STARTS: [&str; 9] = ["///", "#[", "pub ", "fn ", "impl", "use ", "const ", "struct ", "mod "];
        let starts_item = ITEM_STARTS.iter().any(|s| line.starts_with(s));
        let follows_its_attributes = previous.starts_with("///") || previous.starts_with("#[");
        let use_after_use = previous.starts_with("use ") && line.starts_with("use ");
        let top_level_start = starts_item && !previous.is_empty() && !follows_its_attributes && !use_after_use;
        if top_level_start {
            out.push('\n');
        }
        previous = line;
        match trimmed
            .strip_prefix("__comment(\"")
            .and_then(|rest| rest.strip_suffix("\");"))
        {
            Some(body) => {
                let indent = &line[..line.len() - trimmed.len()];
                out.push_str(indent);
                out.push_str("// ");
                out.push_str(&body.replace("\\\"", "\""));
            }
            None => out.push_str(line),
        }
        out.push('\n');
    }
    // The final text must still parse: comments may not have broken anything.
    syn::parse_file(&out).map_err(|e| format!("formatted output does not parse: {e}"))?;
    Ok(out)
}

/// prettyplease breaks a long `__comment("…");` over three lines; put it back on one.
fn join_comment_markers(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        if line.trim_start() == "__comment(" {
            let indent = &line[..line.len() - line.trim_start().len()];
            let body = lines.next().unwrap_or_default().trim().trim_end_matches(',');
            let close = lines.next().unwrap_or_default();
            debug_assert_eq!(close.trim(), ");");
            out.push_str(indent);
            out.push_str("__comment(");
            out.push_str(body);
            out.push_str(");");
        } else {
            out.push_str(line);
        }
        out.push('\n');
    }
    out
}
