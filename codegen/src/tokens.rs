//! Token helpers shared by every emitting stage: literals, doc attributes and comment markers.
//!
//! It exists so that the emitters agree on how a number, a doc line or a comment is written,
//! and so that [`crate::format`](mod@crate::format) knows the comment marker it must turn back into `//` lines. It
//! is the first stage and imports no other.
//!
//! Comments cannot travel through a token stream, so an emitter writes `__comment("…");` (see
//! [`comment`]); formatting replaces every such statement by a `//` line, and fails if one is
//! left, so the marker never reaches the generated files.

use proc_macro2::{Literal, TokenStream};
use quote::quote;

/// The name of the comment-marker call, `__comment("…");`.
pub const COMMENT_MARKER: &str = "__comment";

/// A `// text` comment, as a marker statement that [`crate::format`](mod@crate::format) turns into a comment line.
/// Only valid where a statement is.
pub fn comment(text: &str) -> TokenStream {
    let marker = proc_macro2::Ident::new(COMMENT_MARKER, proc_macro2::Span::call_site());
    quote! { #marker(#text); }
}

/// A multi-line doc comment as one `#[doc]` attribute per line, so that it prints as `///`.
pub fn doc(text: &str) -> TokenStream {
    text.lines()
        .map(|l| {
            let l = format!(" {l}");
            quote! { #[doc = #l] }
        })
        .collect()
}

/// An `f64` literal without suffix (`2.0`).
pub fn float(v: f64) -> Literal {
    Literal::f64_unsuffixed(v)
}

/// A `usize` literal without suffix (`3`).
pub fn int(v: usize) -> Literal {
    Literal::usize_unsuffixed(v)
}
